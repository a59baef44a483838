//! The cost of the tuner's fitness evaluations in scenario `table2` (10,000 RK4 steps per
//! simulation), reported per step and candidate (`Throughput::Elements` = steps simulated):
//!
//! * `fitness/single`: one RTDC candidate, one full simulation through
//!   [`Evaluator::fitness_of`] (no early stop).
//! * `fitness/batch`: 1000 RTDC candidates through [`TuningObjective::cost_bulk`] with
//!   [`Parallelism::Rayon`], the way the tuner calls it; drawn uniformly in a small box around a
//!   completing gain set (most complete; the element count is the steps actually simulated).
//!
//! * `fitness/batch_avx2`: `batch` with the lanes held to AVX2's 4 f64 per vector
//!   ([`TuningObjective::with_lanes`]), for machines whose best width is AVX2.
//!
//! * `fitness/batch_below`: the same 1000 candidates through [`Objective::cost_bulk_below`], each
//!   against the exact cost of the candidate 500 places on as its limit (a DE-like pairing of
//!   trial and target), so runs stop once their fitness sum passes the limit. The element count is
//!   `batch`'s (the steps of the uncut runs), so the two per-step figures compare directly.
//!
//! * `fitness/lanes_{scalar,avx2,avx512}`: the same 1000 candidates through
//!   [`Evaluator::fitness_batch`] on one thread at each SIMD width this CPU has (the lane kernel
//!   alone: no rayon, no GUUB penalty).
//!
//! `cargo bench -p tautline-tune --bench fitness` (criterion prints time per element = ns per
//! step per candidate).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth, RunEnd};
use tautline_hho::{Objective, Parallelism};
use tautline_tune::TuningObjective;

/// An RTDC gain set `(alpha, beta, gamma, K)` that completes the `table2` horizon (the tuned
/// 46.3, 9.6, 4.6, 467 leaves the error bound early, so it would not time a full run).
const CENTRE: [f64; 4] = [5.0, 1.0, 1.0, 200.0];
/// Relative half-width of the candidate box around [`CENTRE`].
const SPREAD: f64 = 0.1;
/// Candidates in the `batch` bench.
const BATCH: usize = 1000;

/// SplitMix64: a tiny deterministic generator (the bench needs no statistical quality).
struct SplitMix(u64);

impl SplitMix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn bench(c: &mut Criterion) {
    let scenario = tautline_model::fixtures::load_scenario("table2").expect("table2 scenario");
    let ev = Evaluator::new(&scenario, EvalOptions::default()).expect("evaluator");
    let steps = ev.simulation().grid().n_steps();
    let mut ws = ev.workspace();

    let spec = ControllerKind::Rtdc.spec(&CENTRE).expect("rtdc gains");
    assert_eq!(
        ev.metrics(&mut ws, &spec).outcome,
        RunEnd::Completed,
        "{CENTRE:?} must complete the horizon"
    );

    let mut rng = SplitMix(8);
    let mut xs = Vec::with_capacity(BATCH * CENTRE.len());
    for _ in 0..BATCH {
        for p in CENTRE {
            xs.push(p * (1.0 + SPREAD * (2.0 * rng.unit() - 1.0)));
        }
    }
    // Steps actually simulated (a failed run stops at its node t_error = n h).
    let h = ev.simulation().grid().h();
    let (mut completed, mut batch_steps) = (0usize, 0usize);
    for x in xs.chunks_exact(CENTRE.len()) {
        let s = ControllerKind::Rtdc.spec(x).expect("candidate gains");
        let m = ev.metrics(&mut ws, &s);
        match (m.outcome, m.t_error_s) {
            (RunEnd::Completed, _) => {
                completed += 1;
                batch_steps += steps;
            }
            (_, Some(t)) => batch_steps += (t / h).round() as usize,
            (_, None) => {}
        }
    }
    eprintln!("fitness/batch: {completed} of {BATCH} candidates complete, {batch_steps} steps");
    let objective =
        TuningObjective::new(&ev, ControllerKind::Rtdc, 0.0, None).expect("tuning objective");
    let mut out = vec![0.0; BATCH];

    let mut g = c.benchmark_group("fitness");
    g.warm_up_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements(steps as u64));
    g.bench_function("single", |b| {
        b.iter(|| ev.fitness_of(&mut ws, black_box(&spec)))
    });
    g.throughput(Throughput::Elements(batch_steps as u64));
    g.sample_size(10);
    g.bench_function("batch", |b| {
        b.iter(|| {
            objective.cost_bulk(black_box(&xs), &mut out, Parallelism::Rayon);
            black_box(out[0])
        })
    });
    if LaneWidth::Avx2.lanes().is_ok() {
        let avx2 = TuningObjective::new(&ev, ControllerKind::Rtdc, 0.0, None)
            .and_then(|o| o.with_lanes(LaneWidth::Avx2))
            .expect("tuning objective on AVX2 lanes");
        g.bench_function("batch_avx2", |b| {
            b.iter(|| {
                avx2.cost_bulk(black_box(&xs), &mut out, Parallelism::Rayon);
                black_box(out[0])
            })
        });
    } else {
        eprintln!("fitness/batch_avx2: AVX2 not available on this CPU");
    }
    let mut exact = vec![0.0; BATCH];
    objective.cost_bulk(&xs, &mut exact, Parallelism::Rayon);
    let limits: Vec<f64> = (0..BATCH).map(|j| exact[(j + BATCH / 2) % BATCH]).collect();
    g.bench_function("batch_below", |b| {
        b.iter(|| {
            objective.cost_bulk_below(black_box(&xs), &limits, &mut out, Parallelism::Rayon);
            black_box(out[0])
        })
    });
    let specs: Vec<_> = xs
        .chunks_exact(CENTRE.len())
        .map(|x| ControllerKind::Rtdc.spec(x).expect("candidate gains"))
        .collect();
    for (name, width) in [
        ("lanes_scalar", LaneWidth::Scalar),
        ("lanes_avx2", LaneWidth::Avx2),
        ("lanes_avx512", LaneWidth::Avx512),
    ] {
        if width.lanes().is_err() {
            eprintln!("fitness/{name}: not available on this CPU");
            continue;
        }
        g.bench_function(name, |b| {
            b.iter(|| {
                ev.fitness_batch(&mut ws, black_box(&specs), &mut out, width)
                    .expect("batch");
                black_box(out[0])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
