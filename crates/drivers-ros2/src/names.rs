//! Topic names as rcl resolves them: relative names in the node's namespace, `~/` in the
//! node's own, then the first matching remap rule; DDS carries `/a/b` as `rt/a/b`.

use crate::Error;
use crate::args::Remap;

/// Checks a ROS 2 name (absolute `/a/b`, relative `a/b` or private `~/a`): tokens of letters,
/// digits and `_`, not starting with a digit, separated by single `/`.
///
/// # Errors
///
/// The reason, for the caller's message.
pub fn check_name(name: &str) -> Result<(), String> {
    let body = name
        .strip_prefix("~/")
        .or_else(|| name.strip_prefix('/'))
        .unwrap_or(name);
    if name == "/" {
        return Ok(());
    }
    if body.is_empty() {
        return Err("a name needs at least one token".to_owned());
    }
    for token in body.split('/') {
        if token.is_empty() {
            return Err("empty token (`//` or a trailing `/`)".to_owned());
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(format!("token `{token}` starts with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "token `{token}` has characters other than letters, digits and `_`"
            ));
        }
    }
    Ok(())
}

/// Expands `name` for node `node` in namespace `ns` (`/` or `/a/b`).
fn expand(name: &str, ns: &str, node: &str) -> String {
    let ns = ns.trim_end_matches('/');
    if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name.starts_with('/') {
        name.to_owned()
    } else {
        format!("{ns}/{name}")
    }
}

/// The fully qualified name of topic `name` used by node `node` in namespace `ns`, after the
/// remaps: a rule applies when its `from`, expanded in the same way, equals the expanded
/// name and it names this node or none.
///
/// # Errors
///
/// [`Error::Name`] for an invalid name.
pub fn resolve(name: &str, ns: &str, node: &str, remaps: &[Remap]) -> Result<String, Error> {
    check_name(name).map_err(|reason| Error::Name {
        name: name.to_owned(),
        reason,
    })?;
    let full = expand(name, ns, node);
    for rule in remaps {
        if rule.node.as_deref().is_some_and(|n| n != node) {
            continue;
        }
        if expand(&rule.from, ns, node) == full {
            return Ok(expand(&rule.to, ns, node));
        }
    }
    Ok(full)
}

/// The DDS topic of a ROS 2 topic (`/leader/pose` is `rt/leader/pose`).
#[must_use]
pub fn dds_topic(full_name: &str) -> String {
    format!("rt{full_name}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(node: Option<&str>, from: &str, to: &str) -> Remap {
        Remap {
            node: node.map(str::to_owned),
            from: from.to_owned(),
            to: to.to_owned(),
        }
    }

    #[test]
    fn names_expand_in_the_namespace_as_rcl_does() {
        assert_eq!(
            resolve("leader/pose", "/", "c", &[]).unwrap(),
            "/leader/pose"
        );
        assert_eq!(
            resolve("leader/pose", "/lab", "c", &[]).unwrap(),
            "/lab/leader/pose"
        );
        assert_eq!(
            resolve("/joint_states", "/lab", "c", &[]).unwrap(),
            "/joint_states"
        );
        assert_eq!(
            resolve("~/modes", "/lab", "c", &[]).unwrap(),
            "/lab/c/modes"
        );
        assert_eq!(dds_topic("/lab/leader/pose"), "rt/lab/leader/pose");
    }

    #[test]
    fn the_first_matching_rule_for_this_node_applies() {
        let rules = [
            remap(Some("follower"), "leader/pose", "/nope"),
            remap(None, "/lab/leader/pose", "/sigma7/pose"),
            remap(None, "leader/pose", "/second"),
            remap(None, "reference", "servo/target"),
        ];
        assert_eq!(
            resolve("leader/pose", "/lab", "commander", &rules).unwrap(),
            "/sigma7/pose"
        );
        assert_eq!(
            resolve("leader/pose", "/lab", "follower", &rules).unwrap(),
            "/nope"
        );
        // A relative target lands in the node's namespace.
        assert_eq!(
            resolve("reference", "/lab", "commander", &rules).unwrap(),
            "/lab/servo/target"
        );
    }

    #[test]
    fn bad_names_are_refused_with_the_reason() {
        assert!(check_name("a//b").unwrap_err().contains("empty token"));
        assert!(
            check_name("a/1b")
                .unwrap_err()
                .contains("starts with a digit")
        );
        assert!(
            check_name("a-b")
                .unwrap_err()
                .contains("other than letters")
        );
        assert!(check_name("").is_err());
        let e = resolve("a b", "/", "c", &[]).unwrap_err();
        assert!(e.to_string().starts_with("name `a b`"), "{e}");
    }
}
