//! Monte Carlo realisations in lanes: one controller over many realisations of a scenario, each
//! lane carrying its own realisation (stage table, drag constant, cable bounds, plant delay) and
//! every metric of [`MetricsObserver`], computed with the observer's operations in its order so
//! each lane's [`Metrics`] equal [`Evaluator::metrics`] bit for bit (`tests/lanes_samples.rs`).
//!
//! The accumulators of a node are committed only where the node is clean (error inside the bound,
//! the quick divergence test passed); the rare node that is not (the run fails or diverges there,
//! or only the quick test tripped) is handed to the scalar [`MetricsObserver`] rebuilt from the
//! lane's accumulators, which observes it exactly as the scalar driver would.

use tautline_dynamics::lane::Lanes;
use tautline_dynamics::{LanePlan, Observer};
use tautline_model::drag::DragForm;

use super::{BatchStats, Feed, LaneLaw, LaneWidth, RcAlgebraic, Shared, run_kernel};
use crate::controllers::{Rc, Rtdc};
use crate::error::ControlError;
use crate::eval::Evaluator;
use crate::metrics::{Metrics, MetricsObserver, MetricsSetup, ObserverParts, SETTLING_BANDS_M};
use crate::params::ControllerSpec;

/// One realisation as a lane takes it.
#[derive(Clone, Copy)]
pub(super) struct Scene<'s> {
    /// `[g, d]` at stage-grid point `2 n + k`.
    pub(super) gd: &'s [[f64; 2]],
    pub(super) neg_c: f64,
    pub(super) lo: f64,
    pub(super) hi: f64,
    /// `tau / h` (whole steps).
    pub(super) tau_steps: usize,
    pub(super) y0: [f64; 2],
    pub(super) setup: MetricsSetup,
}

/// Constants of the accumulation shared by every lane.
#[derive(Clone, Copy)]
pub(super) struct AccConsts<S: Lanes> {
    /// `0.5 h`.
    half_h: S::V,
    bands: [S::V; 3],
    /// The second half starts at nodes with `t >= 0.5 T - 1e-9 h`.
    half_from: S::V,
    zero: S::V,
    one: S::V,
}

impl<S: Lanes> AccConsts<S> {
    /// For the step `step_s` and the horizon `horizon_s` (s) of the metrics' setup.
    pub(super) fn new(s: S, step_s: f64, horizon_s: f64) -> Self {
        Self {
            half_h: s.splat_f64s(0.5 * step_s),
            bands: SETTLING_BANDS_M.map(|b| s.splat_f64s(b)),
            half_from: s.splat_f64s(0.5 * horizon_s - 1e-9 * step_s),
            zero: s.splat_f64s(0.0),
            one: s.splat_f64s(1.0),
        }
    }
}

/// Every lane's [`MetricsObserver`] accumulators (`None` encoded as `-1` for a node index and
/// `-inf` for the second half's maximum) and its realisation's tension constants.
#[derive(Clone, Copy)]
pub(super) struct Acc<S: Lanes> {
    sum: S::V,
    last_n: S::V,
    prev_te2: S::V,
    prev_ae: S::V,
    itse: S::V,
    iae: S::V,
    max_ae: S::V,
    final_e: S::V,
    last_violation: [S::V; 3],
    max_since: [S::V; 3],
    half_max: S::V,
    t_peak: S::V,
    t_min: S::V,
    t_sum: S::V,
    nodes: S::V,
    slack: S::V,
    at_limit: S::V,
    /// `-m` (kg): tension `T = -m u`.
    neg_mass: S::V,
    /// The slack threshold `T_min + tol` (N).
    slack_at: S::V,
    /// The limit threshold `T_max - tol` (N).
    limit_at: S::V,
}

fn opt_index(x: f64) -> Option<usize> {
    (x >= 0.0).then_some(x as usize)
}

impl<S: Lanes> Acc<S> {
    pub(super) fn new(z: S::V) -> Self {
        Self {
            sum: z,
            last_n: z,
            prev_te2: z,
            prev_ae: z,
            itse: z,
            iae: z,
            max_ae: z,
            final_e: z,
            last_violation: [z; 3],
            max_since: [z; 3],
            half_max: z,
            t_peak: z,
            t_min: z,
            t_sum: z,
            nodes: z,
            slack: z,
            at_limit: z,
            neg_mass: z,
            slack_at: z,
            limit_at: z,
        }
    }

