//! The Monte Carlo jobs: one controller over a scenario's uncertainty, streamed
//! ([`MonteCarloParams`] -> [`MonteCarloJob`]: `tautline robustness`, a sweep's Monte Carlo cells,
//! `tautline tune --mc-samples`), and two controllers paired on the same draws
//! ([`ComparisonParams`] -> [`ComparisonJob`]: `tautline compare`). The oracle's verdict of each
//! realisation is part of every sample's record ([`SampleResult::oracle`]); its summary is part
//! of both jobs' records.

use serde::Serialize;
use tautline_control::{ControllerSpec, LaneWidth};
use tautline_model::scenario::Scenario;

use super::{Setting, SettingError};
use crate::TuneError;
use crate::robust::{
    MAX_SAMPLES, MAX_STREAMED_SAMPLES, MonteCarloReport, OracleSummary, Paired, SampleResult,
    SignTest, Tally, check_monte_carlo_memory, monte_carlo_blocks, monte_carlo_many,
    oracle_summary, paired, sign_test,
};

fn err(setting: Setting, value: String, reason: String) -> SettingError {
    SettingError {
        setting,
        value,
        reason,
    }
}

/// `scenario` has an `uncertainty` section to sample (else every draw is the nominal run).
fn check_uncertain(scenario: &Scenario) -> Result<(), SettingError> {
    if scenario.uncertainty().is_none() {
        return Err(err(
            Setting::Scenario,
            scenario.name.clone(),
            "no uncertainty section (every sample would be the nominal run)".to_owned(),
        ));
    }
    Ok(())
}

fn check_samples(samples: u64, max: u64) -> Result<(), SettingError> {
    if samples == 0 || samples > max {
        return Err(err(
            Setting::Samples,
            samples.to_string(),
            format!("between 1 and {max}"),
        ));
    }
    Ok(())
}

/// A Monte Carlo job's settings, unchecked: one controller on `samples` realisations of
/// `scenario` drawn with `seed` (default: the scenario's `tuning.seed`).
#[derive(Clone, Debug)]
pub struct MonteCarloParams {
    /// The scenario, with an `uncertainty` section.
    pub scenario: Scenario,
    /// The controller.
    pub spec: ControllerSpec,
    /// Realisations, 1 to [`MAX_STREAMED_SAMPLES`].
    pub samples: u64,
    /// Seed of the draws; `None`: the scenario's `tuning.seed`.
    pub seed: Option<u64>,
    /// SIMD width of the simulations (the results do not depend on it).
    pub lanes: LaneWidth,
}

/// A checked Monte Carlo job ([`MonteCarloParams::check`]).
#[derive(Clone, Debug)]
pub struct MonteCarloJob {
    params: MonteCarloParams,
    seed: u64,
}

impl MonteCarloParams {
    /// Checks the settings: the scenario has an `uncertainty` section, and 1 to
    /// [`MAX_STREAMED_SAMPLES`] samples.
    ///
    /// # Errors
    /// [`SettingError`] naming the first setting refused ([`Setting::Scenario`],
    /// [`Setting::Samples`]).
    pub fn check(self) -> Result<MonteCarloJob, SettingError> {
        check_uncertain(&self.scenario)?;
        check_samples(self.samples, MAX_STREAMED_SAMPLES)?;
        let seed = self.seed.unwrap_or(self.scenario.tuning.seed);
        Ok(MonteCarloJob { params: self, seed })
    }
}

impl MonteCarloJob {
    /// The settings.
    #[must_use]
    pub fn params(&self) -> &MonteCarloParams {
        &self.params
    }

    /// The seed of the draws (the scenario's when none was given).
    #[must_use]
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Refuses, before anything runs, a run whose threads in the current rayon pool cannot each
    /// hold one realisation within the memory budget.
    ///
    /// # Errors
    /// [`TuneError::MemoryBudget`].
    pub fn check_memory(&self) -> Result<(), TuneError> {
        check_monte_carlo_memory(&self.params.scenario, self.params.samples)
    }

    /// Runs the samples in the current rayon pool, in blocks of consecutive samples handed to
    /// `on_block` in index order (bit for bit what one run of them all gives), and tallies them.
    ///
    /// # Errors
    /// The Monte Carlo's [`TuneError`], or whatever `on_block` returns, which stops the run.
    pub fn run<E: From<TuneError>>(
        &self,
        mut on_block: impl FnMut(&[SampleResult]) -> Result<(), E>,
    ) -> Result<Tally, E> {
        let p = &self.params;
        let mut tally = Tally::with_capacity(usize::try_from(p.samples).unwrap_or(0));
        monte_carlo_blocks(
            &p.scenario,
            std::slice::from_ref(&p.spec),
            p.samples,
            self.seed,
            p.lanes,
            |block: &[Vec<SampleResult>]| -> Result<(), E> {
                let results = block.first().map_or(&[][..], Vec::as_slice);
                results.iter().for_each(|r| tally.push(r));
                on_block(results)
            },
        )?;
        Ok(tally)
    }

    /// The summary of a run's tally; `replay(k)` is the command that replays sample `k`.
    #[must_use]
    pub fn report(&self, tally: &Tally, replay: impl Fn(u64) -> String) -> MonteCarloReport {
        tally.report(self.seed, replay)
    }
}

/// A comparison's settings, unchecked: controllers A and B on the same `samples` realisations of
/// `scenario` (common random numbers), the tests at level `alpha`.
#[derive(Clone, Debug)]
pub struct ComparisonParams {
    /// The scenario, with an `uncertainty` section.
    pub scenario: Scenario,
    /// A, then B.
    pub specs: [ControllerSpec; 2],
    /// Realisations, 1 to [`MAX_SAMPLES`] (every record is kept for the pairing).
    pub samples: u64,
    /// Seed of the draws; `None`: the scenario's `tuning.seed`.
    pub seed: Option<u64>,
    /// Level of the tests' verdicts, in (0, 1).
    pub alpha: f64,
}

