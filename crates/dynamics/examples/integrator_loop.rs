//! The loops of `benches/integrator.rs` as a plain binary, for instruction-level profiling
//! (`valgrind --tool=callgrind target/release/examples/integrator_loop 10`) and quick timing: runs
//! each 10,000-step loop N times (default 100) and prints the best ns per step.

use std::hint::black_box;
use std::time::Instant;
use tautline_dynamics::{Controller, NoObserver, Plant, SimSpec, Stage, ZeroHistory};

/// x'' = -c v|v| + g(t) u(t - tau) + d(t), with g and d tabulated on the stage grid.
struct Loop {
    c: f64,
    /// (g, d) at t_n, t_n + h/2 for each step, and at t_N.
    table: Vec<[f64; 2]>,
}

impl Loop {
    fn new(h: f64, n: usize) -> Self {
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
struct Rtdc<const EXACT_DECAY: bool> {
    a: f64,
    b: f64,
    gamma: f64,
    k: f64,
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
    fn output_rate(
        &self,
        _t: f64,
        _y: &[f64; 2],
        _dy: &[f64; 2],
        _xc: &[f64; 2],
        dxc: &[f64; 2],
        _w: f64,
        _dw: f64,
    ) -> f64 {
        dxc[1]
    }
}
/// (best, median) ns per step over `reps` runs.
fn time<const EXACT_DECAY: bool>(
    reps: usize,
    plant: &Loop,
    sim: &mut tautline_dynamics::Simulation,
) -> (f64, f64) {
    let ctrl = Rtdc::<EXACT_DECAY> {
        a: 2.0,
        b: 0.5,
        gamma: 0.3,
        k: 8.0,
    };
    let mut times: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            let r = sim.run(
                plant,
                &ctrl,
                black_box([1.0, 0.0]),
                &ZeroHistory,
                &mut NoObserver,
            );
            black_box(r.y);
            t.elapsed().as_secs_f64() * 1e9 / 10_000.0
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    let h = 1e-3;
    let plant = Loop::new(h, 10_000);
    let mut sim = SimSpec::new(h, 10.0, 0.5, 1.0).check().expect("valid spec");
    let ctrl = Rtdc::<false> {
        a: 2.0,
        b: 0.5,
        gamma: 0.3,
        k: 8.0,
    };
    let r = sim.run(&plant, &ctrl, [1.0, 0.0], &ZeroHistory, &mut NoObserver);
    println!("x(10 s) = {:.15} m (RK4)", r.y[0]);
    let (b, m) = time::<false>(reps, &plant, &mut sim);
    println!("rk4_delayed_loop_10k:    best {b:.2}, median {m:.2} ns per step");
    let (b, m) = time::<true>(reps, &plant, &mut sim);
    println!("etdrk4_delayed_loop_10k: best {b:.2}, median {m:.2} ns per step");
}
