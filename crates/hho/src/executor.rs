//! The executor owns termination and observers; solvers only know how to take one step.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use crate::{Error, IterState, Objective, Parallelism, Solver, better_or_equal};

/// Receives the state after `init` (iteration 0) and after every iteration.
pub trait IterObserver {
    /// Called once per iteration with the solver's state.
    fn observe_iter(&mut self, state: &IterState<'_>);
}

impl<F: FnMut(&IterState<'_>)> IterObserver for F {
    fn observe_iter(&mut self, state: &IterState<'_>) {
        self(state)
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TerminationReason {
    /// The iteration limit (the executor's, or the solver's own schedule length) was reached.
    Iterations,
    /// The evaluation budget was reached or exceeded (checked between iterations).
    EvalBudget,
    /// The best cost reached the target (`best <= target`).
    TargetCost,
    /// The stop flag was raised.
    StopFlag,
}

/// Summary of a finished run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// Solver name.
    pub solver: String,
    /// Best cost found.
    pub best_cost: f64,
    /// Its position.
    pub best_position: Vec<f64>,
    /// Iterations completed (not counting `init`).
    pub iterations: usize,
    /// Objective evaluations used.
    pub evals: u64,
    /// Why the run stopped.
    pub reason: TerminationReason,
}

/// A finished run: the report and the solver (for algorithm-specific statistics).
#[derive(Debug)]
pub struct Finished<S> {
    /// The summary.
    pub report: RunReport,
    /// The solver in its final state.
    pub solver: S,
}

/// Runs a [`Solver`] on an [`Objective`] until a termination criterion holds.
///
/// Termination is checked after `init` and after every iteration, in this order: stop flag,
/// target cost, evaluation budget, iteration limit. An iteration once started always completes,
/// so the evaluation count may exceed `max_evals` by at most one iteration's evaluations.
///
/// ```
/// use tautline_hho::{Executor, Parallelism, IterLog, testfns::Sphere, hho::{Hho, HhoParams}};
/// let f = Sphere::new(5, -10.0, 10.0).unwrap();
/// let hho = Hho::new(HhoParams::new(20, 50).seed(7).check().unwrap());
/// let mut history = IterLog::default();
/// let out = Executor::new(&f, hho)
///     .parallelism(Parallelism::Sequential)
///     .observer(&mut history)
///     .run()
///     .unwrap();
/// assert_eq!(out.report.iterations, 50);
/// assert_eq!(history.records.len(), 51); // init + 50 iterations
/// assert!(out.report.best_cost < 1e-6);
/// ```
pub struct Executor<'a, O: ?Sized, S> {
    obj: &'a O,
    solver: S,
    par: Parallelism,
    max_iters: Option<usize>,
    max_evals: Option<u64>,
    target_cost: Option<f64>,
    stop: Option<Arc<AtomicBool>>,
    observers: Vec<&'a mut dyn IterObserver>,
}

impl<'a, O: Objective + ?Sized, S: Solver> Executor<'a, O, S> {
    /// A run of `solver` on `obj`, sequential, limited only by the solver's own schedule.
    pub fn new(obj: &'a O, solver: S) -> Self {
        Self {
            obj,
            solver,
            par: Parallelism::Sequential,
            max_iters: None,
            max_evals: None,
            target_cost: None,
            stop: None,
            observers: Vec::new(),
        }
    }

    /// How bulk evaluations run (default [`Parallelism::Sequential`]).
    pub fn parallelism(mut self, par: Parallelism) -> Self {
        self.par = par;
        self
    }

    /// Stop after at most `n` iterations (never more than the solver's schedule).
    pub fn max_iters(mut self, n: usize) -> Self {
        self.max_iters = Some(n);
        self
    }

    /// Stop once at least `n` evaluations have been used (`n >= 1`, checked in `run`).
    pub fn max_evals(mut self, n: u64) -> Self {
        self.max_evals = Some(n);
        self
    }

    /// Stop once the best cost is `<= target`.
    pub fn target_cost(mut self, target: f64) -> Self {
        self.target_cost = Some(target);
        self
    }

    /// Stop when `flag` becomes true (checked between iterations).
    pub fn stop_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// Adds an observer, called after `init` and after every iteration.
    pub fn observer(mut self, obs: &'a mut dyn IterObserver) -> Self {
        self.observers.push(obs);
        self
    }

