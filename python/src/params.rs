//! Building `EnvParams` from Python: an optional TOML file plus a JSON object of overrides.
//!
//! Why JSON overrides merged into the file's own keys: every `EnvParams` field is settable
//! from Python with the same names and units as the TOML files, with no second list of
//! fields to keep in sync, and fields nobody set are filled by the same deserialiser the CLI
//! uses, so a partial `physics` table means the same in both (missing fields from its
//! `preset`, the `paper` scene by default). Unknown keys are errors naming the key with its
//! path (`physics.frction`), exactly as in the TOML files (`deny_unknown_fields`).

use env::EnvParams;
use serde_json::Value;

/// `base` (TOML text, or nothing) with the JSON object `overrides_json` merged in (nested
/// objects merge key by key), then read as `EnvParams` (defaults for what neither sets) and
/// validated.
pub fn build_params(base_toml: Option<&str>, overrides_json: &str) -> Result<EnvParams, String> {
    let mut raw = match base_toml {
        Some(t) => {
            EnvParams::from_toml(t).map_err(|e| e.to_string())?;
            toml::from_str::<Value>(t).map_err(|e| format!("env config: {e}"))?
        }
        None => Value::Object(Default::default()),
    };
    let overrides: Value = serde_json::from_str(overrides_json)
        .map_err(|e| format!("env parameters: not a JSON object: {e}"))?;
    let Value::Object(_) = overrides else {
        return Err("env parameters: overrides must be a JSON object".into());
    };
    let known =
        serde_json::to_value(EnvParams::default()).map_err(|e| format!("env parameters: {e}"))?;
    check_keys(&known, &overrides, "")?;
    merge(&mut raw, overrides);
    let p: EnvParams =
        serde_json::from_value(raw).map_err(|e| format!("bad env parameters: {e}"))?;
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

/// Every key of `src` must be a field of `known` (the defaults, serialised), recursively;
/// `physics.preset` is a key the physics table reads but does not write.
fn check_keys(known: &Value, src: &Value, prefix: &str) -> Result<(), String> {
    let (Value::Object(k), Value::Object(s)) = (known, src) else {
        return Ok(());
    };
    for (key, x) in s {
        let name = format!("{prefix}{key}");
        match k.get(key) {
            Some(slot) => check_keys(slot, x, &format!("{name}."))?,
            None if name == "physics.preset" => {}
            None => {
                let mut names: Vec<&str> = k.keys().map(|k| k.as_str()).collect();
                if prefix == "physics." {
                    names.push("preset");
                }
                return Err(format!(
                    "unknown env parameter '{name}' (known: {})",
                    names.join(", ")
                ));
            }
        }
    }
    Ok(())
}

/// `src` into `dst`: objects key by key, anything else replaces.
fn merge(dst: &mut Value, src: Value) {
    match (dst, src) {
        (Value::Object(d), Value::Object(s)) => {
            for (k, x) in s {
                match d.get_mut(&k) {
                    Some(slot @ Value::Object(_)) if x.is_object() => merge(slot, x),
                    _ => {
                        d.insert(k, x);
                    }
                }
            }
        }
        (d, s) => *d = s,
    }
}
