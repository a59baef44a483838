//! Inputs and choices: every constant the paper does not print, with its value in each scenario
//! and its origin (paper, derived, choice, calibrated).

use std::fmt::{self, Write as _};

use serde_json::Value;
use tautline_model::format::significant;

use super::Ctx;

/// A scenario value as the table prints it.
fn value_text(v: &Value, null_means: Option<&str>) -> String {
    match v {
        Value::Number(n) => n
            .as_f64()
            .map_or_else(|| n.to_string(), |x| significant(x, 6)),
        Value::String(s) => s.clone(),
        Value::Bool(b) => if *b { "on" } else { "off" }.to_owned(),
        Value::Null => null_means.map_or("unset".to_owned(), |m| format!("unset (= {m})")),
        other => other.to_string(),
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    writeln!(o, "## Inputs and choices\n")?;
    writeln!(
        o,
        "Every constant of the scenario files that the paper does not print, with its value in each \
         scenario the run used and where it comes from: *paper* (printed), *derived* (follows from \
         printed values or figures), *choice* (the paper prints nothing; a defensible default) or \
         **calibrated** (chosen so that results land near Table 2: agreement there is by \
         construction). From `fixtures/paper/choices.json`; the values are read from `inputs/`.\n"
    )?;
    let names: Vec<&str> = c.scenarios.iter().map(|sc| sc.name.as_str()).collect();
    write!(o, "| constant | scenario field |")?;
    for n in &names {
        write!(o, " `{n}` |")?;
    }
    writeln!(o, " why |")?;
    write!(o, "|---|---|")?;
    for _ in &names {
        write!(o, "---|")?;
    }
    writeln!(o, "---|")?;
    for row in &c.s.inputs {
        write!(o, "| {} | `{}` |", row.symbol, row.field)?;
        for n in &names {
            match (row.values.get(*n), row.origin.get(*n)) {
                (Some(v), Some(origin)) => {
                    let unit = if row.unit.is_empty() || !v.is_number() {
                        String::new()
                    } else {
                        format!(" {}", row.unit)
                    };
                    let tag = match origin {
                        tautline_model::choices::Origin::Calibrated => "**calibrated**".to_owned(),
                        other => format!("*{}*", other.name()),
                    };
                    write!(
                        o,
                        " {}{unit} ({tag}) |",
                        value_text(v, row.null_means.as_deref())
                    )?;
                }
                _ => write!(o, " - |")?,
            }
        }
        writeln!(o, " {} |", row.why)?;
    }
    writeln!(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_print_in_their_kind() {
        assert_eq!(value_text(&serde_json::json!(0.5), None), "0.5");
        assert_eq!(value_text(&serde_json::json!("signed"), None), "signed");
        assert_eq!(value_text(&serde_json::json!(true), None), "on");
        assert_eq!(
            value_text(&Value::Null, Some("tau_max")),
            "unset (= tau_max)"
        );
        assert_eq!(value_text(&serde_json::json!(617), None), "617");
    }
}
