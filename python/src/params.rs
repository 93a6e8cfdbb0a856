//! Building `EnvParams` from Python: an optional TOML file plus a JSON object of overrides.
//!
//! Why JSON overrides merged into the serialised defaults: every `EnvParams` field is then
//! settable from Python with the same names and units as the TOML files, with no second
//! list of fields to keep in sync; unknown keys are errors naming the key, exactly as in
//! the TOML files (`deny_unknown_fields`).

use env::EnvParams;
use serde_json::Value;

/// `base` (TOML text, or the defaults when `None`) with the JSON object `overrides_json`
/// merged in (nested objects merge key by key), validated.
pub fn build_params(base_toml: Option<&str>, overrides_json: &str) -> Result<EnvParams, String> {
    let base = match base_toml {
        Some(t) => EnvParams::from_toml(t).map_err(|e| e.to_string())?,
        None => EnvParams::default(),
    };
    let overrides: Value = serde_json::from_str(overrides_json)
        .map_err(|e| format!("env parameters: not a JSON object: {e}"))?;
    let Value::Object(_) = overrides else {
        return Err("env parameters: overrides must be a JSON object".into());
    };
    let mut v = serde_json::to_value(&base).map_err(|e| format!("env parameters: {e}"))?;
    merge(&mut v, overrides, "")?;
    let p: EnvParams = serde_json::from_value(v).map_err(|e| format!("bad env parameters: {e}"))?;
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

fn merge(dst: &mut Value, src: Value, prefix: &str) -> Result<(), String> {
    match (dst, src) {
        (Value::Object(d), Value::Object(s)) => {
            for (k, x) in s {
                let name = format!("{prefix}{k}");
                match d.get_mut(&k) {
                    Some(slot @ Value::Object(_)) if x.is_object() => {
                        merge(slot, x, &format!("{name}."))?
                    }
                    Some(slot) => *slot = x,
                    None => {
                        let known: Vec<&str> = d.keys().map(|k| k.as_str()).collect();
                        return Err(format!(
                            "unknown env parameter '{name}' (known: {})",
                            known.join(", ")
                        ));
                    }
                }
            }
            Ok(())
        }
        (d, s) => {
            *d = s;
            Ok(())
        }
    }
}
