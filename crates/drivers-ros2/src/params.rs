//! ROS 2 parameters: `--params-file` YAML (`node: ros__parameters: {...}`) and `-p` overrides,
//! merged into one [`ParamSet`] that the nodes' cores read through drivers-ros's
//! [`ParamSource`] (a core's `~rate_hz` is the node's `rate_hz`).
//!
//! A parameters file holds one block per node, keyed by the node's name, its fully qualified
//! name (`/lab/commander`), or a wildcard (`/**`, `/**/commander`); blocks that name another
//! node are skipped. Nested maps become dotted names, as in ROS 2 (`qos: {leader: {depth: 5}}`
//! is `qos.leader.depth`). Files apply in order, then the `-p` overrides.

use std::collections::BTreeMap;

use drivers_ros::params::{ParamSource, ParamValue};
use yaml_rust::Yaml;

use crate::Error;
use crate::args::RosArgs;

/// The most parameters a node takes from its files (a bound on user-given counts).
pub const MAX_PARAMS: usize = 10_000;
/// The most elements of one list parameter.
pub const MAX_LIST: usize = 10_000;

/// A YAML value as a [`ParamValue`].
///
/// # Errors
///
/// The reason (null, a map, a nested list, too long a list), for the caller's message.
pub(crate) fn from_yaml(value: &Yaml) -> Result<ParamValue, String> {
    match value {
        Yaml::Boolean(b) => Ok(ParamValue::Bool(*b)),
        Yaml::Integer(i) => Ok(ParamValue::Int(*i)),
        Yaml::Real(_) => value
            .as_f64()
            .map(ParamValue::Double)
            .ok_or_else(|| "is not a number".to_owned()),
        Yaml::String(s) => Ok(ParamValue::String(s.clone())),
        Yaml::Array(items) => {
            if items.len() > MAX_LIST {
                return Err(format!("has more than {MAX_LIST} elements"));
            }
            items
                .iter()
                .map(|item| match item {
                    Yaml::Array(_) | Yaml::Hash(_) => Err(
                        "is a list of lists or maps (ROS 2 parameters are flat lists)".to_owned(),
                    ),
                    other => from_yaml(other),
                })
                .collect::<Result<Vec<_>, _>>()
                .map(ParamValue::List)
        }
        Yaml::Null => Err("is empty (null)".to_owned()),
        Yaml::Hash(_) => Err("is a map".to_owned()),
        Yaml::Alias(_) | Yaml::BadValue => Err("is not a plain YAML value".to_owned()),
    }
}

/// Whether a parameters-file key names the node `name` in namespace `ns`.
fn key_matches(key: &str, ns: &str, name: &str) -> bool {
    let fq = if ns == "/" {
        format!("/{name}")
    } else {
        format!("{ns}/{name}")
    };
    key == name || key == fq || key == "/**" || key == format!("/**/{name}")
}

/// A node's parameters, from its files and overrides.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSet {
    values: BTreeMap<String, ParamValue>,
}

impl ParamSet {
    /// Reads every `--params-file` of `args` for node `name` in namespace `ns`, then applies
    /// the `-p` overrides.
    ///
    /// # Errors
    ///
    /// [`Error::ParamsFile`] for an unreadable or malformed file.
    pub fn load(args: &RosArgs, ns: &str, name: &str) -> Result<Self, Error> {
        let mut set = Self::default();
        for path in &args.params_files {
            let text = std::fs::read_to_string(path).map_err(|e| Error::ParamsFile {
                path: path.clone(),
                reason: format!("cannot read it: {e}"),
            })?;
            set.merge_yaml(&text, ns, name)
                .map_err(|reason| Error::ParamsFile {
                    path: path.clone(),
                    reason,
                })?;
        }
        for (k, v) in &args.params {
            set.values.insert(k.clone(), v.clone());
        }
        Ok(set)
    }

    /// Merges one parameters file's text (later values win).
    ///
    /// # Errors
    ///
    /// The reason, naming the line (syntax) or the parameter's path (a bad value).
    pub fn merge_yaml(&mut self, text: &str, ns: &str, name: &str) -> Result<(), String> {
        let docs = yaml_rust::YamlLoader::load_from_str(text).map_err(|e| e.to_string())?;
        for doc in &docs {
            let Yaml::Hash(nodes) = doc else {
                return Err("the top level is not a map of node names".to_owned());
            };
            for (key, block) in nodes {
                let Some(key) = key.as_str() else {
                    return Err(format!("top-level key {key:?} is not a node name"));
                };
                if !key_matches(key, ns, name) {
                    continue;
                }
                let Some(params) = block["ros__parameters"].as_hash() else {
                    return Err(format!("`{key}` has no `ros__parameters` map"));
                };
                for (k, v) in params {
                    let k = k
                        .as_str()
                        .ok_or_else(|| format!("{key}.ros__parameters: key {k:?} is not a name"))?;
                    self.insert_nested(k, v, &format!("{key}.ros__parameters"))?;
                }
            }
        }
        Ok(())
    }

