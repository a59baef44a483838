//! Time to the rightmost roots of one parameter set (one collocation pass, the default N = 24, Newton refined),
//! so a tuner can afford it as a constraint; and the root count the tuner's constraint calls
//! first (`count/*`).
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tautline_stability::{
    LinearLoop, LoopDelays, LoopGains, RcGains, RootOptions, RtdcGains, abscissa_by_count,
    roots_right_of, spectral_abscissa,
};

fn bench(c: &mut Criterion) {
    let d = LoopDelays {
        tau_s: 0.1,
        tau_max_s: 0.2,
    };
    let opts = RootOptions::default();
    let rtdc = LinearLoop::new(
        LoopGains::Rtdc(RtdcGains {
            alpha: 1.0,
            beta: 0.2,
            gamma: 1.0,
            k: 2.0,
        }),
        d,
        1.0,
    )
    .unwrap();
    let rc = LinearLoop::new(
        LoopGains::Rc(RcGains {
            kp: 1.0,
            ki: 0.2,
            kd: 1.5,
            k1: 1.0,
            k2: 0.05,
        }),
        d,
        1.0,
    )
    .unwrap();
    let mut g = c.benchmark_group("rightmost_roots");
    g.bench_function("rtdc", |b| {
        b.iter(|| spectral_abscissa(black_box(&rtdc), &opts).unwrap())
    });
    g.bench_function("rc", |b| {
        b.iter(|| spectral_abscissa(black_box(&rc), &opts).unwrap())
    });
    g.finish();
    // The tuner's constraint: the count right of the line -0.1 (its decay margin) and, for a
    // violated one, the abscissa measured by bisection on counts.
    let mut g = c.benchmark_group("count");
    g.bench_function("rtdc", |b| {
        b.iter(|| roots_right_of(black_box(&rtdc), -0.1))
    });
    g.bench_function("rc", |b| b.iter(|| roots_right_of(black_box(&rc), -0.1)));
    g.bench_function("abscissa_rtdc", |b| {
        b.iter(|| abscissa_by_count(black_box(&rtdc), -1.1, 1e-4))
    });
    g.bench_function("abscissa_rc", |b| {
        b.iter(|| abscissa_by_count(black_box(&rc), -1.1, 1e-4))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
