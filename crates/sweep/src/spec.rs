//! The sweep spec file and its resolved form, [`Sweep`].
//!
//! A spec names a scenario, a job (a tuning or a Monte Carlo run, with its settings) and axes;
//! the cells are the cartesian product of the axes' values, the first axis varying slowest
//! (cell `k` is `k` written in the mixed radix of the axis lengths). An axis is a scenario field
//! by its path (any numeric field, e.g. `plant.delay_s`, `disturbance.components.0.offset`) or a
//! job setting: `controller`, `optimizer`, `objective`, `seed`, `population`, `iterations`,
//! `samples`. Its values are a list (`values`), an inclusive evenly spaced range (`range`:
//! `start`, `stop`, `count`) or uniform random draws (`random`: `uniform: [lo, hi]`, `count`,
//! `seed`; ChaCha8 of the seed, `lo + (hi - lo) u` with `u` the 53-bit uniform of `rand`).
//!
//! The spec hash is the SHA-256 of the compact JSON of `{"scenario": S, "spec": P}` with `P` the
//! parsed spec (defaults filled in) and `S` the base scenario file's JSON value, object keys in
//! sorted order: the same spec over the same scenario has the same hash whatever its layout.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use rand::{Rng as _, SeedableRng as _};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::Digest as _;
use tautline_control::{ControllerKind, ControllerSpec, LaneWidth};
use tautline_model::field_path::FieldPath;
use tautline_model::fixtures;
use tautline_model::scenario::{Scenario, ScenarioParams};
use tautline_tune::Optimizer;
use tautline_tune::jobs::{
    MonteCarloJob, MonteCarloParams, Setting, SettingError, TuningJob, TuningParams,
};
use tautline_tune::robust_tuning::{Draws, ObjectiveKind};

use crate::error::SweepError;
use crate::path::{check_number, set_number};
use crate::record::RecordValue;

/// The largest number of cells a sweep may have.
pub const MAX_CELLS: u64 = 10_000_000;

/// A sweep spec file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecFile {
    /// Short name.
    pub name: String,
    /// What the sweep is for.
    #[serde(default)]
    pub description: String,
    /// Scenario name in `fixtures/scenarios` or a path to its JSON file (relative to the spec
    /// file's folder).
    pub scenario: String,
    /// Fixed edits of the scenario applied to every cell before the axes' (path -> value).
    #[serde(default)]
    pub set: BTreeMap<String, f64>,
    /// What each cell runs.
    pub job: Job,
    /// The axes, first varying slowest.
    pub axes: Vec<Axis>,
    /// Heatmaps the merge draws.
    #[serde(default)]
    pub heatmaps: Vec<HeatmapSpec>,
}

/// What each cell runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Job {
    /// A tuning (`tautline tune`).
    Tune(TuneJob),
    /// A Monte Carlo run over the scenario's uncertainty (`tautline robustness`).
    Robustness(RobustnessJob),
}

/// The settings of a tuning cell (an axis of the same name overrides one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneJob {
    /// `rtdc` or `rc` (required unless a `controller` axis gives it).
    #[serde(default)]
    pub controller: Option<String>,
    /// Optimiser: hho, hho-code, de, pso, random.
    #[serde(default = "default_optimizer")]
    pub optimizer: String,
    /// Population (default: the scenario's `tuning.population`).
    #[serde(default)]
    pub population: Option<u64>,
    /// Iterations (default: the scenario's `tuning.iterations`).
    #[serde(default)]
    pub iterations: Option<u64>,
    /// Objective: `nominal`, or over the scenario's uncertainty `mean`, `worst`, `cvar:A`
    /// (`tautline tune --objective`).
    #[serde(default = "default_objective")]
    pub objective: String,
    /// Samples `M` of a robust objective (required with one, unless a `samples` axis gives it).
    #[serde(default)]
    pub samples: Option<u64>,
    /// Which realisations a robust objective ranks: `all` (samples `0..M`, the default) or
    /// `feasible` (the first `M` the oracle proves survivable; `tautline tune --draws`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draws: Option<String>,
    /// Seed (default: the scenario's `tuning.seed`).
    #[serde(default)]
    pub seed: Option<u64>,
}

/// The Monte Carlo job of a cell: `tautline robustness`'s, checked on the cell's scenario.
pub(crate) fn monte_carlo_job(
    scenario: &Scenario,
    spec: &ControllerSpec,
    samples: u64,
    seed: u64,
) -> Result<MonteCarloJob, SettingError> {
    MonteCarloParams {
        scenario: scenario.clone(),
        spec: *spec,
        samples,
        seed: Some(seed),
        lanes: LaneWidth::Auto,
    }
    .check()
}

/// The settings of a Monte Carlo cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustnessJob {
    /// `rtdc` or `rc` (required unless a `controller` axis gives it).
    #[serde(default)]
    pub controller: Option<String>,
    /// The gains of each controller, comma separated as `--params` (`rtdc`:
    /// alpha,beta,gamma,k; `rc`: kp,ki,kd,k1,k2).
    pub params: BTreeMap<String, String>,
    /// Samples.
    pub samples: u64,
    /// Seed of the draws (default: the scenario's `tuning.seed`).
    #[serde(default)]
    pub seed: Option<u64>,
}

