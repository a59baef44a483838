//! The semi-implicit (IMEX) integrators of the cable: stable at steps above the explicit
//! integrators' limit, and convergent at their orders (1 for the Euler weight, 2 for the
//! trapezoidal weight when the linearisation is exact: no damping, no drag, gravity constant).

mod common;

use tautline_planar::cable::CableConsts;
use tautline_planar::catenary::ChainStatics;
use tautline_planar::system::{CableSystem, FarEnd, Integrator, Scratch, State, WinchEnd, Wind};

const MU: f64 = 0.0125;
const EA: f64 = 1e5;
const G0: f64 = 9.81;

/// A taut 20 m chain of 10 segments fixed at both ends, swinging under gravity.
fn chain(damping: f64, winch: WinchEnd, ea: f64) -> (CableSystem<2>, State<2>) {
    let n = 10;
    let end = [20.05, 0.0];
    let c = ChainStatics::through(end, n, 20.0, MU * G0, ea).unwrap();
    let sys = CableSystem {
        consts: CableConsts {
            segments: n,
            segment_m: 2.0,
            axial_stiffness_n: ea,
            axial_damping_n_s: damping,
            node_mass_kg: MU * 2.0,
            gravity_m_s2: G0,
            drag_kg_m: 0.0,
        },
        winch,
        far: FarEnd::Fixed(end),
        wind: Wind::Calm,
    };
    let mut z = State::zeros(n);
    for i in 0..n {
        z.pos[i] = c.nodes[i + 1];
    }
    for i in 0..n - 1 {
        let s = (i + 1) as f64 / n as f64;
        z.vel[i][1] = 2.0 * (std::f64::consts::PI * s).sin();
        z.vel[i][0] = 0.3 * (2.0 * std::f64::consts::PI * s).sin();
    }
    (sys, z)
}

/// The state after `t_end` with step `dt`, and the largest energy excursion above the start.
fn run(
    sys: &CableSystem<2>,
    z0: &State<2>,
    integrator: Integrator,
    dt: f64,
    t_end: f64,
) -> (State<2>, f64) {
    let mut z = z0.clone();
    let mut sc = Scratch::new(sys.segments());
    // A driven winch holds the start's winch-end tension.
    sys.tensions(0.0, &z, &mut sc);
    let cmd = sc.tension_n[0];
    let e0 = sys.energy(&z);
    let mut rise: f64 = 0.0;
    let steps = (t_end / dt).round() as usize;
    for k in 0..steps {
        sys.step(integrator, k as f64 * dt, dt, &mut z, cmd, &mut sc);
        if !z.is_finite() {
            return (z, f64::INFINITY);
        }
        rise = rise.max(sys.energy(&z) - e0);
    }
    (z, rise)
}

fn distance(a: &State<2>, b: &State<2>) -> f64 {
    a.pos
        .iter()
        .zip(&b.pos)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

#[test]
fn the_semi_implicit_steps_are_stable_above_the_explicit_limit() {
    for winch in [WinchEnd::Locked, WinchEnd::Direct { mass_kg: 0.1 }] {
        let (sys, z0) = chain(5.0, winch, EA);
        let limit = sys.stable_step_s();
        let e0 = sys.energy(&z0);
        // RK4 beyond its limit blows up; the semi-implicit steps at 4 and 10 times it do not.
        let (_, rise) = run(&sys, &z0, Integrator::Rk4, 3.0 * limit, 0.5);
        assert!(rise > 1.0, "RK4 at 3 x its limit stayed bounded: {rise}");
        for integrator in [Integrator::ImexEuler, Integrator::ImexTrapezoid] {
            for f in [4.0, 10.0] {
                let (z, rise) = run(&sys, &z0, integrator, f * limit, 0.5);
                assert!(z.is_finite(), "{integrator:?} at {f} x");
                // With damping on and the winch locked, the Euler weight never lets the energy
                // rise above the start, the trapezoidal (no numerical damping) by < 1e-5 of it
                // (the driven winch does work on the cable: bounded only).
                if winch == WinchEnd::Locked {
                    let allowed = match integrator {
                        Integrator::ImexEuler => 0.0,
                        _ => 1e-5 * e0.abs(),
                    };
                    assert!(
                        rise <= allowed,
                        "{integrator:?} at {f} x: +{rise} J of {e0}"
                    );
                } else {
                    let far = z.pos.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
                    assert!(far < 100.0, "{integrator:?} at {f} x: a node at {far} m");
                }
            }
        }
    }
}

#[test]
fn the_semi_implicit_steps_converge_at_their_orders() {
    // The trapezoidal weight on Table 1's stiff tether: order 2 once `omega h` is small.
    // The Euler weight damps the axial modes at the rate `omega^2 h / 2` (the L-stability that
    // makes it robust), so its order 1 shows only where `omega^2 h t << 1`: a compliant tether
    // (EA = 1e3 N, omega = 283 rad/s) over 50 ms.
    let cases = [
        (
            Integrator::ImexTrapezoid,
            2.0,
            EA,
            0.2,
            [5e-5, 2.5e-5, 1.25e-5],
        ),
        (Integrator::ImexEuler, 1.0, 1e3, 0.05, [2e-5, 1e-5, 5e-6]),
    ];
    for (integrator, order, ea, t_end, steps) in cases {
        for winch in [WinchEnd::Locked, WinchEnd::Direct { mass_kg: 0.1 }] {
            let (sys, z0) = chain(0.0, winch, ea);
            let (reference, _) = run(&sys, &z0, Integrator::Rk4, 2.5e-6, t_end);
            let errs: Vec<f64> = steps
                .iter()
                .map(|&dt| distance(&run(&sys, &z0, integrator, dt, t_end).0, &reference))
                .collect();
            let rates: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            eprintln!("{winch:?} {integrator:?}: errors {errs:?} m, rates {rates:?}");
            for r in rates {
                assert!(
                    (r - order).abs() < 0.25,
                    "{integrator:?}: rate {r} from {errs:?}"
                );
            }
        }
    }
}

#[test]
fn the_closed_loop_runs_on_one_semi_implicit_step_per_grid_step() {
    use tautline_control::ControllerKind;
    use tautline_planar::Model;
    let base = common::cable_20m_on(Model::PlanarCable, common::tether_at(20.0));
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let rk4 = base.run(&spec, false).unwrap();
    let imex = base.clone().with_integrator(Integrator::ImexEuler);
    // One step of 1 ms: 4.3 times the explicit sub-step limit.
    assert_eq!(imex.substeps(&imex.cable_system()), 1);
    assert!(1e-3 > 4.0 * base.cable_system().stable_step_s());
    let r = imex.run(&spec, false).unwrap();
    assert_eq!(
        r.metrics.outcome,
        tautline_control::metrics::RunEnd::Completed
    );
    let rel = (r.metrics.fitness / rk4.metrics.fitness - 1.0).abs();
    assert!(
        rel < 1e-3,
        "fitness {} vs RK4 {}",
        r.metrics.fitness,
        rk4.metrics.fitness
    );
}