    /// Lane `l` takes the accumulators `p` of a run with setup `setup`.
    pub(super) fn set(&mut self, l: usize, p: &ObserverParts, setup: &MetricsSetup) {
        S::set(&mut self.sum, l, p.sum);
        S::set(&mut self.last_n, l, p.last_n as f64);
        S::set(&mut self.prev_te2, l, p.prev_te2);
        S::set(&mut self.prev_ae, l, p.prev_ae);
        S::set(&mut self.itse, l, p.itse);
        S::set(&mut self.iae, l, p.iae);
        S::set(&mut self.max_ae, l, p.max_ae);
        S::set(&mut self.final_e, l, p.final_e);
        for b in 0..3 {
            S::set(
                &mut self.last_violation[b],
                l,
                p.last_violation[b].map_or(-1.0, |n| n as f64),
            );
            S::set(&mut self.max_since[b], l, p.max_since[b]);
        }
        S::set(
            &mut self.half_max,
            l,
            p.half_max.unwrap_or(f64::NEG_INFINITY),
        );
        S::set(&mut self.t_peak, l, p.t_peak);
        S::set(&mut self.t_min, l, p.t_min);
        S::set(&mut self.t_sum, l, p.t_sum);
        S::set(&mut self.nodes, l, p.nodes as f64);
        S::set(&mut self.slack, l, p.slack as f64);
        S::set(&mut self.at_limit, l, p.at_limit as f64);
        // MetricsObserver's thresholds, the same expressions.
        let tol = 1e-9 * setup.tension_max_n.abs().max(1.0);
        S::set(&mut self.neg_mass, l, -setup.mass_kg);
        S::set(&mut self.slack_at, l, setup.tension_min_n + tol);
        S::set(&mut self.limit_at, l, setup.tension_max_n - tol);
    }

    /// Lane `l`'s accumulators.
    pub(super) fn get(&self, l: usize) -> ObserverParts {
        let idx = |v: &S::V| S::get(v, l) as usize;
        let half = S::get(&self.half_max, l);
        ObserverParts {
            sum: S::get(&self.sum, l),
            last_n: idx(&self.last_n),
            prev_te2: S::get(&self.prev_te2, l),
            prev_ae: S::get(&self.prev_ae, l),
            itse: S::get(&self.itse, l),
            iae: S::get(&self.iae, l),
            max_ae: S::get(&self.max_ae, l),
            final_e: S::get(&self.final_e, l),
            last_violation: self.last_violation.map(|v| opt_index(S::get(&v, l))),
            max_since: self.max_since.map(|v| S::get(&v, l)),
            half_max: (half != f64::NEG_INFINITY).then_some(half),
            t_peak: S::get(&self.t_peak, l),
            t_min: S::get(&self.t_min, l),
            t_sum: S::get(&self.t_sum, l),
            nodes: idx(&self.nodes),
            slack: idx(&self.slack),
            at_limit: idx(&self.at_limit),
        }
    }

