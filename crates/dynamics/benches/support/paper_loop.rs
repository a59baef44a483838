//! The paper-shaped loop shared by `benches/integrator.rs` and `examples/integrator_loop.rs`
//! (included by `#[path]`, so both time exactly the same code).

use std::hint::black_box;
use tautline_dynamics::{
    ContinuousSim, Controller, NoObserver, Plant, Stage, StageValues, Workspace, ZeroHistory,
};

/// x'' = -c v|v| + g(t) u(t - tau) + d(t), with g and d tabulated on the stage grid.
pub struct Loop {
    c: f64,
    /// (g, d) at t_n, t_n + h/2 for each step, and at t_N.
    table: Vec<[f64; 2]>,
}

impl Loop {
    pub fn new(h: f64, n: usize) -> Self {
        let mut table = Vec::with_capacity(2 * n + 1);
        for k in 0..=2 * n {
            let t = 0.5 * h * k as f64;
            table.push([
                1.0 + 0.2 * (5.0 * t).sin(),
                7.0 + (2.0 * t).sin() + 0.5 * (20.0 * t).sin(),
            ]);
        }
        Self { c: 0.174929, table }
    }
}

impl Plant<2> for Loop {
    #[inline(always)]
    fn rhs(&self, s: Stage, y: &[f64; 2], ud: f64) -> [f64; 2] {
        let [g, d] = match s.grid {
            Some((n, k)) => self.table[2 * n + k as usize],
            None => [
                1.0 + 0.2 * (5.0 * s.t).sin(),
                7.0 + (2.0 * s.t).sin() + 0.5 * (20.0 * s.t).sin(),
            ],
        };
        [y[1], -self.c * y[1] * y[1].abs() + g * ud + d]
    }
}

/// lambda = e' + a e + b I - gamma W - u,  u' = -gamma u + K lambda,  I' = e,  e = -x.
/// `EXACT_DECAY`: the filter's decay `gamma + K` is integrated exactly (ETDRK4); otherwise every
/// state takes classic RK4.
pub struct Rtdc<const EXACT_DECAY: bool> {
    pub a: f64,
    pub b: f64,
    pub gamma: f64,
    pub k: f64,
}

impl<const EXACT_DECAY: bool> Rtdc<EXACT_DECAY> {
    /// The gains every timed loop runs.
    pub const TIMED: Self = Self {
        a: 2.0,
        b: 0.5,
        gamma: 0.3,
        k: 8.0,
    };
}

/// One run of `plant` under `ctrl` from x = 1 m at rest with no history: the final state.
pub fn run_once<const EXACT_DECAY: bool>(
    sim: &ContinuousSim,
    ws: &mut Workspace,
    plant: &Loop,
    ctrl: &Rtdc<EXACT_DECAY>,
) -> [f64; 2] {
    let r = sim.run(
        ws,
        plant,
        ctrl,
        black_box([1.0, 0.0]),
        &ZeroHistory,
        &mut NoObserver,
    );
    black_box(r.y)
}

impl<const EXACT_DECAY: bool> Controller<2, 2> for Rtdc<EXACT_DECAY> {
    const DECAYING: [bool; 2] = [false, EXACT_DECAY];
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }
    fn decay_rates(&self) -> [f64; 2] {
        [
            0.0,
            if EXACT_DECAY {
                self.gamma + self.k
            } else {
                0.0
            },
        ]
    }
    #[inline(always)]
    fn rhs(&self, _s: Stage, y: &[f64; 2], xc: &[f64; 2], w: f64) -> [f64; 2] {
        let e = -y[0];
        let lambda = -y[1] + self.a * e + self.b * xc[0] - self.gamma * w - xc[1];
        [e, -self.gamma * xc[1] + self.k * lambda]
    }
    #[inline(always)]
    fn output(&self, _t: f64, _y: &[f64; 2], xc: &[f64; 2], _w: f64) -> f64 {
        xc[1]
    }
    #[inline(always)]
    fn output_rate(&self, at: &StageValues<'_, 2, 2>) -> f64 {
        let StageValues { dxc, .. } = *at;
        dxc[1]
    }
}
