//! The golden files: the summary of `cargo xtask reproduce` (the numbers a reproduction must give
//! again) and the control crate's golden trajectories, written together by `--bless`.
//! Floats are compared with a relative tolerance of 1e-9 (plus 1e-12 absolute); counts exactly.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::{Map, Value, json};
use tautline_reproduce::reproduce::Summary;

/// Relative tolerance of float comparisons.
pub const REL_TOL: f64 = 1e-9;
/// Absolute tolerance of float comparisons.
pub const ABS_TOL: f64 = 1e-12;

/// `fixtures/golden/reproduce-quick.json` or `reproduce-paper.json`.
pub fn path(quick: bool) -> PathBuf {
    let root = tautline_model::fixtures::fixtures_dir();
    root.join("golden").join(if quick {
        "reproduce-quick.json"
    } else {
        "reproduce-paper.json"
    })
}

/// The compared subset of a summary.
pub fn extract(s: &Summary) -> Value {
    let statics = serde_json::to_value(&s.statics).unwrap_or(Value::Null);
    let mut tuning = Map::new();
    for (k, e) in &s.tuning {
        tuning.insert(
            k.to_string(),
            json!({
                "fitness_at_iteration": e.fitness_at_iteration,
                "best_params": e.best_params,
                "best_cost": e.best_cost,
                "evaluations": e.evaluations,
                "spectral_abscissa": e.spectral_abscissa,
                "stable": e.stable,
                "fitness_from_rest": e.fitness_from_rest,
            }),
        );
    }
    let mut optimizers = Map::new();
    for (k, list) in &s.optimizers {
        let v: Vec<Value> = list
            .iter()
            .map(|c| json!({"optimizer": c.optimizer, "best_cost": c.best_cost, "evaluations": c.evaluations}))
            .collect();
        optimizers.insert(k.to_string(), Value::Array(v));
    }
    let mut penalty = Map::new();
    for (k, runs) in &s.penalty {
        let v: Vec<Value> = runs
            .iter()
            .map(|r| {
                json!({
                    "weight": r.weight,
                    "best_params": r.entry.best_params,
                    "best_cost": r.entry.best_cost,
                    "fitness": r.entry.cost_parts.fitness,
                    "guub_penalty": r.entry.cost_parts.guub_penalty,
                    "evaluations": r.entry.evaluations,
                    "spectral_abscissa": r.entry.spectral_abscissa,
                })
            })
            .collect();
        penalty.insert(k.to_string(), Value::Array(v));
    }
    let seeds = json!({
        "seeds": s.table2_seeds.seeds,
        "fitness": s.table2_seeds.fitness,
        "ratio_rc_over_rtdc": s.table2_seeds.ratio_rc_over_rtdc,
    });
    json!({
        "description": "Golden summary of cargo xtask reproduce (compared with --check; rewritten with --bless)",
        "quick": s.config.quick,
        "seed": s.config.seed,
        "statics": statics,
        "tuning": tuning,
        "optimizers": optimizers,
        "table2_seeds": seeds,
        "penalty": penalty,
        "robustness": robustness(s),
        // Beyond the reduced model: every entry and the transmission runs (no wall times). A
        // golden without the key (blessed before the section existed) compares nothing here.
        "planar": serde_json::to_value(&s.planar).unwrap_or(Value::Null),
    })
}

/// The compared part of the unknown-delay study: each winner's gains, failure probability and
/// interval, fitness quantiles and certificate verdict.
fn robustness(s: &Summary) -> Value {
    let mut out = Map::new();
    for (scenario, per) in &s.robustness {
        let mut pc = Map::new();
        for (controller, objs) in per {
            let mut po = Map::new();
            for (objective, e) in objs {
                po.insert(
                    objective.clone(),
                    json!({
                        "best_params": e.best_params,
                        "failure_probability": e.failure_probability,
                        "failure_ci95": e.failure_ci95,
                        "fitness_quantiles": e.fitness_quantiles,
                        "certified": e.certificate.certified,
                        "oracle": e.oracle,
                        "settled_share": e.settled_share,
                        "delay_only": e.delay_only,
                        "paired": e.paired,
                    }),
                );
            }
            pc.insert(controller.clone(), Value::Object(po));
        }
        out.insert(scenario.clone(), Value::Object(pc));
    }
    Value::Object(out)
}

/// Writes the golden file.
pub fn bless(s: &Summary, path: &Path) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(&extract(s))?;
    if let Some(p) = path.parent() {
        std::fs::create_dir_all(p)?;
    }
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the golden trajectories of `tautline_control::golden` (`fixtures/golden/table2_*.csv`),
/// which `crates/control/tests/golden.rs` compares.
pub fn bless_trajectories() -> anyhow::Result<Vec<PathBuf>> {
    use tautline_control::golden::{golden_csv, golden_specs, golden_trajectory};
    let scenario = tautline_model::fixtures::load_scenario("table2")?;
    let dir = tautline_model::fixtures::fixtures_dir().join("golden");
    std::fs::create_dir_all(&dir)?;
    let mut written = Vec::new();
    for (stem, spec) in golden_specs()? {
        let tr = golden_trajectory(&scenario, &spec)?;
        let path = dir.join(format!("{stem}.csv"));
        let tmp = path.with_extension("csv.tmp");
        std::fs::write(&tmp, golden_csv(&spec, &tr))
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Compares a summary with the golden file; returns the mismatches (empty when it matches).
pub fn check(s: &Summary, path: &Path) -> anyhow::Result<Vec<String>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading {} (create it with --bless)", path.display()))?;
    let want: Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let got = extract(s);
    let mut out = Vec::new();
    compare("", &want, &got, &mut out);
    Ok(out)
}

fn compare(at: &str, want: &Value, got: &Value, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, va) in a {
                if k == "description" {
                    continue;
                }
                match b.get(k) {
                    Some(vb) => compare(&format!("{at}.{k}"), va, vb, out),
                    None => out.push(format!("{at}.{k}: missing")),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                out.push(format!("{at}: length {} vs {}", a.len(), b.len()));
            }
            for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                compare(&format!("{at}[{i}]"), va, vb, out);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            if a.is_u64() && b.is_u64() {
                if a != b {
                    out.push(format!("{at}: {a} vs {b} (counts compare exactly)"));
                }
            } else if let (Some(x), Some(y)) = (a.as_f64(), b.as_f64())
                && (x - y).abs() > ABS_TOL + REL_TOL * x.abs().max(y.abs())
            {
                out.push(format!("{at}: golden {x} vs now {y}"));
            }
        }
        (a, b) => {
            if a != b {
                out.push(format!("{at}: golden {a} vs now {b}"));
            }
        }
    }
}