    fn insert_nested(&mut self, name: &str, value: &Yaml, at: &str) -> Result<(), String> {
        if let Yaml::Hash(map) = value {
            for (k, v) in map {
                let k = k
                    .as_str()
                    .ok_or_else(|| format!("{at}.{name}: key {k:?} is not a name"))?;
                self.insert_nested(&format!("{name}.{k}"), v, at)?;
            }
            return Ok(());
        }
        if self.values.len() >= MAX_PARAMS && !self.values.contains_key(name) {
            return Err(format!("more than {MAX_PARAMS} parameters"));
        }
        let v = from_yaml(value).map_err(|why| format!("{at}.{name} {why}"))?;
        self.values.insert(name.to_owned(), v);
        Ok(())
    }

    /// Sets one parameter (tests, defaults).
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.values.insert(name.to_owned(), value);
    }

    /// The names set, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }
}

impl ParamSource for ParamSet {
    /// A parameter by name; a name that is the prefix of dotted ones (`settings` of
    /// `settings.guidance.max_force_n`) is their table, nested as the dots say, so that a core
    /// reading a table (the commander's `~settings`) sees what ROS 2's flat names hold.
    fn get(&self, name: &str) -> Result<Option<ParamValue>, drivers_ros::Error> {
        let key = name.strip_prefix('~').unwrap_or(name);
        if let Some(value) = self.values.get(key) {
            return Ok(Some(value.clone()));
        }
        let prefix = format!("{key}.");
        let mut table = BTreeMap::new();
        for (name, value) in self.values.range(prefix.clone()..) {
            let Some(path) = name.strip_prefix(&prefix) else {
                break;
            };
            insert_path(&mut table, path, value.clone()).map_err(|why| {
                drivers_ros::Error::InvalidParameter {
                    name: name.clone(),
                    value: value.to_string(),
                    allowed: why,
                }
            })?;
        }
        Ok((!table.is_empty()).then_some(ParamValue::Struct(table)))
    }
}