    /// Runs to termination.
    pub fn run(mut self) -> Result<Finished<S>, Error> {
        if self.max_evals == Some(0) {
            return Err(Error::EvalBudget(0));
        }
        if let Some(t) = self.target_cost
            && t.is_nan()
        {
            return Err(Error::Parameter {
                name: "target_cost",
                value: t,
                expected: "not NaN",
            });
        }
        let iter_limit = self
            .max_iters
            .unwrap_or(usize::MAX)
            .min(self.solver.max_iters());
        self.solver.init(self.obj, self.par)?;
        let reason = loop {
            let st = self.solver.state().ok_or(Error::NotInitialised)?;
            for o in self.observers.iter_mut() {
                o.observe_iter(&st);
            }
            if let Some(flag) = &self.stop
                && flag.load(Ordering::Relaxed)
            {
                break TerminationReason::StopFlag;
            }
            if let Some(t) = self.target_cost
                && st.best_cost.is_finite()
                && better_or_equal(st.best_cost, t)
            {
                break TerminationReason::TargetCost;
            }
            if let Some(m) = self.max_evals
                && st.evals >= m
            {
                break TerminationReason::EvalBudget;
            }
            if st.iter >= iter_limit {
                break TerminationReason::Iterations;
            }
            self.solver.next_iter(self.obj, self.par)?;
        };
        let st = self.solver.state().ok_or(Error::NotInitialised)?;
        let report = RunReport {
            solver: self.solver.name(),
            best_cost: st.best_cost,
            best_position: st.best_position.to_vec(),
            iterations: st.iter,
            evals: st.evals,
            reason,
        };
        Ok(Finished {
            report,
            solver: self.solver,
        })
    }
}

/// One row of an [`IterLog`]: what Figures 5-6 of the Drones paper plot, and more.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterRecord {
    /// Iteration (0 = initial population).
    pub iter: usize,
    /// Evaluations so far.
    pub evals: u64,
    /// Best cost so far.
    pub best_cost: f64,
    /// Best position so far.
    pub best_position: Vec<f64>,
    /// Mean of the finite costs of the current population (`None` if none is finite), as in
    /// [`IterState::costs`] (exact only with [`crate::ExactCosts`]).
    pub cost_mean: Option<f64>,
    /// Population standard deviation of the finite costs (`None` if none is finite).
    pub cost_std: Option<f64>,
    /// Number of NaN or infinite costs in the current population.
    pub cost_nonfinite: usize,
    /// Per-dimension mean of the current positions.
    pub position_mean: Vec<f64>,
    /// Per-dimension population standard deviation of the current positions.
    pub position_std: Vec<f64>,
}

impl IterRecord {
    /// Summarises a state.
    pub fn from_state(st: &IterState<'_>) -> Self {
        let finite: Vec<f64> = st.costs.iter().copied().filter(|c| c.is_finite()).collect();
        let (cost_mean, cost_std) = if finite.is_empty() {
            (None, None)
        } else {
            let (m, s) = mean_std(finite.iter().copied());
            (Some(m), Some(s))
        };
        let n = st.population();
        let d = st.dim;
        let mut position_mean = vec![0.0; d];
        let mut position_std = vec![0.0; d];
        for j in 0..d {
            let (m, s) = mean_std((0..n).map(|i| st.positions[i * d + j]));
            position_mean[j] = m;
            position_std[j] = s;
        }
        Self {
            iter: st.iter,
            evals: st.evals,
            best_cost: st.best_cost,
            best_position: st.best_position.to_vec(),
            cost_mean,
            cost_std,
            cost_nonfinite: st.costs.len() - finite.len(),
            position_mean,
            position_std,
        }
    }
}

/// Two-pass mean and population standard deviation (0, 0 for an empty iterator).
fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (sum, count) = values
        .clone()
        .fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    if count == 0 {
        return (0.0, 0.0);
    }
    let mean = sum / count as f64;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / count as f64;
    (mean, var.sqrt())
}

/// Records an [`IterRecord`] per iteration (serialise it for the convergence figures).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct IterLog {
    /// One record per observed iteration, in order.
    pub records: Vec<IterRecord>,
}

impl IterObserver for IterLog {
    fn observe_iter(&mut self, state: &IterState<'_>) {
        self.records.push(IterRecord::from_state(state));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_std_known_values() {
        let (m, s) = mean_std([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0].into_iter());
        assert_eq!(m, 5.0);
        assert_eq!(s, 2.0);
    }

    #[test]
    fn record_skips_nonfinite_costs() {
        let pos = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let costs = [1.0, f64::NAN, 3.0];
        let st = IterState {
            iter: 2,
            evals: 9,
            best_cost: 1.0,
            best_position: &pos[0..2],
            positions: &pos,
            costs: &costs,
            dim: 2,
        };
        let r = IterRecord::from_state(&st);
        assert_eq!(r.cost_mean, Some(2.0));
        assert_eq!(r.cost_std, Some(1.0));
        assert_eq!(r.cost_nonfinite, 1);
        assert_eq!(r.position_mean, vec![2.0, 3.0]);
        let all_nan = [f64::NAN; 3];
        let st2 = IterState {
            costs: &all_nan,
            ..st
        };
        let r2 = IterRecord::from_state(&st2);
        assert_eq!((r2.cost_mean, r2.cost_nonfinite), (None, 3));
    }
}
