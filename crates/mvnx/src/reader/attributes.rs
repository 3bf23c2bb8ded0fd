//! Attribute look-ups shared by the header and the frames: optional, required, parsed.

use crate::{Location, MvnxError};

pub(super) fn optional<'a>(attributes: &'a [(String, String)], name: &str) -> Option<&'a str> {
    attributes
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

pub(super) fn required<'a>(
    attributes: &'a [(String, String)],
    element: &str,
    name: &'static str,
    location: Location,
) -> Result<&'a str, MvnxError> {
    optional(attributes, name).ok_or_else(|| MvnxError::MissingAttribute {
        element: element.to_owned(),
        attribute: name,
        location,
    })
}

pub(super) fn parse_attr<T: std::str::FromStr>(
    attributes: &[(String, String)],
    element: &str,
    name: &'static str,
    location: Location,
    expected: &'static str,
) -> Result<Option<T>, MvnxError> {
    optional(attributes, name)
        .map(|v| {
            v.trim()
                .parse::<T>()
                .map_err(|_| MvnxError::InvalidAttribute {
                    element: element.to_owned(),
                    attribute: name,
                    value: v.chars().take(64).collect(),
                    expected,
                    location,
                })
        })
        .transpose()
}