    /// [`MetricsObserver`]'s update at a clean node (`n >= 1`, time `t`, error `e`, `|e|`,
    /// commanded input `u`, fitness sum `sum` after the node), committed in the lanes of `ok`.
    #[allow(
        clippy::too_many_arguments,
        reason = "the node's values as the kernel holds them"
    )]
    #[inline(always)]
    pub(super) fn step(
        &mut self,
        s: S,
        c: &AccConsts<S>,
        ok: S::M,
        n: S::V,
        t: S::V,
        e: S::V,
        ae: S::V,
        u: S::V,
        sum: S::V,
    ) {
        let keep = |new: S::V, old: S::V| s.select_f64s(ok, new, old);
        let te2 = s.mul_f64s(s.mul_f64s(t, e), e);
        self.sum = keep(sum, self.sum);
        self.last_n = keep(n, self.last_n);
        self.final_e = keep(e, self.final_e);
        self.max_ae = keep(s.max_f64s(self.max_ae, ae), self.max_ae);
        for b in 0..3 {
            let out = s.greater_than_f64s(ae, c.bands[b]);
            let lv = s.select_f64s(out, n, self.last_violation[b]);
            let ms = s.select_f64s(out, c.zero, s.max_f64s(self.max_since[b], ae));
            self.last_violation[b] = keep(lv, self.last_violation[b]);
            self.max_since[b] = keep(ms, self.max_since[b]);
        }
        let in_half = s.greater_than_or_equal_f64s(t, c.half_from);
        let half = s.select_f64s(in_half, s.max_f64s(self.half_max, ae), self.half_max);
        self.half_max = keep(half, self.half_max);
        let itse = s.add_f64s(
            self.itse,
            s.mul_f64s(c.half_h, s.add_f64s(self.prev_te2, te2)),
        );
        let iae = s.add_f64s(self.iae, s.mul_f64s(c.half_h, s.add_f64s(self.prev_ae, ae)));
        self.itse = keep(itse, self.itse);
        self.iae = keep(iae, self.iae);
        let tension = s.mul_f64s(self.neg_mass, u);
        let peak = s.select_f64s(
            s.greater_than_f64s(tension, self.t_peak),
            tension,
            self.t_peak,
        );
        let low = s.select_f64s(s.less_than_f64s(tension, self.t_min), tension, self.t_min);
        self.t_peak = keep(peak, self.t_peak);
        self.t_min = keep(low, self.t_min);
        self.t_sum = keep(s.add_f64s(self.t_sum, tension), self.t_sum);
        self.nodes = keep(s.add_f64s(self.nodes, c.one), self.nodes);
        let slack = s.select_f64s(
            s.less_than_or_equal_f64s(tension, self.slack_at),
            s.add_f64s(self.slack, c.one),
            self.slack,
        );
        let at_limit = s.select_f64s(
            s.greater_than_or_equal_f64s(tension, self.limit_at),
            s.add_f64s(self.at_limit, c.one),
            self.at_limit,
        );
        self.slack = keep(slack, self.slack);
        self.at_limit = keep(at_limit, self.at_limit);
        self.prev_te2 = keep(te2, self.prev_te2);
        self.prev_ae = keep(ae, self.prev_ae);
    }
}

/// The observer of a fresh run after its node 0 (state `y0`, commanded input `u0`).
pub(super) fn observer_at_start(setup: MetricsSetup, y0: [f64; 2], u0: f64) -> MetricsObserver {
    let mut o = MetricsObserver::new(setup);
    observe(&mut o, 0, 0.0, y0, u0);
    o
}

/// The scalar observer at node `n` (time `t`, state `y`, commanded input `u`): whether it stops.
pub(super) fn observe(o: &mut MetricsObserver, n: usize, t: f64, y: [f64; 2], u: f64) -> bool {
    let view = tautline_dynamics::StepView::<'_, 2, 0> {
        n,
        t,
        y: &y,
        xc: &[],
        w: 0.0,
        u_cmd: u,
        u_applied: 0.0,
    };
    <MetricsObserver as Observer<2, 0>>::observe(o, &view) == tautline_dynamics::Flow::Stop
}

/// Realisations claimed in order, each with its own scene; metrics into `out`.
struct SampleFeed<'s> {
    samples: &'s [Evaluator],
    scenes: &'s [Option<Scene<'s>>],
    spec: &'s ControllerSpec,
    next: usize,
    out: &'s mut [Option<Metrics>],
}

impl<'s, L: LaneLaw> Feed<'s, L> for SampleFeed<'s> {
    const SAMPLES: bool = true;
    fn next(&mut self) -> Option<(usize, L, f64)> {
        while self.next < self.samples.len() {
            let j = self.next;
            self.next += 1;
            let Some(sc) = &self.scenes[j] else {
                continue;
            };
            let ev = &self.samples[j];
            if let Some(law) =
                L::from_spec(self.spec, sc.setup.setpoint_m, ev.limit(), sc.setup.step_s)
            {
                return Some((j, law, f64::INFINITY));
            }
        }
        None
    }
    fn put(&mut self, _j: usize, _fitness: f64) {}
    fn put_failed_at_start(&mut self, _j: usize, _fitness: f64) {
        // Left `None`: the scalar driver runs it.
    }
    fn scene(&self, j: usize) -> Option<Scene<'s>> {
        self.scenes[j]
    }
    fn put_metrics(&mut self, j: usize, m: Metrics) {
        self.out[j] = Some(m);
    }
}

