//! Settings given in part, merged over complete ones: the one way adapters apply what a user
//! wrote (a scenario's `[controller.settings]` table, a parameters file) to a controller's
//! settings, instead of mapping fields one by one.
//!
//! The base is serialised, the overrides are merged into it key by key (tables recursively,
//! anything else replaced), and the result is deserialised. A key the base does not have is an
//! error naming its dotted path and the keys allowed there, so a typo is never ignored; a value
//! of the wrong type is an error naming its path.

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::RuntimeError;

/// `base` with `overrides` (a JSON object of some of its fields, nested as `base` is) merged
/// over it. `prefix` is where the overrides came from (`controller.settings`), for errors.
///
/// # Errors
/// [`RuntimeError::UnknownSetting`] for a key `base` does not have,
/// [`RuntimeError::BadSetting`] for a value of the wrong type or shape.
pub fn overlay<T: Serialize + DeserializeOwned>(
    base: &T,
    overrides: &Value,
    prefix: &str,
) -> Result<T, RuntimeError> {
    let mut merged = serde_json::to_value(base).map_err(|e| RuntimeError::BadSetting {
        path: prefix.to_owned(),
        message: e.to_string(),
    })?;
    merge(&mut merged, overrides, prefix)?;
    serde_json::from_value(merged).map_err(|e| RuntimeError::BadSetting {
        path: prefix.to_owned(),
        message: e.to_string(),
    })
}

fn merge(base: &mut Value, overrides: &Value, path: &str) -> Result<(), RuntimeError> {
    let (Value::Object(base), Value::Object(overrides)) = (&mut *base, overrides) else {
        return match (base.is_object(), overrides.is_object()) {
            (true, false) => Err(RuntimeError::BadSetting {
                path: path.to_owned(),
                message: format!("expected a table of settings, found {overrides}"),
            }),
            (false, true) => Err(RuntimeError::BadSetting {
                path: path.to_owned(),
                message: format!("expected a value like {base}, found a table"),
            }),
            _ => {
                if std::mem::discriminant(&*base) != std::mem::discriminant(overrides)
                    && !(base.is_number() && overrides.is_number())
                    && !base.is_null()
                {
                    return Err(RuntimeError::BadSetting {
                        path: path.to_owned(),
                        message: format!("expected a value like {base}, found {overrides}"),
                    });
                }
                *base = overrides.clone();
                Ok(())
            }
        };
    };
    for (key, value) in overrides {
        let child = format!("{path}.{key}");
        let Some(slot) = base.get_mut(key) else {
            return Err(RuntimeError::UnknownSetting {
                path: child,
                known: base.keys().cloned().collect::<Vec<_>>().join(", "),
            });
        };
        merge(slot, value, &child)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use modal_controller::MultimodalSettings;

    #[test]
    fn given_fields_change_and_every_other_stays_the_presets() {
        let base = MultimodalSettings::thesis();
        let overrides = serde_json::json!({
            "velocity_scale_m_per_s_per_n": 0.03,
            "guidance": { "stiffness_n_per_m": 150.0 }
        });
        let got: MultimodalSettings = overlay(&base, &overrides, "controller.settings").unwrap();
        let mut want = MultimodalSettings::thesis();
        want.velocity_scale_m_per_s_per_n = 0.03;
        want.guidance.stiffness_n_per_m = 150.0;
        assert_eq!(got, want);
        // Nothing given: the base itself.
        let same: MultimodalSettings =
            overlay(&base, &serde_json::json!({}), "controller.settings").unwrap();
        assert_eq!(same, base);
    }

    #[test]
    fn a_typo_or_a_wrong_type_is_named_by_its_path() {
        let base = MultimodalSettings::default();
        let typo = overlay(
            &base,
            &serde_json::json!({ "guidance": { "stifness_n_per_m": 1.0 } }),
            "controller.settings",
        )
        .unwrap_err();
        let text = typo.to_string();
        assert!(
            text.starts_with("unknown setting controller.settings.guidance.stifness_n_per_m")
                && text.contains("stiffness_n_per_m"),
            "{text}"
        );
        let wrong = overlay(
            &base,
            &serde_json::json!({ "velocity_scale_m_per_s_per_n": "fast" }),
            "controller.settings",
        )
        .unwrap_err();
        assert!(
            wrong
                .to_string()
                .starts_with("setting controller.settings.velocity_scale_m_per_s_per_n: expected"),
            "{wrong}"
        );
        let table = overlay(
            &base,
            &serde_json::json!({ "guidance": 3.0 }),
            "controller.settings",
        )
        .unwrap_err();
        assert!(
            table.to_string().contains("found a table")
                || table.to_string().contains("expected a table"),
            "{table}"
        );
    }
}
