//! The ROS 2 node command line (rcl's conventions), parsed without ROS.
//!
//! What a node accepts, after `--ros-args` (several sections may appear; `--` ends one):
//! - `-p name:=value` / `--param name:=value`: a parameter; the value is read as YAML (`true`,
//!   `3`, `2.5`, `[0.2, -0.6, 0.1]`, `text`), as `ros2 run` does;
//! - `--params-file FILE`: a YAML parameters file ([`crate::params`]);
//! - `-r from:=to` / `--remap from:=to`: a topic remap, optionally for one node
//!   (`commander:leader/pose:=/sigma7/pose`); `-r __ns:=/ns` and `-r __node:=name` set the
//!   namespace and the node's name;
//! - `--log-level LEVEL`, `--enable-rosout-logs`, `--disable-rosout-logs`,
//!   `--enable-stdout-logs`, `--disable-stdout-logs`, `--enable-external-lib-logs`,
//!   `--disable-external-lib-logs`: accepted and ignored (the nodes log to stderr).
//!
//! Arguments outside `--ros-args` are not taken: the nodes have no other options.
//!
//! # Examples
//!
//! ```
//! use drivers_ros2::args::RosArgs;
//!
//! let argv = ["--ros-args", "-p", "rate_hz:=500", "-r", "__ns:=/lab", "-r", "leader/pose:=/sigma7/pose"];
//! let args = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
//! assert_eq!(args.namespace.as_deref(), Some("/lab"));
//! assert_eq!(args.params[0].0, "rate_hz");
//! assert_eq!(args.remaps[0].from, "leader/pose");
//! ```

use std::path::PathBuf;

use drivers_ros::params::ParamValue;

use crate::Error;

/// The most `--ros-args` items one command line may carry (parameters, files, remaps).
pub const MAX_ITEMS: usize = 1000;

/// A remap rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// The node it applies to (`None`: every node of the process).
    pub node: Option<String>,
    /// The name as the node uses it (relative names are resolved in the node's namespace).
    pub from: String,
    /// The name to use instead.
    pub to: String,
}

/// The `--ros-args` of one process.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value` overrides, in order (a later one wins).
    pub params: Vec<(String, ParamValue)>,
    /// `--params-file` files, in order (a later file wins; `-p` wins over every file).
    pub params_files: Vec<PathBuf>,
    /// Topic remaps, in order (the first matching rule applies, as in rcl).
    pub remaps: Vec<Remap>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
}

impl RosArgs {
    /// Parses the process's arguments without the program name (`std::env::args().skip(1)`).
    ///
    /// # Errors
    ///
    /// [`Error::Argument`] naming the argument, its position and what is allowed.
    pub fn parse(argv: impl IntoIterator<Item = String>) -> Result<Self, Error> {
        let argv: Vec<String> = argv.into_iter().collect();
        let mut out = Self::default();
        let mut in_ros = false;
        let mut i = 0;
        let mut items = 0usize;
        while i < argv.len() {
            let arg = argv[i].as_str();
            let index = i + 1;
            let err = |reason: &str| Error::Argument {
                index,
                arg: arg.to_owned(),
                reason: reason.to_owned(),
            };
            if arg == "--ros-args" {
                in_ros = true;
                i += 1;
                continue;
            }
            if !in_ros {
                return Err(err(
                    "the nodes take no options of their own: put ROS arguments after `--ros-args`",
                ));
            }
            if arg == "--" {
                in_ros = false;
                i += 1;
                continue;
            }
            let value_of = |i: usize| -> Result<&str, Error> {
                argv.get(i + 1)
                    .map(String::as_str)
                    .ok_or_else(|| err("needs a value after it"))
            };
            items += 1;
            if items > MAX_ITEMS {
                return Err(err(&format!("more than {MAX_ITEMS} ROS arguments")));
            }
            match arg {
                "-p" | "--param" => {
                    let rule = value_of(i)?;
                    let (name, text) = split_rule(rule).ok_or_else(|| Error::Argument {
                        index: index + 1,
                        arg: rule.to_owned(),
                        reason: "a parameter is `name:=value`".to_owned(),
                    })?;
                    let value = parse_value(text).map_err(|reason| Error::Argument {
                        index: index + 1,
                        arg: rule.to_owned(),
                        reason,
                    })?;
                    out.params.push((name.to_owned(), value));
                    i += 2;
                }
                "--params-file" => {
                    out.params_files.push(PathBuf::from(value_of(i)?));
                    i += 2;
                }
                "-r" | "--remap" => {
                    let rule = value_of(i)?;
                    let bad = |reason: &str| Error::Argument {
                        index: index + 1,
                        arg: rule.to_owned(),
                        reason: reason.to_owned(),
                    };
                    let (lhs, to) =
                        split_rule(rule).ok_or_else(|| bad("a remap is `[node:]from:=to`"))?;
                    let (node, from) = match lhs.split_once(':') {
                        Some((n, f)) => (Some(n.to_owned()), f),
                        None => (None, lhs),
                    };
                    if to.is_empty() {
                        return Err(bad("the name after `:=` is empty"));
                    }
                    match from {
                        "__ns" => {
                            let ns = if to.starts_with('/') {
                                to.to_owned()
                            } else {
                                format!("/{to}")
                            };
                            crate::names::check_name(&ns).map_err(|r| bad(&r))?;
                            out.namespace = Some(ns);
                        }
                        "__node" | "__name" => {
                            if !to.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                                || to.starts_with(|c: char| c.is_ascii_digit())
                            {
                                return Err(bad(
                                    "a node name has letters, digits and `_` and does not start with a digit",
                                ));
                            }
                            out.node_name = Some(to.to_owned());
                        }
                        _ => {
                            crate::names::check_name(from).map_err(|r| bad(&r))?;
                            crate::names::check_name(to).map_err(|r| bad(&r))?;
                            out.remaps.push(Remap {
                                node,
                                from: from.to_owned(),
                                to: to.to_owned(),
                            });
                        }
                    }
                    i += 2;
                }
                "--log-level" => {
                    value_of(i)?;
                    i += 2;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => i += 1,
                _ => {
                    return Err(err(
                        "not a ROS argument the nodes know (-p, --param, --params-file, -r, --remap, --log-level)",
                    ));
                }
            }
        }
        Ok(out)
    }

    /// The node's name: `-r __node:=` if given, else `default`.
    #[must_use]
    pub fn node_name_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.node_name.as_deref().unwrap_or(default)
    }

