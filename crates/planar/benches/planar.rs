//! `planar/cable20`: one 10 s closed-loop run of planar-cable (cable-20m, RTDC 5,1,1,200, Table
//! 1's 20 m cable in 20 segments); `planar/cable_segments/N` the same with N segments (cost
//! against the segment count); `planar/cable20_imex` the same as cable20 with one semi-implicit
//! Euler step per 1 ms grid step (docs/math.md ch. 11 s.6); `planar/straight` the planar model
//! with the straight cable.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tautline_control::ControllerKind;
use tautline_planar::{Integrator, Model, PlanarSetup};

#[path = "../tests/common/mod.rs"]
mod common;

fn setup(model: Model, segments: usize) -> PlanarSetup {
    common::cable_20m_on(model, common::tether_with(20.0, |p| p.segments = segments))
}

fn bench(c: &mut Criterion) {
    let spec = ControllerKind::Rtdc
        .spec(&[5.0, 1.0, 1.0, 200.0])
        .expect("gains");
    let mut g = c.benchmark_group("planar");
    let s20 = setup(Model::PlanarCable, 20);
    assert!(
        s20.run(&spec, false)
            .expect("run")
            .metrics
            .diverged_at_s
            .is_none()
    );
    g.bench_function("cable20", |b| b.iter(|| s20.run(black_box(&spec), false)));
    let imex = s20.clone().with_integrator(Integrator::ImexEuler);
    g.bench_function("cable20_imex", |b| {
        b.iter(|| imex.run(black_box(&spec), false))
    });
    for n in [5, 10, 40] {
        let s = setup(Model::PlanarCable, n);
        g.bench_with_input(BenchmarkId::new("cable_segments", n), &n, |b, _| {
            b.iter(|| s.run(black_box(&spec), false))
        });
    }
    let sp = setup(Model::Planar, 20);
    g.bench_function("straight", |b| b.iter(|| sp.run(black_box(&spec), false)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
