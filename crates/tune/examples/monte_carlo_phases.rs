//! Where a Monte Carlo sample's time goes, on one thread: drawing the realisation
//! (`Scenario::sample`, with its Dryden gust table), building its evaluator (the signal tables of
//! `TuavPlant`), and the closed-loop run with every metric (`Evaluator::metrics`), each in ns per
//! simulated sample-step and per grid step; and the Dryden gust's draws alone (its `2 N + 1`
//! standard normals and the filter). `robustness/monte_carlo`'s samples and winner:
//!
//! `cargo run --profile bench -p tautline-tune --example monte_carlo_phases [-- SAMPLES]`
//! (SAMPLES defaults to 256).

use std::time::Instant;

use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_model::scenario::uncertainty::{stream, stream_id};

/// The `cable-20m` RC winner of `fixtures/golden/reproduce-paper.json` (as the bench).
const RC: [f64; 5] = [
    18.530155413587387,
    13.892182343699655,
    10.353577929973191,
    1.350455085859656,
    0.0,
];

fn main() -> anyhow::Result<()> {
    let n: u64 = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .map_err(|e| anyhow::anyhow!("SAMPLES {s:?}: {e}"))?,
        None => 256,
    };
    let sc = tautline_model::fixtures::load_scenario("unknown-delay")?;
    let spec = ControllerKind::Rc.spec(&RC)?;
    let seed = sc.tuning.seed;
    let (mut t_sample, mut t_eval, mut t_run, mut steps) = (0.0, 0.0, 0.0, 0u64);
    for k in 0..n {
        let t0 = Instant::now();
        let realised = sc.sample(k, seed)?;
        let t1 = Instant::now();
        let ev = Evaluator::new(&realised, EvalOptions::default())?;
        let mut ws = ev.workspace();
        let t2 = Instant::now();
        let m = ev.metrics(&mut ws, &spec);
        let t3 = Instant::now();
        steps += m.steps as u64;
        t_sample += (t1 - t0).as_secs_f64();
        t_eval += (t2 - t1).as_secs_f64();
        t_run += (t3 - t2).as_secs_f64();
    }
    // The gust's draws alone: 2 N + 1 standard normals from ChaCha20 per sample, filtered.
    let mut t_gust = 0.0;
    if let Some(g) = sc.uncertainty().and_then(|u| u.gust()) {
        let points = 2 * sc.n_steps() + 1;
        let mut sink = 0.0;
        for k in 0..n {
            let mut rng = stream(seed, k, stream_id("bench.gust"));
            let t0 = Instant::now();
            let u = g.velocity_series(0.5 * sc.time.step_s, points, &mut rng);
            t_gust += t0.elapsed().as_secs_f64();
            sink += u[points - 1];
        }
        std::hint::black_box(sink);
    }
    let per = |t: f64, d: f64| t / d * 1e9;
    let s = steps as f64;
    let grid = n as f64 * sc.n_steps() as f64;
    println!(
        "{n} samples, {steps} simulated sample-steps, {} grid steps each",
        sc.n_steps()
    );
    println!(
        "per simulated sample-step: sample {:.1} ns, evaluator {:.1} ns, run {:.1} ns, total {:.1} ns",
        per(t_sample, s),
        per(t_eval, s),
        per(t_run, s),
        per(t_sample + t_eval + t_run, s)
    );
    println!(
        "per grid step: sample {:.1} ns (of which the gust's draws {:.1} ns), evaluator {:.1} ns",
        per(t_sample, grid),
        per(t_gust, grid),
        per(t_eval, grid)
    );
    Ok(())
}
