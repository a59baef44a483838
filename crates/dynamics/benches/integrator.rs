//! One 10,000-step simulation of a scalar closed loop of the paper's shape: a second-order plant
//! with drag and a delayed input, a filtered-error controller that reads the sliding window.
//! Reported in ns per step: `cargo bench -p tautline-dynamics --bench integrator`.
//!
//! * `dynamics/rk4_delayed_loop_10k`: classic RK4 on every state (the controller declares no
//!   decaying state), Hermite delayed reads, the window as a state: the computation of the plain C
//!   loop in `benches/c_reference/loop.c`, operation for operation.
//! * `dynamics/etdrk4_delayed_loop_10k`: the same loop with the filter state's decay
//!   `gamma + K` integrated exactly (ETDRK4), as the paper's controllers run.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tautline_dynamics::SimSpec;

#[path = "support/paper_loop.rs"]
mod paper_loop;
use paper_loop::{Loop, Rtdc, run_once};

fn run<const EXACT_DECAY: bool>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    plant: &Loop,
    sim: &tautline_dynamics::ContinuousSim,
    ws: &mut tautline_dynamics::Workspace,
) {
    let ctrl = Rtdc::<EXACT_DECAY>::TIMED;
    group.bench_function(name, |b| b.iter(|| run_once(sim, ws, plant, &ctrl)));
}

fn bench(c: &mut Criterion) {
    let h = 1e-3;
    let n = 10_000;
    let plant = Loop::new(h, n);
    let sim = SimSpec::new(h, n as f64 * h, 0.5, 1.0)
        .check_continuous()
        .expect("valid spec");
    let mut ws = sim.workspace();
    let mut group = c.benchmark_group("dynamics");
    group.throughput(Throughput::Elements(n as u64));
    run::<false>(&mut group, "rk4_delayed_loop_10k", &plant, &sim, &mut ws);
    run::<true>(&mut group, "etdrk4_delayed_loop_10k", &plant, &sim, &mut ws);
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