/// Puts `value` at the dotted `path` of `table`.
fn insert_path(
    table: &mut BTreeMap<String, ParamValue>,
    path: &str,
    value: ParamValue,
) -> Result<(), String> {
    match path.split_once('.') {
        None => {
            if table.contains_key(path) {
                return Err(format!("a value, not a table beside `{path}.*`"));
            }
            table.insert(path.to_owned(), value);
            Ok(())
        }
        Some((head, rest)) => match table
            .entry(head.to_owned())
            .or_insert_with(|| ParamValue::Struct(BTreeMap::new()))
        {
            ParamValue::Struct(inner) => insert_path(inner, rest, value),
            _ => Err(format!("a table: `{head}` is also set as a value")),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_names_are_read_as_the_table_they_spell() {
        let mut set = ParamSet::default();
        set.merge_yaml(
            "commander:\n  ros__parameters:\n    settings:\n      velocity_scale_m_per_s_per_n: 0.03\n      guidance: {max_force_n: 5.0}\n",
            "/",
            "commander",
        )
        .unwrap();
        set.set(
            "settings.limits.max_linear_velocity_m_per_s",
            ParamValue::Double(0.1),
        );
        let table = |pairs: Vec<(&str, ParamValue)>| {
            ParamValue::Struct(pairs.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())
        };
        assert_eq!(
            set.get("~settings").unwrap(),
            Some(table(vec![
                (
                    "guidance",
                    table(vec![("max_force_n", ParamValue::Double(5.0))])
                ),
                (
                    "limits",
                    table(vec![(
                        "max_linear_velocity_m_per_s",
                        ParamValue::Double(0.1)
                    )])
                ),
                ("velocity_scale_m_per_s_per_n", ParamValue::Double(0.03)),
            ]))
        );
        assert_eq!(set.get("~settingsx").unwrap(), None);
        // The commander's core takes it as its `~settings` table.
        set.set("ew_file", ParamValue::String("ew.json".into()));
        let p = drivers_ros::commander::CommanderParams::from_source(&set).unwrap();
        assert_eq!(p.settings.guidance.max_force_n, 5.0);
        assert_eq!(p.settings.limits.max_linear_velocity_m_per_s, Some(0.1));
        assert_eq!(p.settings.velocity_scale_m_per_s_per_n, 0.03);
    }

    const FILE: &str = "
/**:
  ros__parameters:
    rate_hz: 500.0
commander:
  ros__parameters:
    controller: clutch
    safety_box_min_xyz: [0.2, -0.6, 0.1]
    qos:
      leader:
        reliability: best_effort
        depth: 5
follower:
  ros__parameters:
    rate_hz: 250.0
";

    #[test]
    fn blocks_of_the_node_and_wildcards_merge_nested_keys_dotted() {
        let mut set = ParamSet::default();
        set.merge_yaml(FILE, "/", "commander").unwrap();
        let names: Vec<&str> = set.names().collect();
        assert_eq!(
            names,
            [
                "controller",
                "qos.leader.depth",
                "qos.leader.reliability",
                "rate_hz",
                "safety_box_min_xyz"
            ]
        );
        assert_eq!(
            set.get("~rate_hz").unwrap(),
            Some(ParamValue::Double(500.0))
        );
        assert_eq!(
            set.get("qos.leader.depth").unwrap(),
            Some(ParamValue::Int(5))
        );
        // The follower's block is not the commander's.
        let mut f = ParamSet::default();
        f.merge_yaml(FILE, "/", "follower").unwrap();
        assert_eq!(f.get("rate_hz").unwrap(), Some(ParamValue::Double(250.0)));
        assert_eq!(f.get("controller").unwrap(), None);
    }

    #[test]
    fn fully_qualified_keys_need_the_namespace() {
        let text = "/lab/commander:\n  ros__parameters:\n    rate_hz: 100\n";
        let mut a = ParamSet::default();
        a.merge_yaml(text, "/lab", "commander").unwrap();
        assert_eq!(a.get("rate_hz").unwrap(), Some(ParamValue::Int(100)));
        let mut b = ParamSet::default();
        b.merge_yaml(text, "/", "commander").unwrap();
        assert_eq!(b.get("rate_hz").unwrap(), None);
    }

    #[test]
    fn overrides_win_over_files_and_later_files_over_earlier() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.yaml");
        let b = dir.path().join("b.yaml");
        std::fs::write(
            &a,
            "commander:\n  ros__parameters:\n    rate_hz: 1\n    x: 1\n",
        )
        .unwrap();
        std::fs::write(&b, "commander:\n  ros__parameters:\n    rate_hz: 2\n").unwrap();
        let argv = [
            "--ros-args",
            "--params-file",
            a.to_str().unwrap(),
            "--params-file",
            b.to_str().unwrap(),
            "-p",
            "x:=3",
        ];
        let args = RosArgs::parse(argv.iter().map(|s| (*s).to_owned())).unwrap();
        let set = ParamSet::load(&args, "/", "commander").unwrap();
        assert_eq!(set.get("rate_hz").unwrap(), Some(ParamValue::Int(2)));
        assert_eq!(set.get("x").unwrap(), Some(ParamValue::Int(3)));
    }

    #[test]
    fn malformed_files_name_the_line_or_the_parameter() {
        let mut set = ParamSet::default();
        let e = set
            .merge_yaml(
                "commander:\n  ros__parameters:\n    rate_hz: [1,\n",
                "/",
                "commander",
            )
            .unwrap_err();
        assert!(e.contains("line"), "{e}");
        let e = set
            .merge_yaml(
                "commander:\n  ros__parameters:\n    rate_hz:\n",
                "/",
                "commander",
            )
            .unwrap_err();
        assert_eq!(e, "commander.ros__parameters.rate_hz is empty (null)");
        let e = set
            .merge_yaml("commander:\n  rate_hz: 3\n", "/", "commander")
            .unwrap_err();
        assert_eq!(e, "`commander` has no `ros__parameters` map");
        let e = set
            .merge_yaml(
                "commander:\n  ros__parameters:\n    m: [[1], [2]]\n",
                "/",
                "commander",
            )
            .unwrap_err();
        assert!(
            e.contains("commander.ros__parameters.m is a list of lists"),
            "{e}"
        );
        let missing = RosArgs {
            params_files: vec!["/nonexistent/x.yaml".into()],
            ..RosArgs::default()
        };
        let e = ParamSet::load(&missing, "/", "commander").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("parameters file /nonexistent/x.yaml: cannot read it"),
            "{e}"
        );
    }
}
