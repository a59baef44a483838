//! The constants of the scenario files that the paper does not print, each with its origin
//! (`fixtures/paper/choices.json`), resolved against the scenario files a run used.
//!
//! A row names a field of the scenario schema by JSON pointer (`/plant/delay_s`), so the value a
//! report shows is always the one the run read, never a copy.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::ValidationError;
use crate::scenario::ScenarioParams;

/// Where a constant's value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// Printed in the paper.
    Paper,
    /// Follows from printed values or figures.
    Derived,
    /// The paper prints nothing; a defensible default.
    Choice,
    /// Chosen so that results land near the paper's Table 2: agreement there is by construction.
    Calibrated,
}

impl Origin {
    /// The word the report prints.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Derived => "derived",
            Self::Choice => "choice",
            Self::Calibrated => "calibrated",
        }
    }
}

/// One constant of the scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Choice {
    /// The paper's symbol or a short name.
    pub symbol: String,
    /// JSON pointer into a scenario file, e.g. `/plant/delay_s`.
    pub field: String,
    /// Unit (empty for none).
    pub unit: String,
    /// What a JSON `null` at the field means (e.g. `tau_max` for an absent `tau_hat`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub null_means: Option<String>,
    /// Origin per scenario name; scenarios not named here do not use the constant.
    pub origin: BTreeMap<String, Origin>,
    /// Why the value is what it is.
    pub why: String,
}

/// Which results of which scenario the calibrated constants were chosen to reproduce.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// The scenario whose constants were calibrated.
    pub scenario: String,
    /// Table 2's iterations (columns) whose values the calibration targeted.
    pub iterations: Vec<usize>,
    /// What was calibrated to what.
    pub why: String,
}

/// The contents of `fixtures/paper/choices.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Choices {
    /// What the file is.
    pub source: String,
    /// The constants.
    pub choices: Vec<Choice>,
    /// The calibration targets.
    pub calibration: Calibration,
}

/// One constant with the values the scenarios of a run gave it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputRow {
    /// The paper's symbol or a short name.
    pub symbol: String,
    /// JSON pointer into the scenario files.
    pub field: String,
    /// Unit (empty for none).
    pub unit: String,
    /// What a JSON `null` means.
    pub null_means: Option<String>,
    /// Scenario name -> the value in its file (as JSON).
    pub values: BTreeMap<String, serde_json::Value>,
    /// Scenario name -> origin.
    pub origin: BTreeMap<String, Origin>,
    /// Why the value is what it is.
    pub why: String,
}

impl Choices {
    /// Checks the file on its own: pointers start with `/`, every row names a scenario, no row is
    /// listed twice.
    pub fn check(&self, context: &str) -> Result<(), ValidationError> {
        let fail = |field: String, value: String, requirement: &str| ValidationError {
            context: context.to_owned(),
            field,
            value,
            requirement: requirement.to_owned(),
        };
        for (i, c) in self.choices.iter().enumerate() {
            if !c.field.starts_with('/') {
                return Err(fail(
                    format!("choices[{i}].field"),
                    format!("{:?}", c.field),
                    "must be a JSON pointer starting with /",
                ));
            }
            if c.origin.is_empty() {
                return Err(fail(
                    format!("choices[{i}].origin"),
                    "{}".to_owned(),
                    "must name at least one scenario",
                ));
            }
            if self.choices[..i].iter().any(|d| d.field == c.field) {
                return Err(fail(
                    format!("choices[{i}].field"),
                    format!("{:?}", c.field),
                    "is listed twice",
                ));
            }
        }
        Ok(())
    }

    /// The rows with their values in `scenarios` (each row's scenarios that are among them; a row
    /// none of them uses is left out). A pointer that does not resolve in a scenario that the row
    /// names is an error naming both.
    pub fn resolve(&self, scenarios: &[&ScenarioParams]) -> Result<Vec<InputRow>, ValidationError> {
        let docs: Vec<(&str, serde_json::Value)> = scenarios
            .iter()
            .map(|sc| {
                (
                    sc.name.as_str(),
                    serde_json::to_value(sc).unwrap_or(serde_json::Value::Null),
                )
            })
            .collect();
        let mut rows = Vec::new();
        for c in &self.choices {
            let mut values = BTreeMap::new();
            let mut origin = BTreeMap::new();
            for (name, doc) in &docs {
                let Some(o) = c.origin.get(*name) else {
                    continue;
                };
                let v = doc.pointer(&c.field).ok_or_else(|| ValidationError {
                    context: format!("choices of scenario {name}"),
                    field: c.field.clone(),
                    value: "missing".to_owned(),
                    requirement: "must name a field of the scenario file".to_owned(),
                })?;
                values.insert((*name).to_owned(), v.clone());
                origin.insert((*name).to_owned(), *o);
            }
            if !values.is_empty() {
                rows.push(InputRow {
                    symbol: c.symbol.clone(),
                    field: c.field.clone(),
                    unit: c.unit.clone(),
                    null_means: c.null_means.clone(),
                    values,
                    origin,
                    why: c.why.clone(),
                });
            }
        }
        Ok(rows)
    }

    /// Whether Table 2's value of `scenario` at `iteration` is a calibration target.
    #[must_use]
    pub fn is_calibrated(&self, scenario: &str, iteration: usize) -> bool {
        self.calibration.scenario == scenario && self.calibration.iterations.contains(&iteration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_resolves_in_the_shipped_scenarios() {
        let choices = crate::fixtures::load_choices().unwrap();
        let names = crate::fixtures::scenario_names().unwrap();
        let scenarios: Vec<crate::Scenario> = names
            .iter()
            .map(|n| crate::fixtures::load_scenario(n).unwrap())
            .collect();
        let params: Vec<&ScenarioParams> = scenarios.iter().map(|s| s.params()).collect();
        let rows = choices.resolve(&params).unwrap();
        assert_eq!(rows.len(), choices.choices.len(), "every row is used");
        let tau = rows.iter().find(|r| r.field == "/plant/delay_s").unwrap();
        assert_eq!(tau.values["table2"], serde_json::json!(0.5));
        assert_eq!(tau.origin["table2"], Origin::Calibrated);
        assert!(choices.is_calibrated("table2", 100));
        assert!(!choices.is_calibrated("table2", 1));
        assert!(!choices.is_calibrated("cable-20m", 100));
    }

    #[test]
    fn a_pointer_that_names_no_field_is_refused_with_it() {
        let mut choices = crate::fixtures::load_choices().unwrap();
        choices.choices[0].field = "/plant/no_such_field".to_owned();
        let sc = crate::fixtures::load_scenario("table2").unwrap();
        let err = choices.resolve(&[sc.params()]).unwrap_err();
        assert_eq!(err.field, "/plant/no_such_field");
        assert!(err.to_string().contains("table2"), "{err}");
        choices.choices[0].field = "plant.delay_s".to_owned();
        let err = choices.check("choices").unwrap_err();
        assert_eq!(err.field, "choices[0].field");
    }
}
