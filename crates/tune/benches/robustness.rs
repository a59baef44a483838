//! `robustness/monte_carlo`: 64 samples of `unknown-delay` (delay, mass, drag, coupling, phases
//! and a Dryden gust drawn per sample) with the `cable-20m` RC winner, through
//! `tune::robust::monte_carlo` on the rayon pool. Throughput is in simulated sample-steps
//! (`Metrics::steps`), comparable per step with `fitness/batch`'s candidate-steps.
//!
//! `robustness/metrics_lanes`: the same 64 realisations (built once) simulated with every metric
//! through `tautline_control::metrics_of_samples` on one thread; throughput in grid steps, to
//! compare with `fitness/lanes_avx512` (the tuner's kernel alone, one thread).
//!
//! `robustness/oracle`: the oracle bound alone (`tautline_control::oracles`, in chunks of 8 as
//! the Monte Carlo's chunks run it) on the same 64 realisations, built once; throughput in grid
//! steps of the horizon.
//!
//! `robustness/robust_batch` and `robustness/nominal_batch`: one bulk evaluation (2 threads'
//! rayon pool, lanes) of the same 256 RC candidates around that winner, over the first 32
//! realisations of `unknown-delay` (`RobustObjective`, `mean`, no constraint so every pair is
//! simulated to its end or failure) and on the nominal scenario (`TuningObjective`); throughput in
//! candidate-sample steps and candidate-steps, so the two rates compare per step.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth};
use tautline_hho::{Objective, Parallelism};
use tautline_tune::TuningObjective;
use tautline_tune::robust::monte_carlo;
use tautline_tune::robust_tuning::{Aggregate, RobustObjective, sample_evaluators};

/// The `cable-20m` RC winner of `fixtures/golden/reproduce-paper.json`.
const RC: [f64; 5] = [
    18.530155413587387,
    13.892182343699655,
    10.353577929973191,
    1.350455085859656,
    0.0,
];
const SAMPLES: u64 = 64;
/// Realisations of the robust objective (M = 32, the robust tuning setting the speed target names).
const M: usize = 32;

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

    // The oracle alone on the same realisations (built once, outside the timing), in grid steps
    // (the horizon's, whatever the paths stop at), so its rate compares with the Monte Carlo's.
    let evs = sample_evaluators(&sc, SAMPLES as usize, seed).expect("samples");
    let grid: u64 = evs.iter().map(|e| e.scenario().n_steps() as u64).sum();
    let mut g = c.benchmark_group("robustness");
    g.warm_up_time(Duration::from_secs(1));
    g.sample_size(20);
    g.throughput(Throughput::Elements(grid));
    // The realisations' simulations alone, in lanes, on one thread (built once): the kernel's
    // per-step cost with every metric, comparable with `fitness/lanes_avx512`.
    g.bench_function("metrics_lanes", |b| {
        b.iter(|| {
            tautline_control::metrics_of_samples(&evs, black_box(&spec), LaneWidth::Auto)
                .map(|(m, _)| m.len())
        })
    });
    g.bench_function("oracle", |b| {
        b.iter(|| {
            use rayon::prelude::*;
            // As the Monte Carlo runs it: realisations side by side in lanes, in chunks.
            evs.par_chunks(8)
                .map(|c| tautline_control::oracles(black_box(c)).len())
                .sum::<usize>()
        })
    });
    g.finish();
}

/// 256 candidates within a factor 2 of the RC winner (a fixed LCG, so every run has the same).
fn candidates() -> Vec<f64> {
    let mut state = 7u64;
    let mut xs = Vec::new();
    for _ in 0..256 {
        for &g in &RC {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let r = (state >> 11) as f64 / (1u64 << 53) as f64;
            xs.push(g * 2f64.powf(2.0 * r - 1.0));
        }
    }
    xs
}

fn batches(c: &mut Criterion) {
    let sc = tautline_model::fixtures::load_scenario("unknown-delay").expect("unknown-delay");
    let nominal = Evaluator::new(&sc.nominal(), EvalOptions::default()).expect("evaluator");
    let samples = sample_evaluators(&sc, M, sc.tuning.seed).expect("samples");
    let xs = candidates();
    let specs: Vec<_> = xs
        .chunks_exact(5)
        .map(|x| ControllerKind::Rc.spec(x).expect("rc gains"))
        .collect();
    let steps_on = |ev: &Evaluator| -> u64 {
        let mut ws = ev.workspace();
        specs
            .iter()
            .map(|s| ev.metrics(&mut ws, s).steps as u64)
            .sum()
    };
    let robust_steps: u64 = samples.iter().map(steps_on).sum();
    let nominal_steps = steps_on(&nominal);
    eprintln!(
        "robustness/robust_batch: {robust_steps} candidate-sample steps; nominal_batch: {nominal_steps} candidate-steps"
    );
    let robust = RobustObjective::new(
        &nominal,
        &samples,
        ControllerKind::Rc,
        Aggregate::Mean,
        None,
    )
    .expect("objective");
    let nom = TuningObjective::new(&nominal, ControllerKind::Rc, 0.0, None).expect("objective");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let mut out = vec![0.0; specs.len()];
    let mut g = c.benchmark_group("robustness");
    g.warm_up_time(Duration::from_secs(1));
    g.sample_size(10);
    g.throughput(Throughput::Elements(robust_steps));
    g.bench_function("robust_batch", |b| {
        b.iter(|| pool.install(|| robust.cost_bulk(black_box(&xs), &mut out, Parallelism::Rayon)))
    });
    g.throughput(Throughput::Elements(nominal_steps));
    g.bench_function("nominal_batch", |b| {
        b.iter(|| pool.install(|| nom.cost_bulk(black_box(&xs), &mut out, Parallelism::Rayon)))
    });
    g.finish();
}

criterion_group!(benches, bench, batches);
criterion_main!(benches);