    /// The node's namespace: `-r __ns:=` if given, else `/`.
    #[must_use]
    pub fn namespace(&self) -> &str {
        self.namespace.as_deref().unwrap_or("/")
    }
}

/// Splits `a:=b` at the first `:=`.
fn split_rule(rule: &str) -> Option<(&str, &str)> {
    let (a, b) = rule.split_once(":=")?;
    (!a.is_empty()).then_some((a, b))
}

/// Reads a parameter value as `ros2 run` does: YAML (`true`, `3`, `2.5`, `[1, 2]`, text).
///
/// # Errors
///
/// What is wrong with the text, for the caller's message.
pub fn parse_value(text: &str) -> Result<ParamValue, String> {
    let docs = yaml_rust::YamlLoader::load_from_str(text)
        .map_err(|e| format!("the value is not YAML: {e}"))?;
    match docs.as_slice() {
        [] => Ok(ParamValue::String(String::new())),
        [doc] => crate::params::from_yaml(doc).map_err(|why| format!("the value {why}")),
        _ => Err("the value holds several YAML documents".to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RosArgs, Error> {
        RosArgs::parse(args.iter().map(|s| (*s).to_owned()))
    }

    #[test]
    fn values_are_typed_as_yaml() {
        let a = parse(&[
            "--ros-args",
            "-p",
            "rate_hz:=500",
            "--param",
            "scale:=2.5",
            "-p",
            "armed:=true",
            "-p",
            "frame:=leader_base",
            "-p",
            "box:=[0.2, -0.6, 1]",
            "-p",
            "empty:=",
        ])
        .unwrap();
        assert_eq!(
            a.params,
            vec![
                ("rate_hz".to_owned(), ParamValue::Int(500)),
                ("scale".to_owned(), ParamValue::Double(2.5)),
                ("armed".to_owned(), ParamValue::Bool(true)),
                ("frame".to_owned(), ParamValue::String("leader_base".into())),
                (
                    "box".to_owned(),
                    ParamValue::List(vec![
                        ParamValue::Double(0.2),
                        ParamValue::Double(-0.6),
                        ParamValue::Int(1)
                    ])
                ),
                ("empty".to_owned(), ParamValue::String(String::new())),
            ]
        );
    }

    #[test]
    fn remaps_namespace_node_and_files() {
        let a = parse(&[
            "--ros-args",
            "--params-file",
            "a.yaml",
            "-r",
            "__ns:=lab",
            "--remap",
            "__node:=cmd2",
            "-r",
            "commander:leader/pose:=/sigma7/pose",
            "--log-level",
            "debug",
            "--",
            "--ros-args",
            "-r",
            "~/modes:=modes",
        ])
        .unwrap();
        assert_eq!(a.params_files, vec![PathBuf::from("a.yaml")]);
        assert_eq!(a.namespace(), "/lab");
        assert_eq!(a.node_name_or("commander"), "cmd2");
        assert_eq!(
            a.remaps,
            vec![
                Remap {
                    node: Some("commander".into()),
                    from: "leader/pose".into(),
                    to: "/sigma7/pose".into()
                },
                Remap {
                    node: None,
                    from: "~/modes".into(),
                    to: "modes".into()
                }
            ]
        );
    }

    #[test]
    fn malformed_arguments_are_named_with_their_position() {
        let e = parse(&["--ros-args", "-p", "rate_hz=500"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "command line: argument 3 `rate_hz=500`: a parameter is `name:=value`"
        );
        let e = parse(&["--ros-args", "-p"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "command line: argument 2 `-p`: needs a value after it"
        );
        let e = parse(&["--rate", "5"]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("command line: argument 1 `--rate`"),
            "{e}"
        );
        let e = parse(&["--ros-args", "-r", "leader pose:=x"]).unwrap_err();
        assert!(e.to_string().contains("argument 3"), "{e}");
        let e = parse(&["--ros-args", "-r", "__node:=9x"]).unwrap_err();
        assert!(e.to_string().contains("does not start with a digit"), "{e}");
        let e = parse(&["--ros-args", "-p", "x:=[1, 2"]).unwrap_err();
        assert!(e.to_string().contains("not YAML"), "{e}");
        let e = parse(&["--ros-args", "--frobnicate"]).unwrap_err();
        assert!(e.to_string().contains("not a ROS argument"), "{e}");
    }

    #[test]
    fn the_item_count_is_bounded() {
        let mut argv = vec!["--ros-args".to_owned()];
        for i in 0..=MAX_ITEMS {
            argv.push("-p".to_owned());
            argv.push(format!("p{i}:=1"));
        }
        let e = RosArgs::parse(argv).unwrap_err();
        assert!(e.to_string().contains("more than 1000"), "{e}");
    }
}