fn default_optimizer() -> String {
    "hho".to_owned()
}

fn default_objective() -> String {
    "nominal".to_owned()
}

/// One axis: a path and exactly one of `values`, `range`, `random`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// A scenario field path or a job setting name.
    pub path: String,
    /// The values as a list.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Value>>,
    /// An inclusive evenly spaced range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<RangeSpec>,
    /// Uniform random draws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomSpec>,
}

/// `count` values from `start` to `stop` inclusive: `start + (stop - start) i / (count - 1)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// First value.
    pub start: f64,
    /// Last value.
    pub stop: f64,
    /// How many.
    pub count: u64,
}

/// `count` uniform draws in `[lo, hi)` from ChaCha8 of `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// `[lo, hi]`.
    pub uniform: [f64; 2],
    /// How many.
    pub count: u64,
    /// Seed.
    pub seed: u64,
}

/// A heatmap of one result over two axes (one figure per combination of the other axes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatmapSpec {
    /// The axis along x.
    pub x: String,
    /// The axis along y.
    pub y: String,
    /// The result coloured (a column of `sweep.csv`, e.g. `best_fitness`): a result some cell
    /// records ([`result_names`]) or an input column, checked when the spec loads.
    pub value: String,
}

/// What an axis sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisTarget {
    /// A numeric scenario field.
    Field,
    /// `controller`.
    Controller,
    /// `optimizer`.
    Optimizer,
    /// `objective`.
    Objective,
    /// `seed`.
    Seed,
    /// `population`.
    Population,
    /// `iterations`.
    Iterations,
    /// `samples`.
    Samples,
}

impl AxisTarget {
    fn of(path: &str) -> AxisTarget {
        match path {
            "controller" => AxisTarget::Controller,
            "optimizer" => AxisTarget::Optimizer,
            "objective" => AxisTarget::Objective,
            "seed" => AxisTarget::Seed,
            "population" => AxisTarget::Population,
            "iterations" => AxisTarget::Iterations,
            "samples" => AxisTarget::Samples,
            _ => AxisTarget::Field,
        }
    }
}

/// A resolved axis: its path, target and values.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedAxis {
    /// The path as written.
    pub path: String,
    /// What it sets.
    pub target: AxisTarget,
    /// Its values.
    pub values: Vec<RecordValue>,
}

/// Everything one cell runs.
#[derive(Debug, Clone)]
pub struct CellSetup {
    /// The cell index.
    pub index: u64,
    /// The edited, validated scenario.
    pub scenario: Scenario,
    /// The job.
    pub job: CellJob,
}

/// A cell's job with every setting resolved.
#[derive(Debug, Clone)]
pub enum CellJob {
    /// A tuning: the job `tautline tune` runs, checked.
    Tune(TuningJob),
    /// A Monte Carlo run.
    Robustness {
        /// Controller and gains.
        spec: ControllerSpec,
        /// Samples.
        samples: u64,
        /// Seed.
        seed: u64,
    },
}

/// A validated sweep: the spec, the base scenario's JSON value, the axes, the cells' costs.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The spec.
    pub spec: SpecFile,
    /// Where the spec was read from (for the commands printed).
    pub spec_path: PathBuf,
    /// The base scenario's JSON value.
    pub scenario: Value,
    /// The spec hash (hex).
    pub hash: String,
    /// The axes.
    pub axes: Vec<ResolvedAxis>,
    /// Estimated cost of each cell (simulated steps).
    pub costs: Vec<u64>,
    base_defaults: (u64, u64, u64),
}

fn canonical_json(v: &Value) -> String {
    // serde_json's map keeps keys sorted (no `preserve_order`): the text is canonical.
    serde_json::to_string(v).unwrap_or_default()
}