/// A checked comparison ([`ComparisonParams::check`]).
#[derive(Clone, Debug)]
pub struct ComparisonJob {
    params: ComparisonParams,
    seed: u64,
}

/// What a comparison found (`tautline compare --json`'s numbers).
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonRecord {
    /// The oracle's verdicts on the draws (`None` for an unlimited cable).
    pub oracle: Option<OracleSummary>,
    /// Failures on every draw, paired (exact McNemar).
    pub all: Paired,
    /// Failures on the draws the oracle finds feasible, paired.
    pub feasible: Paired,
    /// The fitness on the feasible draws (sign test).
    pub fitness_feasible: SignTest,
}

impl ComparisonParams {
    /// Checks the settings: `alpha` in (0, 1), the scenario has an `uncertainty` section, and 1
    /// to [`MAX_SAMPLES`] samples.
    ///
    /// # Errors
    /// [`SettingError`] naming the first setting refused ([`Setting::Alpha`],
    /// [`Setting::Scenario`], [`Setting::Samples`]).
    pub fn check(self) -> Result<ComparisonJob, SettingError> {
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(err(
                Setting::Alpha,
                self.alpha.to_string(),
                "must be in (0, 1)".to_owned(),
            ));
        }
        check_uncertain(&self.scenario)?;
        check_samples(self.samples, MAX_SAMPLES)?;
        let seed = self.seed.unwrap_or(self.scenario.tuning.seed);
        Ok(ComparisonJob { params: self, seed })
    }
}

impl ComparisonJob {
    /// The settings.
    #[must_use]
    pub fn params(&self) -> &ComparisonParams {
        &self.params
    }

    /// The seed of the draws (the scenario's when none was given).
    #[must_use]
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Runs both controllers on the same draws in the current rayon pool and pairs them.
    ///
    /// # Errors
    /// The Monte Carlo's [`TuneError`].
    pub fn run(&self) -> Result<ComparisonRecord, TuneError> {
        let p = &self.params;
        let results = monte_carlo_many(&p.scenario, &p.specs, p.samples, self.seed)?;
        let (a, b) = (&results[0], &results[1]);
        Ok(ComparisonRecord {
            oracle: oracle_summary(a),
            all: paired(a, b, false),
            feasible: paired(a, b, true),
            fitness_feasible: sign_test(a, b, true),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tautline_control::ControllerKind;
    use tautline_model::fixtures;

    fn rc() -> ControllerSpec {
        ControllerKind::Rc
            .parse_params("18.53,13.89,10.35,1.35,0")
            .expect("gains")
    }

    #[test]
    fn each_refused_setting_is_named_with_its_value_and_reason() {
        let uncertain = fixtures::load_scenario("unknown-delay").expect("scenario");
        let nominal = fixtures::load_scenario("table2").expect("scenario");
        let mc = |scenario: &Scenario, samples| {
            MonteCarloParams {
                scenario: scenario.clone(),
                spec: rc(),
                samples,
                seed: None,
                lanes: LaneWidth::Auto,
            }
            .check()
        };
        let job = mc(&uncertain, 8).expect("valid");
        assert_eq!(job.seed(), uncertain.tuning.seed);
        let e = mc(&nominal, 8).unwrap_err();
        assert_eq!(e.setting, Setting::Scenario);
        assert_eq!(
            e.to_string(),
            "table2: no uncertainty section (every sample would be the nominal run)"
        );
        for n in [0, MAX_STREAMED_SAMPLES + 1] {
            let e = mc(&uncertain, n).unwrap_err();
            assert_eq!(
                (e.setting, e.to_string()),
                (Setting::Samples, format!("{n}: between 1 and 1000000"))
            );
        }
        let cmp = |samples, alpha| {
            ComparisonParams {
                scenario: uncertain.clone(),
                specs: [rc(), rc()],
                samples,
                seed: Some(3),
                alpha,
            }
            .check()
        };
        assert_eq!(cmp(8, 0.05).expect("valid").seed(), 3);
        for alpha in [0.0, 1.0, f64::NAN] {
            assert_eq!(cmp(8, alpha).unwrap_err().setting, Setting::Alpha);
        }
        let e = cmp(MAX_SAMPLES + 1, 0.05).unwrap_err();
        assert_eq!(e.to_string(), "100001: between 1 and 100000");
    }

    #[test]
    fn the_streamed_job_tallies_what_the_whole_run_gives() {
        let sc = fixtures::load_scenario("unknown-delay").expect("scenario");
        let job = MonteCarloParams {
            scenario: sc.clone(),
            spec: rc(),
            samples: 12,
            seed: Some(5),
            lanes: LaneWidth::Auto,
        }
        .check()
        .expect("valid");
        let mut seen = 0u64;
        let tally = job
            .run(|block: &[SampleResult]| -> Result<(), TuneError> {
                seen += block.len() as u64;
                Ok(())
            })
            .expect("run");
        assert_eq!(seen, 12);
        let whole = crate::robust::monte_carlo(&sc, &rc(), 12, 5).expect("run");
        let direct = crate::robust::summarise(&whole, 5, |k| k.to_string());
        let streamed = job.report(&tally, |k| k.to_string());
        assert_eq!(
            serde_json::to_string(&streamed).expect("json"),
            serde_json::to_string(&direct).expect("json")
        );
    }
}
