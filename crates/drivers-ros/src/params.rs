//! Node parameters: a small port over the ROS parameter server, typed getters with range
//! checks, and an in-memory source for tests.
//!
//! The ROS adapter implements [`ParamSource`] over rosrust's parameter API; everything that
//! interprets values (types, defaults, ranges) lives here so that it is tested without ROS.

use std::collections::BTreeMap;

use crate::Error;

/// One parameter value, as the ROS parameter server (XML-RPC) holds it.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `true` / `false`.
    Bool(bool),
    /// A 32-bit integer.
    Int(i64),
    /// A double.
    Double(f64),
    /// A string.
    String(String),
    /// A list (only lists of numbers are read here).
    List(Vec<ParamValue>),
    /// A struct (a namespace of parameters read as one value, e.g. `~settings`).
    Struct(BTreeMap<String, ParamValue>),
}

impl ParamValue {
    /// The value as JSON (a struct as an object, an integer as a number), for settings tables
    /// merged with teleop-runtime's `overlay`.
    #[must_use]
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value;
        match self {
            Self::Bool(b) => Value::Bool(*b),
            Self::Int(i) => Value::from(*i),
            Self::Double(x) => serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number),
            Self::String(s) => Value::String(s.clone()),
            Self::List(items) => Value::Array(items.iter().map(Self::to_json).collect()),
            Self::Struct(fields) => Value::Object(
                fields
                    .iter()
                    .map(|(k, v)| (k.clone(), v.to_json()))
                    .collect(),
            ),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Int(i) => write!(f, "{i}"),
            Self::Double(x) => write!(f, "{x}"),
            Self::String(s) => write!(f, "{s:?}"),
            Self::List(items) => {
                f.write_str("[")?;
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{item}")?;
                }
                f.write_str("]")
            }
            Self::Struct(fields) => {
                f.write_str("{")?;
                for (i, (key, item)) in fields.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{key}: {item}")?;
                }
                f.write_str("}")
            }
        }
    }
}

/// Where a node reads its parameters: the ROS parameter server, or a map in tests.
///
/// Names are as the node asks for them, private ones with a leading `~` (`~rate_hz`).
pub trait ParamSource {
    /// The value of `name`, `None` when unset.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] when the value exists but cannot be read (e.g. a struct).
    fn get(&self, name: &str) -> Result<Option<ParamValue>, Error>;
}

/// An in-memory [`ParamSource`] (tests, or a node embedded in a program without ROS).
#[derive(Debug, Clone, Default)]
pub struct MapParams {
    values: BTreeMap<String, ParamValue>,
}

impl MapParams {
    /// No parameters set: every getter returns its default.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `name` (builder style).
    #[must_use]
    pub fn with(mut self, name: &str, value: ParamValue) -> Self {
        self.values.insert(name.to_owned(), value);
        self
    }

    /// Sets `name`.
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.values.insert(name.to_owned(), value);
    }

    /// A node's private parameters from its namespace read as one struct (one `getParam` of
    /// the node's name instead of one per parameter): each member `key` becomes `~key`.
    #[must_use]
    pub fn from_private_namespace(namespace: BTreeMap<String, ParamValue>) -> Self {
        Self {
            values: namespace
                .into_iter()
                .map(|(k, v)| (format!("~{k}"), v))
                .collect(),
        }
    }
}

impl ParamSource for MapParams {
    fn get(&self, name: &str) -> Result<Option<ParamValue>, Error> {
        Ok(self.values.get(name).cloned())
    }
}

/// A number parameter (an integer is accepted where a double is asked for), `default` when
/// unset, checked to lie in `[min, max]`.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a non-number, NaN, or a value out of range.
pub fn f64_in(
    source: &dyn ParamSource,
    name: &str,
    default: f64,
    min: f64,
    max: f64,
) -> Result<f64, Error> {
    let Some(value) = source.get(name)? else {
        return Ok(default);
    };
    let x = as_f64(&value).ok_or_else(|| Error::invalid(name, &value, "a number"))?;
    if x.is_finite() && x >= min && x <= max {
        Ok(x)
    } else {
        Err(Error::invalid(
            name,
            x,
            format!("a finite number in [{min}, {max}]"),
        ))
    }
}

/// Like [`f64_in`] for an optional limit: unset gives `default`, and a value `<= 0` switches
/// the limit off (`None`).
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a non-number, NaN, or a value above `max`.
pub fn optional_limit(
    source: &dyn ParamSource,
    name: &str,
    default: Option<f64>,
    max: f64,
) -> Result<Option<f64>, Error> {
    let Some(value) = source.get(name)? else {
        return Ok(default);
    };
    let x = as_f64(&value).ok_or_else(|| Error::invalid(name, &value, "a number"))?;
    if x.is_nan() || x > max {
        return Err(Error::invalid(
            name,
            x,
            format!("a number <= {max} (0 or less switches the limit off)"),
        ));
    }
    Ok((x > 0.0).then_some(x))
}

/// A string parameter, `default` when unset.
///
/// # Errors
///
/// [`Error::InvalidParameter`] when the value is not a string.
pub fn string(source: &dyn ParamSource, name: &str, default: &str) -> Result<String, Error> {
    match source.get(name)? {
        None => Ok(default.to_owned()),
        Some(ParamValue::String(s)) => Ok(s),
        Some(other) => Err(Error::invalid(name, other, "a string")),
    }
}

