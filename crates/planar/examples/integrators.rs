//! The integrator comparison of docs/math.md: planar-cable (cable-20m, RTDC 5,1,1,200, 20
//! segments) with RK4 and velocity Verlet at 1, 2 and 4 times the sub-steps of the stability
//! limit, and the semi-implicit (IMEX) Euler and trapezoidal steps at 1, 2, 5, 10 and 20
//! sub-steps per 1 ms grid step (1 and 2 are above the explicit limit), against RK4 at 16 times;
//! wall time of one 10 s run (best of 3), the largest deviations of the UAV's x and of the
//! UAV-end tension, and the fitness.
//!
//! `cargo run --profile bench -p tautline-planar --example integrators`

use std::time::Instant;

use tautline_control::ControllerKind;
use tautline_planar::{Integrator, Model, PlanarRun};

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let base = common::cable_20m_on(Model::PlanarCable, common::tether_at(20.0));
    let spec = ControllerKind::Rtdc
        .spec(&[5.0, 1.0, 1.0, 200.0])
        .expect("gains");
    let reference = base
        .clone()
        .with_substep_factor(16)
        .run(&spec, true)
        .expect("reference");
    let dev = |r: &PlanarRun| {
        r.trace
            .iter()
            .zip(&reference.trace)
            .fold((0.0f64, 0.0f64), |(dx, dt), (a, b)| {
                (
                    dx.max((a.x_m - b.x_m).abs()),
                    dt.max((a.tension_uav_n - b.tension_uav_n).abs()),
                )
            })
    };
    println!(
        "explicit stable sub-step {:.3e} s; reference RK4 x16: fitness {:.6}",
        base.cable_system().stable_step_s(),
        reference.metrics.fitness
    );
    println!("integrator     substeps  run_ms  max_dx_m  max_dT_uav_n  fitness");
    for (integrator, factors) in [
        (Integrator::Rk4, &[1, 2, 4][..]),
        (Integrator::Verlet, &[1, 2, 4][..]),
        (Integrator::ImexEuler, &[1, 2, 5, 10, 20][..]),
        (Integrator::ImexTrapezoid, &[1, 2, 5, 10, 20][..]),
    ] {
        for &factor in factors {
            let s = base
                .clone()
                .with_integrator(integrator)
                .with_substep_factor(factor);
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let t0 = Instant::now();
                let r = s.run(&spec, false).expect("run");
                best = best.min(t0.elapsed().as_secs_f64());
                std::hint::black_box(r);
            }
            let r = s.run(&spec, true).expect("run");
            let (dx, dt) = dev(&r);
            println!(
                "{:<13}  {:>8}  {:>6.1}  {:>8.2e}  {:>12.2e}  {:.6}",
                format!("{integrator:?}"),
                s.substeps(&s.cable_system()),
                best * 1e3,
                dx,
                dt,
                r.metrics.fitness
            );
        }
    }
}
