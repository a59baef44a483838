//! Times [`Evaluator::fitness_batch`] at every lane width on one thread:
//! `cargo run -p tautline-control --release --example lanes_timing [candidates]`.
//! Prints ns per candidate step (steps counted by the kernel).

use std::time::Instant;
use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(256);
    let sc = tautline_model::fixtures::load_scenario("table2").expect("table2");
    let ev = Evaluator::new(&sc, EvalOptions::default()).expect("evaluator");
    let mut ws = ev.workspace();
    let centre = [5.0, 1.0, 1.0, 200.0];
    let specs: Vec<_> = (0..n)
        .map(|j| {
            let f = 1.0 + 0.1 * ((j as f64 * 0.618_034).fract() - 0.5);
            ControllerKind::Rtdc
                .spec(&centre.map(|c| c * f))
                .expect("gains")
        })
        .collect();
    let mut out = vec![0.0; n];
    let t = Instant::now();
    for s in &specs {
        std::hint::black_box(ev.fitness_of(&mut ws, s));
    }
    let scalar_driver = t.elapsed().as_secs_f64();
    let only = std::env::args()
        .nth(2)
        .map(|a| LaneWidth::parse(&a).expect("lane width"));
    for w in [LaneWidth::Scalar, LaneWidth::Avx2, LaneWidth::Avx512] {
        if only.is_some_and(|o| o != w) {
            continue;
        }
        if w.lanes().is_err() {
            println!("{:>8}: not available", w.name());
            continue;
        }
        let mut best = f64::MAX;
        let mut steps = 0;
        for _ in 0..7 {
            let t = Instant::now();
            let st = ev
                .fitness_batch(&mut ws, &specs, &mut out, w)
                .expect("batch");
            best = best.min(t.elapsed().as_secs_f64());
            steps = st.candidate_steps;
        }
        println!(
            "{:>8}: {:.2} ns per candidate step ({} steps)",
            w.name(),
            best * 1e9 / steps as f64,
            steps
        );
    }
    println!(
        "  driver: {:.2} ns per candidate step (fitness_of, one by one)",
        scalar_driver * 1e9 / (n as f64 * 10_000.0)
    );
}