/// A required string parameter.
///
/// # Errors
///
/// [`Error::MissingParameter`] when unset or empty, [`Error::InvalidParameter`] when not a
/// string.
pub fn required_string(
    source: &dyn ParamSource,
    name: &str,
    hint: &'static str,
) -> Result<String, Error> {
    match source.get(name)? {
        None => Err(Error::MissingParameter {
            name: name.to_owned(),
            hint,
        }),
        Some(ParamValue::String(s)) if s.trim().is_empty() => Err(Error::MissingParameter {
            name: name.to_owned(),
            hint,
        }),
        Some(ParamValue::String(s)) => Ok(s),
        Some(other) => Err(Error::invalid(name, other, "a string")),
    }
}

/// A string parameter that must be one of `choices` (the first is the default).
///
/// # Errors
///
/// [`Error::InvalidParameter`] for any other value.
pub fn choice(
    source: &dyn ParamSource,
    name: &str,
    choices: &[&'static str],
) -> Result<&'static str, Error> {
    let default = choices.first().copied().unwrap_or_default();
    let s = string(source, name, default)?;
    choices
        .iter()
        .copied()
        .find(|c| *c == s)
        .ok_or_else(|| Error::invalid(name, format!("{s:?}"), format!("one of {choices:?}")))
}

/// A list of exactly `N` numbers, `default` when unset.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a non-list, a wrong length or a non-finite element.
pub fn f64_array<const N: usize>(
    source: &dyn ParamSource,
    name: &str,
    default: [f64; N],
) -> Result<[f64; N], Error> {
    let Some(value) = source.get(name)? else {
        return Ok(default);
    };
    let allowed = || format!("a list of {N} finite numbers");
    let ParamValue::List(items) = &value else {
        return Err(Error::invalid(name, &value, allowed()));
    };
    if items.len() != N {
        return Err(Error::invalid(name, &value, allowed()));
    }
    let mut out = [0.0; N];
    for (slot, item) in out.iter_mut().zip(items) {
        match as_f64(item) {
            Some(x) if x.is_finite() => *slot = x,
            _ => return Err(Error::invalid(name, &value, allowed())),
        }
    }
    Ok(out)
}

/// A list of strings, `default` when unset.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a non-list or a non-string element.
pub fn string_list(
    source: &dyn ParamSource,
    name: &str,
    default: &[&str],
) -> Result<Vec<String>, Error> {
    let Some(value) = source.get(name)? else {
        return Ok(default.iter().map(|s| (*s).to_owned()).collect());
    };
    let ParamValue::List(items) = &value else {
        return Err(Error::invalid(name, &value, "a list of strings"));
    };
    items
        .iter()
        .map(|item| match item {
            ParamValue::String(s) => Ok(s.clone()),
            _ => Err(Error::invalid(name, &value, "a list of strings")),
        })
        .collect()
}

fn as_f64(value: &ParamValue) -> Option<f64> {
    match value {
        ParamValue::Double(x) => Some(*x),
        #[allow(clippy::cast_precision_loss, reason = "parameter integers are 32-bit")]
        ParamValue::Int(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unset_parameters_give_their_defaults() {
        let p = MapParams::new();
        assert_eq!(
            f64_in(&p, "~rate_hz", 1000.0, 1.0, 10_000.0).unwrap(),
            1000.0
        );
        assert_eq!(string(&p, "~frame", "world").unwrap(), "world");
        assert_eq!(choice(&p, "~sync", &["timer", "leader"]).unwrap(), "timer");
        assert_eq!(
            f64_array(&p, "~xyz", [1.0, 2.0, 3.0]).unwrap(),
            [1.0, 2.0, 3.0]
        );
        assert_eq!(
            optional_limit(&p, "~v", Some(0.25), 10.0).unwrap(),
            Some(0.25)
        );
    }

    #[test]
    fn integers_are_accepted_as_numbers() {
        let p = MapParams::new().with("~rate_hz", ParamValue::Int(500));
        assert_eq!(
            f64_in(&p, "~rate_hz", 1000.0, 1.0, 10_000.0).unwrap(),
            500.0
        );
    }

    #[test]
    fn out_of_range_and_wrong_types_name_the_parameter_and_the_range() {
        let p = MapParams::new()
            .with("~rate_hz", ParamValue::Double(0.0))
            .with("~frame", ParamValue::Int(3))
            .with("~sync", ParamValue::String("fast".into()))
            .with("~xyz", ParamValue::List(vec![ParamValue::Double(1.0)]))
            .with("~nan", ParamValue::Double(f64::NAN));
        let e = f64_in(&p, "~rate_hz", 1000.0, 1.0, 10_000.0)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "parameter `~rate_hz` is 0, allowed a finite number in [1, 10000]"
        );
        let e = string(&p, "~frame", "world").unwrap_err().to_string();
        assert_eq!(e, "parameter `~frame` is 3, allowed a string");
        let e = choice(&p, "~sync", &["timer", "leader"])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "parameter `~sync` is \"fast\", allowed one of [\"timer\", \"leader\"]"
        );
        let e = f64_array(&p, "~xyz", [0.0; 3]).unwrap_err().to_string();
        assert_eq!(
            e,
            "parameter `~xyz` is [1], allowed a list of 3 finite numbers"
        );
        assert!(f64_in(&p, "~nan", 1.0, 0.0, 2.0).is_err());
    }

    #[test]
    fn limits_switch_off_at_zero() {
        let p = MapParams::new().with("~v", ParamValue::Double(0.0));
        assert_eq!(optional_limit(&p, "~v", Some(0.25), 10.0).unwrap(), None);
    }

    #[test]
    fn required_strings_must_be_set_and_non_empty() {
        let p = MapParams::new().with("~empty", ParamValue::String("  ".into()));
        let e = required_string(&p, "~ew_file", "the EW file")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "parameter `~ew_file` is required: the EW file");
        assert!(required_string(&p, "~empty", "x").is_err());
    }
}
