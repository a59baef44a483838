//! The one typed loader for everything under `fixtures/`.
//!
//! Files are found relative to [`fixtures_dir`]: the environment variable `TAUTLINE_FIXTURES` if
//! set, else `fixtures/` at the workspace root (located at compile time from this crate's
//! manifest directory). Every loader parses with unknown fields rejected and then validates
//! ranges; errors name the file, the field and the value.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::error::FixtureError;
use crate::paper::PaperValues;
use crate::scenario::{Scenario, ScenarioParams};
use crate::statics::{StaticsSetup, ValidStaticsSetup};
use crate::table1::{Table1, Table1File};

/// Environment variable that overrides the fixtures directory.
pub const FIXTURES_ENV: &str = "TAUTLINE_FIXTURES";

/// The fixtures directory: `$TAUTLINE_FIXTURES` if set, else `<workspace>/fixtures`.
pub fn fixtures_dir() -> PathBuf {
    match std::env::var_os(FIXTURES_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        // Canonical when it exists, so messages show `/path/to/tautline/fixtures`, not the
        // build tree's `crates/model/../../fixtures`.
        _ => {
            let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures"));
            std::fs::canonicalize(&dir).unwrap_or(dir)
        }
    }
}

/// `fixtures/paper/`: Table 1, the reported numbers and the statics grid.
pub fn paper_dir() -> PathBuf {
    fixtures_dir().join("paper")
}

/// `fixtures/scenarios/`: one JSON file per scenario.
pub fn scenarios_dir() -> PathBuf {
    fixtures_dir().join("scenarios")
}

/// Default Table 1 file, `fixtures/paper/table1.json`.
pub fn default_table1_path() -> PathBuf {
    paper_dir().join("table1.json")
}

/// Default statics setup file, `fixtures/paper/statics.json`.
pub fn default_statics_setup_path() -> PathBuf {
    paper_dir().join("statics.json")
}

/// Reads `path` and deserialises it as `T`. Parse errors name the file and the dotted path of
/// the field where parsing failed (missing field, unknown field, wrong type, bad syntax).
pub fn load_json<T: DeserializeOwned>(path: &Path) -> Result<T, FixtureError> {
    let text = std::fs::read_to_string(path).map_err(|source| FixtureError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_json(&text, path)
}

/// Parses `text` as `T`, reporting errors against `path` (used for messages only).
pub fn parse_json<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, FixtureError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // serde_path_to_error ends the path with `?` where the next key is not known yet (a file
        // cut short after a comma or an opening brace): say that in words.
        let raw = e.path().to_string();
        let field = match raw.strip_suffix('?') {
            Some(rest) => match rest.trim_end_matches('.') {
                "" => "(top level, where its next entry should begin)".to_owned(),
                inner => format!("{inner} (where its next entry should begin)"),
            },
            None => raw,
        };
        FixtureError::Parse {
            path: path.to_owned(),
            field,
            message: e.into_inner().to_string(),
        }
    })?;
    de.end().map_err(|e| FixtureError::Parse {
        path: path.to_owned(),
        field: ".".to_owned(),
        message: e.to_string(),
    })?;
    Ok(value)
}

/// Loads and validates a Table 1 file (`fixtures/paper/table1.json` format).
pub fn load_table1(path: &Path) -> Result<Table1, FixtureError> {
    let file: Table1File = load_json(path)?;
    file.check(&format!("table1 {}", path.display()))
        .map_err(|error| FixtureError::Invalid {
            path: path.to_owned(),
            error,
        })
}

/// Loads Table 1 from its default place.
pub fn load_default_table1() -> Result<Table1, FixtureError> {
    load_table1(&default_table1_path())
}

/// Where `name_or_path` points: anything containing `/` or ending in `.json` is a path;
/// a bare name like `table2` is `fixtures/scenarios/table2.json`.
pub fn resolve_scenario(name_or_path: &str) -> PathBuf {
    if name_or_path.contains('/') || name_or_path.ends_with(".json") {
        PathBuf::from(name_or_path)
    } else {
        scenarios_dir().join(format!("{name_or_path}.json"))
    }
}

/// Loads and validates a scenario by bare name or path (see [`resolve_scenario`]).
///
/// For a bare name, the file's `name` field must equal the name.
pub fn load_scenario(name_or_path: &str) -> Result<Scenario, FixtureError> {
    let path = resolve_scenario(name_or_path);
    let is_name = !(name_or_path.contains('/') || name_or_path.ends_with(".json"));
    if is_name && !path.is_file() {
        return Err(FixtureError::UnknownScenario {
            name: name_or_path.to_owned(),
            path,
            known: scenario_names().unwrap_or_default(),
        });
    }
    let params: ScenarioParams = load_json(&path)?;
    if is_name && params.name != name_or_path {
        return Err(FixtureError::Invalid {
            path: path.clone(),
            error: crate::error::ValidationError {
                context: format!("scenario {}", params.name),
                field: "name".to_owned(),
                value: format!("{:?}", params.name),
                requirement: format!("must equal the file stem {name_or_path:?}"),
            },
        });
    }
    params
        .check()
        .map_err(|error| FixtureError::Invalid { path, error })
}

/// The scenario names available in `fixtures/scenarios/` (file stems, sorted).
pub fn scenario_names() -> Result<Vec<String>, FixtureError> {
    let dir = scenarios_dir();
    let entries = std::fs::read_dir(&dir).map_err(|source| FixtureError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            (p.extension()? == "json").then(|| p.file_stem()?.to_str().map(str::to_owned))?
        })
        .collect();
    names.sort();
    Ok(names)
}

/// Loads `fixtures/paper/reported.json`: the numbers the paper prints, each with its source.
pub fn load_paper_values() -> Result<PaperValues, FixtureError> {
    let path = paper_dir().join("reported.json");
    let values: PaperValues = load_json(&path)?;
    values
        .check(&format!("reported values {}", path.display()))
        .map_err(|error| FixtureError::Invalid { path, error })?;
    Ok(values)
}

/// Loads `fixtures/paper/choices.json`: the constants of the scenario files that the paper does not
/// print, each with its origin.
pub fn load_choices() -> Result<crate::choices::Choices, FixtureError> {
    let path = paper_dir().join("choices.json");
    let choices: crate::choices::Choices = load_json(&path)?;
    choices
        .check(&format!("choices {}", path.display()))
        .map_err(|error| FixtureError::Invalid { path, error })?;
    Ok(choices)
}

/// Loads and validates a statics setup file (`fixtures/paper/statics.json` format).
pub fn load_statics_setup(path: &Path) -> Result<ValidStaticsSetup, FixtureError> {
    let setup: StaticsSetup = load_json(path)?;
    setup
        .check(&format!("statics setup {}", path.display()))
        .map_err(|error| FixtureError::Invalid {
            path: path.to_owned(),
            error,
        })
}
