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
    serde_path_to_error::deserialize(merged).map_err(|e| {
        let at = e.path().to_string();
        RuntimeError::BadSetting {
            path: if at == "." {
                prefix.to_owned()
            } else {
                format!("{prefix}.{at}")
            },
            message: e.into_inner().to_string(),
        }
    })
}

/// Whether `a` and `b` are the two shapes of one enum field: a unit variant (`"sharp"`) and a
/// variant with fields (`{"hysteresis": {...}}`), which replace each other whole.
fn enum_variants(a: &Value, b: &Value) -> bool {
    let one_key = |v: &Value| v.as_object().is_some_and(|o| o.len() == 1);
    (a.is_string() && one_key(b)) || (one_key(a) && b.is_string())
}

fn merge(base: &mut Value, overrides: &Value, path: &str) -> Result<(), RuntimeError> {
    if enum_variants(base, overrides) {
        // Deserialising the merged value checks the variant's name and fields.
        *base = overrides.clone();
        return Ok(());
    }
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
    fn an_enum_field_takes_a_variant_with_fields_or_a_unit_one() {
        use modal_controller::Boundary;
        let sharp = MultimodalSettings::default();
        assert_eq!(sharp.boundary, Boundary::Sharp);
        let banded: MultimodalSettings = overlay(
            &sharp,
            &serde_json::json!({ "boundary": { "hysteresis": { "band_m": 0.003, "band_rad": 0.0175 } } }),
            "s",
        )
        .unwrap();
        assert_eq!(
            banded.boundary,
            Boundary::Hysteresis {
                band_m: 0.003,
                band_rad: 0.0175
            }
        );
        let back: MultimodalSettings =
            overlay(&banded, &serde_json::json!({ "boundary": "sharp" }), "s").unwrap();
        assert_eq!(back.boundary, Boundary::Sharp);
        // Fields of the variant merge over the variant's: one band changed, the other kept.
        let wider: MultimodalSettings = overlay(
            &banded,
            &serde_json::json!({ "boundary": { "hysteresis": { "band_m": 0.005 } } }),
            "s",
        )
        .unwrap();
        assert_eq!(
            wider.boundary,
            Boundary::Hysteresis {
                band_m: 0.005,
                band_rad: 0.0175
            }
        );
        // A variant that does not exist is refused by name, at its path.
        let e = overlay(&sharp, &serde_json::json!({ "boundary": "soft" }), "s").unwrap_err();
        assert!(
            e.to_string().starts_with("setting s.boundary: ") && e.to_string().contains("soft"),
            "{e}"
        );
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
