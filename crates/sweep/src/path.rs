//! Edits of a scenario's JSON value by a field path such as `plant.delay_s`,
//! `disturbance.components.0.offset` or `disturbance.components[0].offset` (the one grammar of
//! [`tautline_model::field_path::FieldPath`]). The edited
//! value is then re-validated through the typed loader, so an edit can never bypass a check.

use serde_json::Value;
use tautline_model::field_path::{FieldPath, Segment};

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
    let fp = FieldPath::parse(path)?;
    let mut here = value;
    // The messages' texts are built only on failure (a sweep edits every cell's scenario).
    for (n, seg) in fp.segments().iter().enumerate() {
        let at = || match n {
            0 => "the scenario".to_owned(),
            n => fp.prefix_text(n).to_owned(),
        };
        here = match (here, seg) {
            (_, Segment::All) => {
                return Err(format!(
                    "path {path}: * names every entry of a list, a sweep sets one field"
                ));
            }
            (Value::Object(map), seg) => {
                let key = seg.key_text();
                if !map.contains_key(&key) {
                    let keys: Vec<&str> = map.keys().map(String::as_str).collect();
                    return Err(format!(
                        "path {path} matches nothing: {} has no field {key:?} (its fields: {})",
                        at(),
                        keys.join(", ")
                    ));
                }
                map.get_mut(&key)
                    .ok_or_else(|| format!("path {path} matches nothing at {key:?}"))?
            }
            (Value::Array(items), Segment::Index(i)) => {
                let len = items.len();
                items.get_mut(*i).ok_or_else(|| {
                    format!(
                        "path {path} matches nothing: {} has {len} entries, no index {i}",
                        at()
                    )
                })?
            }
            (Value::Array(_), Segment::Key(k)) => {
                return Err(format!(
                    "path {path} matches nothing: {} is a list, {k:?} is not an index",
                    at()
                ));
            }
            (other, seg) => {
                return Err(format!(
                    "path {path} matches nothing: {} is {}, it has no field {:?}",
                    at(),
                    kind_of(other),
                    seg.key_text()
                ));
            }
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
