//! The loops of `benches/integrator.rs` as a plain binary, for instruction-level profiling
//! (`valgrind --tool=callgrind target/release/examples/integrator_loop 10`) and quick timing: runs
//! each 10,000-step loop N times (default 100) and prints the best ns per step.

use std::time::Instant;
use tautline_dynamics::SimSpec;

#[path = "../benches/support/paper_loop.rs"]
mod paper_loop;
use paper_loop::{Loop, Rtdc, run_once};

/// (best, median) ns per step over `reps` runs.
fn time<const EXACT_DECAY: bool>(
    reps: usize,
    plant: &Loop,
    sim: &tautline_dynamics::ContinuousSim,
    ws: &mut tautline_dynamics::Workspace,
) -> (f64, f64) {
    let ctrl = Rtdc::<EXACT_DECAY>::TIMED;
    let mut times: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            run_once(sim, ws, plant, &ctrl);
            t.elapsed().as_secs_f64() * 1e9 / 10_000.0
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

fn main() {
    let reps: usize = match std::env::args().nth(1) {
        None => 100,
        Some(a) => match a.parse() {
            Ok(n) if n > 0 => n,
            _ => {
                eprintln!(
                    "error: repetitions = {a:?}: a whole number >= 1\nusage: integrator_loop [REPS]"
                );
                std::process::exit(2);
            }
        },
    };
    let h = 1e-3;
    let plant = Loop::new(h, 10_000);
    let sim = SimSpec::new(h, 10.0, 0.5, 1.0)
        .check_continuous()
        .expect("valid spec");
    let mut ws = sim.workspace();
    let y = run_once(&sim, &mut ws, &plant, &Rtdc::<false>::TIMED);
    println!("x(10 s) = {:.15} m (RK4)", y[0]);
    let (b, m) = time::<false>(reps, &plant, &sim, &mut ws);
    println!("rk4_delayed_loop_10k:    best {b:.2}, median {m:.2} ns per step");
    let (b, m) = time::<true>(reps, &plant, &sim, &mut ws);
    println!("etdrk4_delayed_loop_10k: best {b:.2}, median {m:.2} ns per step");
}
