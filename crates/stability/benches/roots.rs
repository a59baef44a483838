//! Time to the rightmost roots of one parameter set (one collocation pass, the default N = 24, Newton refined),
//! so a tuner can afford it as a constraint; and the root count the tuner's constraint calls
//! first (`count/*`).
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tautline_stability::{RootOptions, abscissa_by_count, roots_right_of, spectral_abscissa};

#[path = "../tests/common/worked.rs"]
mod worked;
use worked::{RC, RTDC, worked};

fn bench(c: &mut Criterion) {
    let opts = RootOptions::default();
    let (rtdc, rc) = (worked(RTDC), worked(RC));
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