/// The metrics of `spec` on every realisation of `samples` (evaluators of one scenario's draws),
/// in order: [`Evaluator::metrics`] of each, bit for bit, with the realisations run side by side
/// in the lanes of `width` (each lane its own stage table, drag constant, cable bounds, plant
/// delay and metrics setup). A realisation the kernel cannot take (see the
/// [module docs](crate::lanes); or a grid, horizon, delay bound, fitness or set-point unlike the
/// first one's) goes through the scalar driver. Allocates one delay line of lane vectors.
///
/// # Errors
/// A lane width this machine cannot run.
pub fn metrics_of_samples(
    samples: &[Evaluator],
    spec: &ControllerSpec,
    width: LaneWidth,
) -> Result<(Vec<Metrics>, BatchStats), ControlError> {
    let resolved = width.resolve()?;
    let eligible = |ev: &Evaluator| -> Option<LanePlan> {
        let limit = ev.limit();
        let bounds_ok = limit.lo() < limit.hi() && limit.lo() <= 0.0 && 0.0 <= limit.hi();
        match (ev.plant().drag_parts().1, ev.lane_plan(), bounds_ok) {
            (DragForm::Signed, Some(p), true) => Some(p),
            _ => None,
        }
    };
    let first = samples.iter().find_map(|ev| eligible(ev).map(|p| (ev, p)));
    let mut out: Vec<Option<Metrics>> = vec![None; samples.len()];
    let mut stats = BatchStats::default();
    if let Some((ev0, plan0)) = first {
        let m0 = *ev0.metrics_setup();
        let same = |p: &LanePlan, m: &MetricsSetup| {
            p.h_s == plan0.h_s
                && p.n_steps == plan0.n_steps
                && p.tau_max_steps == plan0.tau_max_steps
                && p.mid_weights == plan0.mid_weights
                && p.capacity == plan0.capacity
                && p.divergence_bound == plan0.divergence_bound
                && p.tau_steps + 3 <= p.capacity
                && m.fitness == m0.fitness
                && m.setpoint_m == m0.setpoint_m
                && m.step_s == m0.step_s
                && m.horizon_s == m0.horizon_s
                && m.step_s == p.h_s
        };
        let scenes: Vec<Option<Scene<'_>>> = samples
            .iter()
            .map(|ev| {
                let p = eligible(ev)?;
                let m = *ev.metrics_setup();
                same(&p, &m).then(|| Scene {
                    gd: ev.plant().stage_table(),
                    neg_c: -ev.plant().drag_parts().0,
                    lo: ev.limit().lo(),
                    hi: ev.limit().hi(),
                    tau_steps: p.tau_steps,
                    y0: ev.initial_state(),
                    setup: m,
                })
            })
            .collect();
        let limit = ev0.limit();
        let shared = Shared {
            plan: plan0,
            gd: ev0.plant().stage_table(),
            neg_c: -ev0.plant().drag_parts().0,
            lo: limit.lo(),
            hi: limit.hi(),
            setpoint_m: m0.setpoint_m,
            y0: ev0.initial_state(),
            fit: m0.fitness,
            horizon_s: m0.horizon_s,
        };
        let mut feed = SampleFeed {
            samples,
            scenes: &scenes,
            spec,
            next: 0,
            out: &mut out,
        };
        stats = match spec {
            ControllerSpec::Rtdc(_) => run_kernel::<Rtdc, _>(resolved, shared, &mut feed),
            ControllerSpec::Rc(p) if !p.is_algebraic() => {
                run_kernel::<Rc, _>(resolved, shared, &mut feed)
            }
            ControllerSpec::Rc(_) => run_kernel::<RcAlgebraic, _>(resolved, shared, &mut feed),
        };
    }
    let metrics = out
        .into_iter()
        .zip(samples)
        .map(|(m, ev)| {
            m.unwrap_or_else(|| {
                stats.scalar_candidates += 1;
                ev.metrics(&mut ev.workspace(), spec)
            })
        })
        .collect();
    Ok((metrics, stats))
}
