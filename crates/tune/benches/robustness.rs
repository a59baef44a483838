//! `robustness/monte_carlo`: 64 samples of `unknown-delay` (delay, mass, drag, coupling, phases
//! and a Dryden gust drawn per sample) with the `cable-20m` RC winner, through
//! `tune::robust::monte_carlo` on the rayon pool. Throughput is in simulated sample-steps
//! (`Metrics::steps`), comparable per step with `fitness/batch`'s candidate-steps.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tautline_control::ControllerKind;
use tautline_tune::robust::monte_carlo;

/// The `cable-20m` RC winner of `fixtures/golden/reproduce-paper.json`.
const RC: [f64; 5] = [
    18.530155413587387,
    13.892182343699655,
    10.353577929973191,
    1.350455085859656,
    0.0,
];
const SAMPLES: u64 = 64;

fn bench(c: &mut Criterion) {
    let sc = tautline_model::fixtures::load_scenario("unknown-delay").expect("unknown-delay");
    let spec = ControllerKind::Rc.spec(&RC).expect("rc gains");
    let seed = sc.tuning.seed;
    let steps: u64 = monte_carlo(&sc, &spec, SAMPLES, seed)
        .expect("samples")
        .iter()
        .map(|r| r.metrics.steps as u64)
        .sum();
    eprintln!("robustness/monte_carlo: {SAMPLES} samples, {steps} sample-steps");
    let mut g = c.benchmark_group("robustness");
    g.warm_up_time(Duration::from_secs(1));
    g.sample_size(10);
    g.throughput(Throughput::Elements(steps));
    g.bench_function("monte_carlo", |b| {
        b.iter(|| monte_carlo(&sc, black_box(&spec), SAMPLES, seed).map(|r| r.len()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
