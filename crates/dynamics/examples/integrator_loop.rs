//! The benchmark loop of `benches/integrator.rs` as a plain binary, for instruction-level profiling
//! (`valgrind --tool=callgrind target/release/examples/integrator_loop 20`): runs the 10,000-step
//! loop N times (default 100) and prints ns per step.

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
struct Rtdc {
    a: f64,
    b: f64,
    gamma: f64,
    k: f64,
}

impl Controller<2, 2> for Rtdc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }
    fn decay_rates(&self) -> [f64; 2] {
        [0.0, self.gamma + self.k]
    }
    const DECAYING: [bool; 2] = [false, true];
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
fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    let h = 1e-3;
    let n = 10_000;
    let plant = Loop::new(h, n);
    let ctrl = Rtdc {
        a: 2.0,
        b: 0.5,
        gamma: 0.3,
        k: 8.0,
    };
    let mut sim = SimSpec::new(h, n as f64 * h, 0.5, 1.0)
        .check()
        .expect("valid spec");
    let mut best = f64::MAX;
    for _ in 0..reps {
        let t = Instant::now();
        let r = sim.run(
            &plant,
            &ctrl,
            black_box([1.0, 0.0]),
            &ZeroHistory,
            &mut NoObserver,
        );
        black_box(r.y);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("best {:.2} ns per step", best * 1e9 / n as f64);
}
