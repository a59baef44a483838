//! Edits of a scenario's JSON value by a field path such as `plant.delay_s` or
//! `disturbance.components.0.offset` (object keys and array indices joined by dots). The edited
//! value is then re-validated through the typed loader, so an edit can never bypass a check.

use serde_json::Value;

/// Sets the number at `path` in `value` to `x`. The field must exist and hold a number (or
/// `null`, an optional number); a field that holds an integer takes `x` as an integer when `x`
/// is whole (so `tuning.population` stays an integer).
///
/// # Errors
/// A message naming the path and the part of it that matches nothing (or holds no number), or a
/// non-finite `x`.
pub fn set_number(value: &mut Value, path: &str, x: f64) -> Result<(), String> {
    let slot = lookup_mut(value, path)?;
    let integer = slot.is_i64() || slot.is_u64();
    match slot {
        Value::Number(_) | Value::Null => {}
        other => {
            return Err(format!(
                "path {path} holds {}, not a number",
                kind_of(other)
            ));
        }
    }
    let n = if integer && x.fract() == 0.0 && x.abs() < 9.0e15 {
        serde_json::Number::from(x as i64)
    } else {
        serde_json::Number::from_f64(x)
            .ok_or_else(|| format!("path {path}: value {x} is not finite"))?
    };
    *slot = Value::Number(n);
    Ok(())
}

/// Checks that `path` names a number (or `null`) in `value`.
///
/// # Errors
/// As [`set_number`].
pub fn check_number(value: &Value, path: &str) -> Result<(), String> {
    let mut v = value.clone();
    let slot = lookup_mut(&mut v, path)?;
    match slot {
        Value::Number(_) | Value::Null => Ok(()),
        other => Err(format!(
            "path {path} holds {}, not a number",
            kind_of(other)
        )),
    }
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

fn lookup_mut<'v>(value: &'v mut Value, path: &str) -> Result<&'v mut Value, String> {
    if path.is_empty() {
        return Err("an empty path".to_owned());
    }
    let mut here = value;
    // The messages' texts are built only on failure (a sweep edits every cell's scenario).
    let mut walked = 0usize;
    for seg in path.split('.') {
        let at = || match walked {
            0 => "the scenario".to_owned(),
            n => path[..n].to_owned(),
        };
        here = match here {
            Value::Object(map) => {
                if !map.contains_key(seg) {
                    let keys: Vec<&str> = map.keys().map(String::as_str).collect();
                    return Err(format!(
                        "path {path} matches nothing: {} has no field {seg:?} (its fields: {})",
                        at(),
                        keys.join(", ")
                    ));
                }
                map.get_mut(seg)
                    .ok_or_else(|| format!("path {path} matches nothing at {seg:?}"))?
            }
            Value::Array(items) => {
                let len = items.len();
                let i: usize = seg.parse().map_err(|_| {
                    format!(
                        "path {path} matches nothing: {} is a list, {seg:?} is not an index",
                        at()
                    )
                })?;
                items.get_mut(i).ok_or_else(|| {
                    format!(
                        "path {path} matches nothing: {} has {len} entries, no index {i}",
                        at()
                    )
                })?
            }
            other => {
                return Err(format!(
                    "path {path} matches nothing: {} is {}, it has no field {seg:?}",
                    at(),
                    kind_of(other)
                ));
            }
        };
        // The walked prefix: this segment and the dot before it.
        walked += if walked == 0 {
            seg.len()
        } else {
            seg.len() + 1
        };
    }
    Ok(here)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn edits_objects_and_lists_and_names_what_is_missing() {
        let mut v =
            json!({"plant": {"delay_s": 0.1}, "d": {"c": [{"offset": 7.0}]}, "n": 3, "s": "x"});
        set_number(&mut v, "plant.delay_s", 0.2).unwrap();
        set_number(&mut v, "d.c.0.offset", 5.5).unwrap();
        set_number(&mut v, "n", 4.0).unwrap();
        assert_eq!(v["plant"]["delay_s"], json!(0.2));
        assert_eq!(v["d"]["c"][0]["offset"], json!(5.5));
        assert_eq!(v["n"], json!(4));
        let e = set_number(&mut v, "plant.delay", 1.0).unwrap_err();
        assert!(e.contains("plant.delay") && e.contains("\"delay\""), "{e}");
        let e = set_number(&mut v, "d.c.3.offset", 1.0).unwrap_err();
        assert!(e.contains("1 entries, no index 3"), "{e}");
        let e = set_number(&mut v, "s", 1.0).unwrap_err();
        assert!(e.contains("a string"), "{e}");
        assert!(set_number(&mut v, "n", f64::NAN).is_err());
    }
}
