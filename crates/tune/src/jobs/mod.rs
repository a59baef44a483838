//! The jobs every front end runs (the CLI's commands, a sweep's cells, the reproduction), each
//! with its settings checked once (`XParams::check` -> `XJob`) and one `run` returning a typed
//! record:
//!
//! * the tuning job ([`TuningParams`] -> [`TuningJob`] -> [`TuningRecord`]): `tautline tune`, a
//!   sweep's tuning cells;
//! * the Monte Carlo jobs ([`monte_carlo`]): one controller streamed ([`MonteCarloJob`]) and two
//!   paired on the same draws ([`ComparisonJob`]).
//!
//! A caller names the settings its own way (`--population` on the command line, `population` in
//! a sweep spec): a [`SettingError`] carries the [`Setting`], the value and the reason, and the
//! caller puts its name in front.

use std::fmt;

use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator, LaneWidth};
use tautline_hho::{IterState, Parallelism};
use tautline_model::scenario::Scenario;
use tautline_stability::{RootOptions, StabilityReport, analyse};

use crate::objective::linear_loop;
use crate::robust_tuning::{Aggregate, Draws, draw_set};
use crate::{Optimizer, StabilityCheck, TuneError, TuningConfig, TuningResult, tune, tune_robust};

pub mod monte_carlo;

pub use monte_carlo::{
    ComparisonJob, ComparisonParams, ComparisonRecord, MonteCarloJob, MonteCarloParams,
};

/// The largest population and iteration count a tuning job takes.
pub const MAX_SCALE: usize = 1_000_000;

/// The most samples a robust objective takes (each holds an evaluator with its tables).
pub const MAX_OBJECTIVE_SAMPLES: usize = 1024;

/// Collocation nodes of a tuning job's stability constraint (the reproduction's default).
pub const CONSTRAINT_NODES: usize = 8;

/// A setting of a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// The population (HHO: hawks).
    Population,
    /// The iterations.
    Iterations,
    /// A robust objective's samples `M`, or a Monte Carlo's samples.
    Samples,
    /// Which realisations a robust objective ranks.
    Draws,
    /// The scenario (a Monte Carlo needs its `uncertainty` section).
    Scenario,
    /// A comparison's test level.
    Alpha,
}

impl Setting {
    /// The setting's name without a caller's prefix: `population`, `iterations`, `samples`,
    /// `draws`, `scenario`, `alpha`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Setting::Population => "population",
            Setting::Iterations => "iterations",
            Setting::Samples => "samples",
            Setting::Draws => "draws",
            Setting::Scenario => "scenario",
            Setting::Alpha => "alpha",
        }
    }
}

/// A setting a job refuses: `value` and why; [`fmt::Display`] gives `"{value}: {reason}"`
/// for the caller to put the setting's name in front of.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{value}: {reason}")]
pub struct SettingError {
    /// The setting.
    pub setting: Setting,
    /// Its value as given.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

/// A tuning job's settings, unchecked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TuningParams {
    /// The controller tuned.
    pub controller: ControllerKind,
    /// The optimiser.
    pub optimizer: Optimizer,
    /// Population.
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
    /// Seed of the optimiser and of a robust objective's samples.
    pub seed: u64,
    /// `None`: the nominal objective; else the aggregate and the samples `M`.
    pub robust: Option<(Aggregate, usize)>,
    /// Which realisations a robust objective ranks.
    pub draws: Draws,
}

/// A checked tuning job ([`TuningParams::check`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TuningJob(TuningParams);

impl TuningParams {
    /// Checks the settings: the population within the optimiser's minimum (DE/rand/1 draws three
    /// others than the target: 4; the others 2) and [`MAX_SCALE`], 1 to [`MAX_SCALE`] iterations,
    /// 1 to [`MAX_OBJECTIVE_SAMPLES`] samples, draws other than `all` only with a robust
    /// objective.
    ///
    /// # Errors
    /// [`SettingError`] naming the first setting refused.
    pub fn check(self) -> Result<TuningJob, SettingError> {
        let err = |setting, value: String, reason: String| SettingError {
            setting,
            value,
            reason,
        };
        if let Some((_, m)) = self.robust
            && !(1..=MAX_OBJECTIVE_SAMPLES).contains(&m)
        {
            return Err(err(
                Setting::Samples,
                m.to_string(),
                format!("a robust objective takes 1 to {MAX_OBJECTIVE_SAMPLES} samples"),
            ));
        }
        if self.robust.is_none() && self.draws != Draws::All {
            return Err(err(
                Setting::Draws,
                self.draws.name().to_owned(),
                "only a robust objective draws samples (the objective is nominal)".to_owned(),
            ));
        }
        let min_population = match self.optimizer {
            Optimizer::De => 4,
            _ => 2,
        };
        if !(min_population..=MAX_SCALE).contains(&self.population) {
            return Err(err(
                Setting::Population,
                self.population.to_string(),
                format!(
                    "{} needs {min_population} to {MAX_SCALE}",
                    self.optimizer.name()
                ),
            ));
        }
        if !(1..=MAX_SCALE).contains(&self.iterations) {
            return Err(err(
                Setting::Iterations,
                self.iterations.to_string(),
                format!("1 to {MAX_SCALE}"),
            ));
        }
        Ok(TuningJob(self))
    }
}