/// The spec hash of `spec` over `scenario` (see the module docs).
pub fn spec_hash(spec: &SpecFile, scenario: &Value) -> String {
    let value = serde_json::json!({
        "spec": serde_json::to_value(spec).unwrap_or(Value::Null),
        "scenario": scenario,
    });
    let digest = sha2::Sha256::digest(canonical_json(&value).as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

impl Sweep {
    /// Reads a spec file and its scenario and validates both, the axes and every cell's
    /// settings; the cells' scenarios are checked by [`Sweep::check_cells`].
    ///
    /// # Errors
    /// [`SweepError::Spec`] or [`SweepError::Scenario`] naming the field and value.
    pub fn load(path: &Path) -> Result<Sweep, SweepError> {
        let ctx = format!("sweep spec {}", path.display());
        let text = std::fs::read_to_string(path).map_err(SweepError::io(path))?;
        let spec: SpecFile =
            fixtures::parse_json(&text, path).map_err(|source| SweepError::Scenario {
                context: ctx.clone(),
                source: Box::new(source),
            })?;
        // The scenario: a bare name in fixtures/scenarios, or a path relative to the spec.
        let name = &spec.scenario;
        let is_path = name.contains('/') || name.ends_with(".json");
        let resolved = if is_path && Path::new(name).is_relative() {
            path.parent().unwrap_or(Path::new(".")).join(name)
        } else {
            fixtures::resolve_scenario(name)
        };
        let load_name = if is_path {
            resolved.to_string_lossy().into_owned()
        } else {
            name.clone()
        };
        fixtures::load_scenario(&load_name).map_err(|source| SweepError::Scenario {
            context: format!("{ctx}: field scenario = {name:?}"),
            source: Box::new(source),
        })?;
        let text = std::fs::read_to_string(&resolved).map_err(SweepError::io(&resolved))?;
        let scenario: Value = serde_json::from_str(&text).map_err(|e| {
            SweepError::spec(format!("scenario {}", resolved.display()), e.to_string())
        })?;
        Sweep::from_parts(spec, scenario, path.to_owned(), true)
    }

    /// The sweep of `spec` over the base scenario value `scenario` (as stored in an out folder's
    /// `sweep-spec.json`). With `check_values`, each numeric axis value is also checked alone
    /// through the typed loader (naming the value at fault); a merge skips that, the run that
    /// wrote the folder did it.
    ///
    /// # Errors
    /// As [`Sweep::load`].
    pub fn from_parts(
        spec: SpecFile,
        scenario: Value,
        spec_path: PathBuf,
        check_values: bool,
    ) -> Result<Sweep, SweepError> {
        let ctx = format!("sweep spec {}", spec_path.display());
        let hash = spec_hash(&spec, &scenario);
        let mut base = scenario.clone();
        for (p, &x) in &spec.set {
            set_number(&mut base, p, x)
                .map_err(|m| SweepError::spec(format!("{ctx}: field set.{p}"), m))?;
        }
        let base_sc = typed(&base, &format!("{ctx}: the scenario with `set` applied"))?;
        let base_defaults = (
            base_sc.tuning.population as u64,
            base_sc.tuning.iterations as u64,
            base_sc.tuning.seed,
        );
        let draws_samples = draws_samples(&spec, &scenario, &ctx)?;
        let axes = resolve_axes(&spec, &base, &scenario, &ctx, draws_samples)?;
        let mut cells: u64 = 1;
        for a in &axes {
            cells = cells
                .checked_mul(a.values.len() as u64)
                .filter(|&c| c <= MAX_CELLS)
                .ok_or_else(|| SweepError::spec(&ctx, format!("more than {MAX_CELLS} cells")))?;
        }
        for (i, h) in spec.heatmaps.iter().enumerate() {
            for (k, p) in [("x", &h.x), ("y", &h.y)] {
                if !axes.iter().any(|a| &a.path == p) {
                    return Err(SweepError::spec(
                        format!("{ctx}: heatmaps.{i}.{k}"),
                        format!("{p:?} is not an axis"),
                    ));
                }
            }
            if h.x == h.y {
                return Err(SweepError::spec(
                    format!("{ctx}: heatmaps.{i}"),
                    "x and y are the same axis",
                ));
            }
        }
        let mut sweep = Sweep {
            spec,
            spec_path,
            scenario,
            hash,
            axes,
            costs: Vec::new(),
            base_defaults,
        };
        // Every axis value alone (names the value at fault), then each cell's settings and cost.
        // Steps per run depend only on the `time.*` fields: one typed check per distinct tuple.
        for ai in 0..sweep.axes.len() {
            if !check_values || sweep.axes[ai].target != AxisTarget::Field {
                continue;
            }
            for v in &sweep.axes[ai].values {
                let mut value = base.clone();
                let x = v.as_f64().unwrap_or(f64::NAN);
                set_number(&mut value, &sweep.axes[ai].path, x)
                    .map_err(|m| SweepError::spec(&ctx, m))?;
                typed(
                    &value,
                    &format!("{ctx}: axis {} value {}", sweep.axes[ai].path, v.text()),
                )?;
            }
        }
        let time_axes: Vec<usize> = (0..sweep.axes.len())
            .filter(|&i| sweep.axes[i].path.starts_with("time."))
            .collect();
        let mut steps_of: HashMap<Vec<usize>, u64> = HashMap::new();
        let mut costs = Vec::with_capacity(cells as usize);
        // The results some cell records (a heatmap's `value` must be one): by job kind and
        // controller, which is all the names depend on.
        let mut names: BTreeSet<String> = BTreeSet::new();
        let mut kinds_seen: BTreeSet<(bool, &'static str)> = BTreeSet::new();
        for k in 0..cells {
            let choice = sweep.choice(k);
            let key: Vec<usize> = time_axes.iter().map(|&i| choice[i]).collect();
            let steps = match steps_of.get(&key) {
                Some(&s) => s,
                None => {
                    let s = sweep.scenario_of(k)?.n_steps() as u64;
                    steps_of.insert(key, s);
                    s
                }
            };
            let job = sweep.job_of(k)?;
            let kind = match &job {
                CellJob::Tune(t) => (true, t.params().controller.name()),
                CellJob::Robustness { spec, .. } => (false, spec.kind().name()),
            };
            if kinds_seen.insert(kind) {
                names.extend(result_names(&job));
            }
            let runs = match job {
                CellJob::Tune(t) => {
                    let p = t.params();
                    let m = p.robust.map_or(1, |(_, m)| m as u64);
                    p.population as u64 * (p.iterations as u64 + 1) * m
                }
                CellJob::Robustness { samples, .. } => samples,
            };
            costs.push(runs.saturating_mul(steps).max(1));
        }
        sweep.costs = costs;
        let inputs = sweep.input_names();
        for (i, h) in sweep.spec.heatmaps.iter().enumerate() {
            if !names.contains(&h.value) && h.value != "cell" && !inputs.contains(&h.value) {
                return Err(SweepError::spec(
                    format!("{ctx}: heatmaps.{i}.value"),
                    format!(
                        "{:?} is not a result of this sweep's cells (results: {})",
                        h.value,
                        names.iter().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        }
        Ok(sweep)
    }

    /// Number of cells.
    pub fn cells(&self) -> u64 {
        self.costs.len() as u64
    }

    /// Checks a shard count `n` given by `flag`: at least 1 and at most the cell count (a shard
    /// beyond it would run nothing, and the split allocates one list per shard).
    ///
    /// # Errors
    /// [`SweepError::Spec`] naming the flag, the value and the cell count.
    pub fn check_shards(&self, flag: &str, n: u64) -> Result<(), SweepError> {
        let cells = self.cells();
        if n == 0 || n > cells {
            return Err(SweepError::spec(
                format!("{flag} {n}"),
                format!("the shard count must be in [1, {cells}] (the sweep's cell count)"),
            ));
        }
        Ok(())
    }

    /// The index of each axis's value in cell `k` (first axis slowest).
    pub fn choice(&self, k: u64) -> Vec<usize> {
        let mut rest = k;
        let mut out = vec![0; self.axes.len()];
        for (i, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len() as u64;
            out[i] = (rest % n) as usize;
            rest /= n;
        }
        out
    }

    fn axis_value(&self, k: u64, target: AxisTarget) -> Option<&RecordValue> {
        let choice = self.choice(k);
        self.axes
            .iter()
            .zip(&choice)
            .find(|(a, _)| a.target == target)
            .map(|(a, &c)| &a.values[c])
    }

    /// The cell's inputs: each axis's value (in axis order), then the job settings no axis sets.
    pub fn inputs(&self, k: u64) -> Vec<(String, RecordValue)> {
        let choice = self.choice(k);
        let mut out: Vec<(String, RecordValue)> = self
            .axes
            .iter()
            .zip(&choice)
            .map(|(a, &c)| (a.path.clone(), a.values[c].clone()))
            .collect();
        let has = |t: AxisTarget| self.axes.iter().any(|a| a.target == t);
        let (pop, iters, seed) = self.base_defaults;
        match &self.spec.job {
            Job::Tune(j) => {
                let fixed = [
                    (
                        AxisTarget::Controller,
                        "controller",
                        j.controller.clone().map(RecordValue::Str),
                    ),
                    (
                        AxisTarget::Optimizer,
                        "optimizer",
                        Some(RecordValue::Str(j.optimizer.clone())),
                    ),
                    (
                        AxisTarget::Objective,
                        "objective",
                        Some(RecordValue::Str(j.objective.clone())),
                    ),
                    (
                        AxisTarget::Population,
                        "population",
                        Some(RecordValue::UInt(j.population.unwrap_or(pop))),
                    ),
                    (
                        AxisTarget::Iterations,
                        "iterations",
                        Some(RecordValue::UInt(j.iterations.unwrap_or(iters))),
                    ),
                    (
                        AxisTarget::Seed,
                        "seed",
                        Some(RecordValue::UInt(j.seed.unwrap_or(seed))),
                    ),
                ];
                for (t, name, v) in fixed {
                    if let (false, Some(v)) = (has(t), v) {
                        out.push((name.to_owned(), v));
                    }
                }
                // Only when given: a spec without it records what it always did.
                if let Some(d) = &j.draws {
                    out.push(("draws".to_owned(), RecordValue::Str(d.clone())));
                }
            }
            Job::Robustness(j) => {
                let fixed = [
                    (
                        AxisTarget::Controller,
                        "controller",
                        j.controller.clone().map(RecordValue::Str),
                    ),
                    (
                        AxisTarget::Samples,
                        "samples",
                        Some(RecordValue::UInt(j.samples)),
                    ),
                    (
                        AxisTarget::Seed,
                        "seed",
                        Some(RecordValue::UInt(j.seed.unwrap_or(seed))),
                    ),
                ];
                for (t, name, v) in fixed {
                    if let (false, Some(v)) = (has(t), v) {
                        out.push((name.to_owned(), v));
                    }
                }
            }
        }
        out
    }

    /// The names of the inputs, in [`Sweep::inputs`] order.
    pub fn input_names(&self) -> Vec<String> {
        if self.cells() == 0 {
            return Vec::new();
        }
        self.inputs(0).into_iter().map(|(n, _)| n).collect()
    }

    /// Cell `k`'s scenario: the base with `set` and the axes' field values applied, validated
    /// through the typed loader.
    ///
    /// # Errors
    /// [`SweepError::Scenario`] naming the cell and the field.
    pub fn scenario_of(&self, k: u64) -> Result<Scenario, SweepError> {
        let ctx = format!("sweep spec {}: cell {k}", self.spec_path.display());
        let mut value = self.scenario.clone();
        for (p, &x) in &self.spec.set {
            set_number(&mut value, p, x).map_err(|m| SweepError::spec(&ctx, m))?;
        }
        let choice = self.choice(k);
        for (a, &c) in self.axes.iter().zip(&choice) {
            if a.target == AxisTarget::Field {
                let x = a.values[c].as_f64().unwrap_or(f64::NAN);
                set_number(&mut value, &a.path, x).map_err(|m| SweepError::spec(&ctx, m))?;
            }
        }
        typed(&value, &ctx)
    }

    /// Cell `k`'s job with every setting resolved and checked.
    ///
    /// # Errors
    /// [`SweepError::Spec`] naming the setting and value.
    pub fn job_of(&self, k: u64) -> Result<CellJob, SweepError> {
        let ctx = format!("sweep spec {}: cell {k}", self.spec_path.display());
        let text =
            |t: AxisTarget, fixed: Option<&String>, name: &str| -> Result<String, SweepError> {
                match (self.axis_value(k, t), fixed) {
                    (Some(RecordValue::Str(s)), _) => Ok(s.clone()),
                    (Some(other), _) => Err(SweepError::spec(
                        &ctx,
                        format!("{name} {} is not a name", other.text()),
                    )),
                    (None, Some(s)) => Ok(s.clone()),
                    (None, None) => Err(SweepError::spec(
                        &ctx,
                        format!("no {name}: set job.{name} or add a {name} axis"),
                    )),
                }
            };
        let int = |t: AxisTarget, fixed: u64| -> u64 {
            match self.axis_value(k, t) {
                Some(RecordValue::UInt(v)) => *v,
                _ => fixed,
            }
        };
        let (pop, iters, base_seed) = self.base_defaults;
        let controller_of = |name: String| {
            ControllerKind::parse(&name)
                .map_err(|e| SweepError::spec(&ctx, format!("controller {name:?}: {e}")))
        };
        match &self.spec.job {
            Job::Tune(j) => {
                let controller = controller_of(text(
                    AxisTarget::Controller,
                    j.controller.as_ref(),
                    "controller",
                )?)?;
                let opt_name = text(AxisTarget::Optimizer, Some(&j.optimizer), "optimizer")?;
                let optimizer = Optimizer::parse(&opt_name).ok_or_else(|| {
                    SweepError::spec(
                        &ctx,
                        format!("optimizer {opt_name:?}: one of hho, hho-code, de, pso, random"),
                    )
                })?;
                let objective = text(AxisTarget::Objective, Some(&j.objective), "objective")?;
                let robust = match ObjectiveKind::parse(&objective.to_ascii_lowercase()) {
                    Ok(ObjectiveKind::Nominal) => None,
                    Ok(ObjectiveKind::Robust(a)) => {
                        let m = match (self.axis_value(k, AxisTarget::Samples), j.samples) {
                            (Some(_), _) | (None, Some(_)) => {
                                int(AxisTarget::Samples, j.samples.unwrap_or(0))
                            }
                            (None, None) => {
                                return Err(SweepError::spec(
                                    &ctx,
                                    format!(
                                        "objective {objective:?} needs samples: set job.tune.samples or add a samples axis"
                                    ),
                                ));
                            }
                        };
                        Some((a, usize::try_from(m).unwrap_or(usize::MAX)))
                    }
                    Err(_) => {
                        return Err(SweepError::spec(
                            &ctx,
                            format!(
                                "objective {objective:?}: one of nominal, mean, worst, cvar:A with 0 < A <= 1, failures"
                            ),
                        ));
                    }
                };
                let draws = match &j.draws {
                    None => Draws::All,
                    Some(d) => Draws::parse(d).map_err(|e| {
                        SweepError::spec(&ctx, format!("job.tune.draws {d:?}: {e}"))
                    })?,
                };
                let job = TuningParams {
                    controller,
                    optimizer,
                    population: int(AxisTarget::Population, j.population.unwrap_or(pop)) as usize,
                    iterations: int(AxisTarget::Iterations, j.iterations.unwrap_or(iters)) as usize,
                    seed: int(AxisTarget::Seed, j.seed.unwrap_or(base_seed)),
                    robust,
                    draws,
                }
                .check()
                .map_err(|e| {
                    let name = match e.setting {
                        Setting::Draws => "job.tune.draws",
                        other => other.name(),
                    };
                    SweepError::spec(&ctx, format!("{name} {e}"))
                })?;
                Ok(CellJob::Tune(job))
            }
            Job::Robustness(j) => {
                let controller = controller_of(text(
                    AxisTarget::Controller,
                    j.controller.as_ref(),
                    "controller",
                )?)?;
                let params = j.params.get(controller.name()).ok_or_else(|| {
                    SweepError::spec(
                        &ctx,
                        format!(
                            "job.robustness.params has no gains for {}",
                            controller.name()
                        ),
                    )
                })?;
                let spec = controller.parse_params(params).map_err(|e| {
                    SweepError::spec(
                        &ctx,
                        format!(
                            "job.robustness.params.{} = {params:?}: {e}",
                            controller.name()
                        ),
                    )
                })?;
                let samples = int(AxisTarget::Samples, j.samples);
                Ok(CellJob::Robustness {
                    spec,
                    samples,
                    seed: int(AxisTarget::Seed, j.seed.unwrap_or(base_seed)),
                })
            }
        }
    }

    /// Everything cell `k` runs.
    ///
    /// # Errors
    /// As [`Sweep::scenario_of`] and [`Sweep::job_of`].
    pub fn setup(&self, k: u64) -> Result<CellSetup, SweepError> {
        let scenario = self.scenario_of(k)?;
        let job = self.job_of(k)?;
        let robust = matches!(&job, CellJob::Tune(t) if t.params().robust.is_some());
        if robust && scenario.uncertainty().is_none() {
            return Err(SweepError::spec(
                format!("sweep spec {}: cell {k}", self.spec_path.display()),
                format!(
                    "scenario {}: no uncertainty section for the robust objective to sample",
                    scenario.name
                ),
            ));
        }
        if robust && scenario.tuning.guub_penalty_weight != 0.0 {
            return Err(SweepError::spec(
                format!("sweep spec {}: cell {k}", self.spec_path.display()),
                format!(
                    "tuning.guub_penalty_weight = {}: a robust objective takes no GUUB penalty (it must be 0)",
                    scenario.tuning.guub_penalty_weight
                ),
            ));
        }
        if let CellJob::Robustness {
            spec,
            samples,
            seed,
        } = &job
        {
            monte_carlo_job(&scenario, spec, *samples, *seed).map_err(|e| {
                let name = match e.setting {
                    Setting::Samples => "samples",
                    other => other.name(),
                };
                SweepError::spec(
                    format!("sweep spec {}: cell {k}", self.spec_path.display()),
                    format!("{name} {e}"),
                )
            })?;
        }
        Ok(CellSetup {
            index: k,
            scenario,
            job,
        })
    }

    /// Checks every cell's scenario and settings (so a run never stops at a bad cell half way).
    ///
    /// # Errors
    /// The first cell that fails, naming it and the field.
    pub fn check_cells(&self) -> Result<(), SweepError> {
        let all: Vec<u64> = (0..self.cells()).collect();
        self.check_cells_in(&all)
    }

    /// Checks the scenario and settings of each cell of `cells`, in the current rayon pool; the
    /// error is the first failing cell's in `cells` order, whatever the thread count.
    ///
    /// # Errors
    /// As [`Sweep::check_cells`].
    pub fn check_cells_in(&self, cells: &[u64]) -> Result<(), SweepError> {
        use rayon::prelude::*;
        match cells
            .par_iter()
            .filter_map(|&k| self.setup(k).err())
            .find_first(|_| true)
        {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The sum of the cells' estimated costs (simulated steps).
    pub fn estimated_steps(&self) -> u64 {
        self.costs.iter().fold(0u64, |a, &c| a.saturating_add(c))
    }

    /// The resolved form stored in an out folder: the hash, the spec path, the spec and the
    /// base scenario value.
    pub fn resolved_json(&self) -> Value {
        serde_json::json!({
            "format": "tautline-sweep-spec/1",
            "spec_hash": self.hash,
            "spec_path": self.spec_path.to_string_lossy(),
            "spec": serde_json::to_value(&self.spec).unwrap_or(Value::Null),
            "scenario": self.scenario,
        })
    }

    /// The sweep of an out folder's `sweep-spec.json` text.
    ///
    /// # Errors
    /// [`SweepError::Corrupt`] when it does not parse or its hash does not match its contents.
    pub fn from_resolved(text: &str, place: &Path) -> Result<Sweep, SweepError> {
        let corrupt = |m: String| SweepError::Corrupt {
            place: place.display().to_string(),
            message: m,
        };
        let v: Value = serde_json::from_str(text).map_err(|e| corrupt(e.to_string()))?;
        let spec: SpecFile =
            serde_json::from_value(v["spec"].clone()).map_err(|e| corrupt(e.to_string()))?;
        let path = PathBuf::from(v["spec_path"].as_str().unwrap_or("SPEC"));
        let sweep = Sweep::from_parts(spec, v["scenario"].clone(), path, false)?;
        if v["spec_hash"].as_str() != Some(sweep.hash.as_str()) {
            return Err(corrupt(format!(
                "spec_hash {} does not match its spec ({})",
                v["spec_hash"], sweep.hash
            )));
        }
        Ok(sweep)
    }
}

/// The spec's axes resolved and checked against the scenario `base` (`set` applied): no path
/// twice (in either spelling) or also in `set`, no job setting the job does not have, a field
/// that holds a number and that the uncertainty section does not draw, at least one value.
fn resolve_axes(
    spec: &SpecFile,
    base: &Value,
    scenario: &Value,
    ctx: &str,
    draws_samples: bool,
) -> Result<Vec<ResolvedAxis>, SweepError> {
    let robust = matches!(spec.job, Job::Robustness(_));
    let mut axes = Vec::with_capacity(spec.axes.len());
    // Paths compared in one spelling (`components.0` and `components[0]` are one field).
    let canonical = |p: &str| FieldPath::parse(p).map_or_else(|_| p.to_owned(), |f| f.to_string());
    let set_paths: Vec<String> = spec.set.keys().map(|p| canonical(p)).collect();
    let mut seen = Vec::<String>::new();
    for (i, a) in spec.axes.iter().enumerate() {
        let actx = format!("{ctx}: axes.{i} (path {})", a.path);
        let path = canonical(&a.path);
        if seen.contains(&path) {
            return Err(SweepError::spec(actx, "a second axis over the same path"));
        }
        if set_paths.contains(&path) {
            return Err(SweepError::spec(actx, "the path is also in `set`"));
        }
        seen.push(path);
        let target = AxisTarget::of(&a.path);
        match (target, robust) {
            (
                AxisTarget::Optimizer
                | AxisTarget::Objective
                | AxisTarget::Population
                | AxisTarget::Iterations,
                true,
            ) => {
                return Err(SweepError::spec(
                    actx,
                    "a Monte Carlo job has no such setting",
                ));
            }
            // A tuning job draws samples only with a robust objective (fixed, or a value of
            // an objective axis); with the nominal one the axis would change nothing.
            (AxisTarget::Samples, false) if !draws_samples => {
                return Err(SweepError::spec(
                    actx,
                    "a tuning job with the nominal objective draws no samples: give job.tune.objective a robust value (mean, worst, cvar:A, failures) or add one to an objective axis",
                ));
            }
            _ => {}
        }
        if target == AxisTarget::Field {
            check_number(base, &a.path).map_err(|m| SweepError::spec(&actx, m))?;
            if let Some(q) = draws_samples.then(|| drawn_by(scenario, &a.path)).flatten() {
                return Err(SweepError::spec(
                    actx,
                    format!(
                        "the scenario's uncertainty section draws this field ({q:?}): \
                         every sample would overwrite the axis value"
                    ),
                ));
            }
        }
        let values = axis_values(a, target).map_err(|m| SweepError::spec(&actx, m))?;
        if values.is_empty() {
            return Err(SweepError::spec(actx, "no values"));
        }
        axes.push(ResolvedAxis {
            path: a.path.clone(),
            target,
            values,
        });
    }
    Ok(axes)
}

/// Whether the cells of `spec` draw realisations of the scenario's uncertainty (a Monte Carlo, or
/// a tuning with a robust objective, fixed or a value of an objective axis); if they do, a `set`
/// edit of a field the uncertainty draws is refused: every sample would overwrite it.
fn draws_samples(spec: &SpecFile, scenario: &Value, ctx: &str) -> Result<bool, SweepError> {
    let not_nominal = |o: &str| !o.trim().eq_ignore_ascii_case("nominal");
    let draws = matches!(spec.job, Job::Robustness(_))
        || matches!(&spec.job, Job::Tune(j) if not_nominal(&j.objective))
        || spec.axes.iter().any(|a| {
            a.path == "objective"
                && a.values
                    .iter()
                    .flatten()
                    .any(|v| v.as_str().is_some_and(not_nominal))
        });
    if draws {
        for p in spec.set.keys() {
            if let Some(q) = drawn_by(scenario, p) {
                return Err(SweepError::spec(
                    format!("{ctx}: field set.{p}"),
                    format!(
                        "the scenario's uncertainty section draws this field ({q:?}): \
                         every sample would overwrite the value set"
                    ),
                ));
            }
        }
    }
    Ok(draws)
}

/// The uncertainty quantity of `scenario` (its key, e.g. `disturbance.components[0].sines[*].phase_rad`)
/// that draws the field at `path` (`disturbance.components.0.sines.1.phase_rad`), if any.
fn drawn_by(scenario: &Value, path: &str) -> Option<String> {
    let quantities = scenario
        .get("uncertainty")?
        .get("quantities")?
        .as_object()?;
    let want = FieldPath::parse(path).ok()?;
    quantities
        .keys()
        .find(|key| FieldPath::parse(key).is_ok_and(|k| k.covers(&want)))
        .cloned()
}

fn typed(value: &Value, context: &str) -> Result<Scenario, SweepError> {
    // Straight from the value (no text round trip, no path tracking); a value that does not
    // deserialize goes through the fixtures' parser, whose error names the field.
    let params = match ScenarioParams::deserialize(value) {
        Ok(p) => p,
        Err(_) => {
            let text = serde_json::to_string(value).unwrap_or_default();
            fixtures::parse_json::<ScenarioParams>(&text, Path::new("(edited scenario)")).map_err(
                |source| SweepError::Scenario {
                    context: context.to_owned(),
                    source: Box::new(source),
                },
            )?
        }
    };
    params.check().map_err(|error| SweepError::Scenario {
        context: context.to_owned(),
        source: Box::new(tautline_model::error::FixtureError::Invalid {
            path: PathBuf::from("(edited scenario)"),
            error,
        }),
    })
}

fn axis_values(a: &Axis, target: AxisTarget) -> Result<Vec<RecordValue>, String> {
    let given = [a.values.is_some(), a.range.is_some(), a.random.is_some()];
    if given.iter().filter(|&&g| g).count() != 1 {
        return Err("give exactly one of values, range, random".to_owned());
    }
    let numeric = |x: f64| -> Result<RecordValue, String> {
        if !x.is_finite() {
            return Err(format!("value {x} is not finite"));
        }
        match target {
            AxisTarget::Field => Ok(RecordValue::Float(x)),
            AxisTarget::Seed
            | AxisTarget::Population
            | AxisTarget::Iterations
            | AxisTarget::Samples => {
                if x >= 0.0 && x.fract() == 0.0 && x < 1.8e19 {
                    Ok(RecordValue::UInt(x as u64))
                } else {
                    Err(format!("value {x} is not a whole number >= 0"))
                }
            }
            _ => Err(format!("value {x}: names are expected")),
        }
    };
    if let Some(values) = &a.values {
        return values
            .iter()
            .map(|v| match (v, target) {
                (
                    Value::String(s),
                    AxisTarget::Controller | AxisTarget::Optimizer | AxisTarget::Objective,
                ) => Ok(RecordValue::Str(s.clone())),
                (
                    Value::Number(n),
                    AxisTarget::Seed
                    | AxisTarget::Population
                    | AxisTarget::Iterations
                    | AxisTarget::Samples,
                ) => n
                    .as_u64()
                    .map(RecordValue::UInt)
                    .ok_or_else(|| format!("value {n} is not a whole number >= 0")),
                (Value::Number(n), _) => numeric(n.as_f64().unwrap_or(f64::NAN)),
                (other, _) => Err(format!(
                    "value {other} is not {}",
                    match target {
                        AxisTarget::Controller | AxisTarget::Optimizer | AxisTarget::Objective =>
                            "a name",
                        _ => "a number",
                    }
                )),
            })
            .collect();
    }
    if let Some(r) = &a.range {
        if r.count == 0 || r.count > MAX_CELLS {
            return Err(format!("range.count {}: 1 to {MAX_CELLS}", r.count));
        }
        return (0..r.count)
            .map(|i| {
                let x = if r.count == 1 {
                    r.start
                } else if i == r.count - 1 {
                    r.stop
                } else {
                    r.start + (r.stop - r.start) * i as f64 / (r.count - 1) as f64
                };
                numeric(x)
            })
            .collect();
    }
    if let Some(r) = &a.random {
        let [lo, hi] = r.uniform;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!("random.uniform [{lo}, {hi}]: needs finite lo < hi"));
        }
        if r.count == 0 || r.count > MAX_CELLS {
            return Err(format!("random.count {}: 1 to {MAX_CELLS}", r.count));
        }
        if target != AxisTarget::Field {
            return Err("random draws are for scenario fields".to_owned());
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(r.seed);
        return (0..r.count)
            .map(|_| {
                let u: f64 = rng.random();
                numeric(lo + (hi - lo) * u)
            })
            .collect();
    }
    Ok(Vec::new())
}

/// The quantile suffixes of a Monte Carlo cell's quantile results (`<metric>_<suffix>`).
pub(crate) const QUANTILE_SUFFIXES: [&str; 4] = ["p50", "p90", "p99", "max"];

/// The result names a cell of `job` records: exactly the keys [`crate::run_cell`] returns for it
/// (checked by a test), so a heatmap's `value` can be checked when the sweep is planned.
pub fn result_names(job: &CellJob) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    match job {
        CellJob::Tune(t) => {
            names.extend(
                t.params()
                    .controller
                    .param_names()
                    .iter()
                    .map(|k| format!("best.{k}")),
            );
            names.extend(
                [
                    "best_cost",
                    "best_fitness",
                    "evaluations",
                    "stable",
                    "spectral_abscissa_1_s",
                ]
                .map(String::from),
            );
        }
        CellJob::Robustness { .. } => {
            names.extend(
                [
                    "failure_probability",
                    "failure_ci95_lo",
                    "failure_ci95_hi",
                    "worst_sample",
                    "worst_fitness",
                ]
                .map(String::from),
            );
            for q in ["fitness", "peak_tension_n", "settle_time_s"] {
                names.extend(QUANTILE_SUFFIXES.iter().map(|s| format!("{q}_{s}")));
            }
        }
    }
    names.sort();
    names
}