/// What a tuning job did: the run, the winner and its fitness from rest, and the winner's nominal
/// linear loop analysed (an error when the loop has no linearisation or its roots cannot be
/// found).
#[derive(Debug)]
pub struct TuningRecord {
    /// The run: best position and cost, history, evaluations, wall time.
    pub result: TuningResult,
    /// The winner.
    pub spec: ControllerSpec,
    /// The winner's fitness on the nominal scenario, from rest.
    pub fitness: f64,
    /// The winner's nominal linear loop.
    pub stability: Result<StabilityReport, TuneError>,
}

impl TuningJob {
    /// The settings.
    #[must_use]
    pub fn params(&self) -> &TuningParams {
        &self.0
    }

    /// The run's configuration on `scenario` (its GUUB weight and stability constraint; rayon,
    /// the widest lanes).
    #[must_use]
    pub fn config(&self, scenario: &Scenario) -> TuningConfig {
        let p = &self.0;
        TuningConfig {
            controller: p.controller,
            optimizer: p.optimizer,
            population: p.population,
            iterations: p.iterations,
            seed: p.seed,
            max_evals: None,
            guub_weight: scenario.tuning.guub_penalty_weight,
            stability: StabilityCheck::of_scenario(scenario, CONSTRAINT_NODES),
            parallelism: Parallelism::Rayon,
            lanes: LaneWidth::Auto,
        }
    }

    /// The nominal evaluator the job tunes on: built (and its time grid checked against the
    /// memory budget) before anything runs, so a caller can report its refusal as bad input.
    ///
    /// # Errors
    /// The evaluator's [`tautline_control::ControlError`].
    pub fn evaluator(
        &self,
        scenario: &Scenario,
    ) -> Result<Evaluator, tautline_control::ControlError> {
        Evaluator::new(scenario, EvalOptions::default())
    }

    /// Tunes on `scenario` (in the current rayon pool; `on_iter` after every iteration) and
    /// analyses the winner: [`TuningJob::evaluator`], then [`TuningJob::run_on`].
    ///
    /// # Errors
    /// [`TuneError`] of the evaluator, the draws, the optimiser or the winner's gains.
    pub fn run(
        &self,
        scenario: &Scenario,
        on_iter: &mut dyn FnMut(&IterState<'_>),
    ) -> Result<TuningRecord, TuneError> {
        let ev = self.evaluator(scenario)?;
        self.run_on(scenario, &ev, on_iter)
    }

    /// [`TuningJob::run`] on the nominal evaluator `ev` of `scenario`.
    ///
    /// # Errors
    /// [`TuneError`] of the draws, the optimiser or the winner's gains.
    pub fn run_on(
        &self,
        scenario: &Scenario,
        ev: &Evaluator,
        on_iter: &mut dyn FnMut(&IterState<'_>),
    ) -> Result<TuningRecord, TuneError> {
        let p = &self.0;
        let cfg = self.config(scenario);
        let result = match p.robust {
            None => tune(ev, &cfg, on_iter)?,
            Some((agg, m)) => {
                let set = draw_set(scenario, m, p.seed, p.draws)?;
                tune_robust(scenario, ev, &set.evaluators, agg, &cfg, on_iter)?
            }
        };
        let spec = p.controller.spec(&result.best_position)?;
        let mut ws = ev.workspace();
        let fitness = ev.fitness_of(&mut ws, &spec);
        let stability = linear_loop(scenario, &spec)
            .and_then(|lp| Ok(analyse(&lp, &RootOptions::default(), None)?));
        Ok(TuningRecord {
            result,
            spec,
            fitness,
            stability,
        })
    }
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> TuningParams {
        TuningParams {
            controller: ControllerKind::Rc,
            optimizer: Optimizer::Hho,
            population: 8,
            iterations: 3,
            seed: 1,
            robust: None,
            draws: Draws::All,
        }
    }

    #[test]
    fn each_refused_setting_is_named_with_its_value_and_reason() {
        assert!(params().check().is_ok());
        let e = TuningParams {
            optimizer: Optimizer::De,
            population: 3,
            ..params()
        }
        .check()
        .unwrap_err();
        assert_eq!(e.setting, Setting::Population);
        assert_eq!(e.to_string(), "3: de needs 4 to 1000000");
        let e = TuningParams {
            iterations: 0,
            ..params()
        }
        .check()
        .unwrap_err();
        assert_eq!(
            (e.setting, e.to_string()),
            (Setting::Iterations, "0: 1 to 1000000".into())
        );
        let e = TuningParams {
            robust: Some((Aggregate::Mean, 1025)),
            ..params()
        }
        .check()
        .unwrap_err();
        assert_eq!(e.setting, Setting::Samples);
        assert_eq!(
            e.to_string(),
            "1025: a robust objective takes 1 to 1024 samples"
        );
        let e = TuningParams {
            draws: Draws::Feasible,
            ..params()
        }
        .check()
        .unwrap_err();
        assert_eq!(e.setting, Setting::Draws);
        assert!(
            e.to_string()
                .starts_with("feasible: only a robust objective")
        );
    }
}
