//! Known answers of the lumped-mass cable: the elastic catenary (Irvine) and its convergence
//! rate, energy conservation at the integrator's order, axial and transverse wave travel times.

use tautline_planar::cable::CableConsts;
use tautline_planar::catenary::{ChainStatics, ElasticCatenary};
use tautline_planar::system::{CableSystem, FarEnd, Integrator, Scratch, State, WinchEnd, Wind};

const MU: f64 = 0.0125;
const EA: f64 = 1e5;
const G0: f64 = 9.81;

fn consts(n: usize, length: f64, gravity: f64, damping: f64) -> CableConsts {
    let l = length / n as f64;
    CableConsts {
        segments: n,
        segment_m: l,
        axial_stiffness_n: EA,
        axial_damping_n_s: damping,
        node_mass_kg: MU * l,
        gravity_m_s2: gravity,
        drag_kg_m: 0.0,
    }
}

fn state_from(nodes: &[[f64; 2]]) -> State<2> {
    let mut z = State::zeros(nodes.len() - 1);
    for (i, p) in nodes[1..].iter().enumerate() {
        z.pos[i] = *p;
    }
    z
}

/// Largest distance (m) of the chain's nodes from the catenary at the same arc length.
fn shape_error(n: usize, end: [f64; 2], length: f64) -> f64 {
    let cat = ElasticCatenary::through(end, length, MU * G0, EA).unwrap();
    let chain = ChainStatics::through(end, n, length, MU * G0, EA).unwrap();
    chain
        .nodes
        .iter()
        .enumerate()
        .map(|(j, p)| {
            let q = cat.point(j as f64 * length / n as f64);
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_static_shape_converges_to_the_elastic_catenary_at_second_order() {
    // Table 1's cable between the winch and a hover point with some sag (chord 19.6 m of 20 m).
    let end = [15.5, 12.0];
    let errs: Vec<f64> = [5, 10, 20, 40, 80]
        .iter()
        .map(|&n| shape_error(n, end, 20.0))
        .collect();
    eprintln!("max node distance from Irvine's catenary, N = 5..80: {errs:?}");
    // The rate derived in docs/math.md: each segment's direction is the catenary's tangent at a
    // point within O(l) of its midpoint, a midpoint rule: O(l^2) = O(1/N^2).
    for w in errs.windows(2) {
        let rate = (w[0] / w[1]).log2();
        assert!((1.8..2.2).contains(&rate), "rate {rate} from {errs:?}");
    }
    assert!(errs[2] < 1e-2, "20 segments: {}", errs[2]);
}

#[test]
fn the_end_forces_converge_at_second_order_the_last_segments_tension_at_first() {
    // The same hover-like chord: the chain's end forces against Irvine's tension at s = 0 and L.
    let (end, length) = ([15.5, 12.0], 20.0);
    let cat = ElasticCatenary::through(end, length, MU * G0, EA).unwrap();
    let (t0, tl) = (cat.tension_n(0.0), cat.tension_n(length));
    let ns = [10, 20, 40, 80];
    let errs: Vec<[f64; 3]> = ns
        .iter()
        .map(|&n| {
            let chain = ChainStatics::through(end, n, length, MU * G0, EA).unwrap();
            [
                (chain.far_end_force_n() - tl).abs() / tl,
                (chain.near_end_force_n() - t0).abs() / t0,
                (chain.tensions_n[n - 1] - tl).abs() / tl,
            ]
        })
        .collect();
    eprintln!("relative errors [far end force, near end force, last segment tension]: {errs:?}");
    for w in errs.windows(2) {
        let rate = |k: usize| (w[0][k] / w[1][k]).log2();
        for (k, what) in [(0, "far end force"), (1, "near end force")] {
            assert!(
                (1.8..2.2).contains(&rate(k)),
                "{what}: rate {} from {errs:?}",
                rate(k)
            );
        }
        assert!(
            (0.9..1.1).contains(&rate(2)),
            "last segment: rate {} from {errs:?}",
            rate(2)
        );
    }
    // At 20 segments the end force is over ten times closer than the last segment's tension.
    assert!(
        errs[1][0] < 1e-3 && 10.0 * errs[1][0] < errs[1][2],
        "{errs:?}"
    );
}

#[test]
fn the_static_shape_is_at_rest_in_the_dynamic_model() {
    let end = [15.5, 12.0];
    let n = 20;
    let chain = ChainStatics::through(end, n, 20.0, MU * G0, EA).unwrap();
    let sys = CableSystem {
        consts: consts(n, 20.0, G0, 5.0),
        winch: WinchEnd::Locked,
        far: FarEnd::Fixed(end),
        wind: Wind::Calm,
    };
    let z = state_from(&chain.nodes);
    let mut sc = Scratch::new(n);
    let mut out = State::zeros(n);
    sys.rhs(0.0, &z, 0.0, &mut sc, &mut out);
    let worst = out
        .vel
        .iter()
        .flatten()
        .map(|a| a.abs())
        .fold(0.0, f64::max);
    // Node weight over node mass is 9.81 m/s^2: the balance holds to rounding.
    assert!(worst < 1e-8, "largest acceleration {worst:e} m/s^2");
    for (a, b) in sc.tension_n.iter().zip(&chain.tensions_n) {
        assert!((a - b).abs() < 1e-9 * b, "{a} vs {b}");
    }
}

/// A taut chain fixed at both ends, swinging under gravity (drag and damping off): the largest
/// energy error over `t_end` with step `dt`.
fn energy_drift(integrator: Integrator, dt: f64, t_end: f64) -> f64 {
    let n = 10;
    let end = [20.05, 0.0];
    let chain = ChainStatics::through(end, n, 20.0, MU * G0, EA).unwrap();
    let sys = CableSystem {
        consts: consts(n, 20.0, G0, 0.0),
        winch: WinchEnd::Locked,
        far: FarEnd::Fixed(end),
        wind: Wind::Calm,
    };
    let mut z = state_from(&chain.nodes);
    for i in 0..n - 1 {
        let s = (i + 1) as f64 / n as f64;
        z.vel[i][1] = 2.0 * (std::f64::consts::PI * s).sin();
        z.vel[i][0] = 0.3 * (2.0 * std::f64::consts::PI * s).sin();
    }
    let mut sc = Scratch::new(n);
    let e0 = sys.energy(&z);
    let steps = (t_end / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        sys.step(integrator, k as f64 * dt, dt, &mut z, 0.0, &mut sc);
        assert!(
            sc.tension_n.iter().all(|&t| t > 0.0),
            "the chain went slack"
        );
        worst = worst.max((sys.energy(&z) - e0).abs());
    }
    worst
}

#[test]
fn energy_is_conserved_to_the_integrators_order() {
    let base = CableSystem {
        consts: consts(10, 20.0, G0, 0.0),
        winch: WinchEnd::Locked,
        far: FarEnd::Fixed([20.05, 0.0]),
        wind: Wind::Calm,
    }
    .stable_step_s();
    // RK4 (order 4): on an oscillatory mode |R(i w h)| = 1 - (w h)^6 / 144 + ..., so the energy
    // error per step is O(h^6) and O(h^5) over a fixed time (its phase error is the O(h^4)).
    // Velocity Verlet (order 2, symplectic): the energy error stays bounded at O(h^2).
    for (integrator, order) in [(Integrator::Rk4, 5.0), (Integrator::Verlet, 2.0)] {
        let errs: Vec<f64> = [0.8, 0.4, 0.2]
            .iter()
            .map(|f| energy_drift(integrator, f * base, 0.2))
            .collect();
        eprintln!(
            "{integrator:?}: energy error at dt = 0.8, 0.4, 0.2 x stable step {base:e} s: {errs:?}"
        );
        for w in errs.windows(2) {
            let rate = (w[0] / w[1]).log2();
            assert!(
                (order - 0.4..order + 0.4).contains(&rate),
                "{integrator:?}: observed order {rate} from {errs:?}"
            );
        }
    }
}

#[test]
fn the_axial_wave_takes_l_sqrt_mu_over_ea() {
    let (n, length, t0, step) = (200, 20.0, 100.0, 10.0);
    let sys = CableSystem {
        consts: consts(n, length, 0.0, 0.0),
        winch: WinchEnd::Direct { mass_kg: 0.0 },
        far: FarEnd::Fixed([length * (1.0 + t0 / EA), 0.0]),
        wind: Wind::Calm,
    };
    let mut z = State::zeros(n);
    for i in 0..n {
        z.pos[i] = [(i + 1) as f64 * length / n as f64 * (1.0 + t0 / EA), 0.0];
    }
    let mut sc = Scratch::new(n);
    let dt = 0.5 * sys.stable_step_s();
    let expected = length * (MU / EA).sqrt();
    let mut t = 0.0;
    let mut arrival = None;
    while t < 2.0 * expected {
        sys.step(Integrator::Rk4, t, dt, &mut z, t0 + step, &mut sc);
        t += dt;
        sys.tensions(t, &z, &mut sc);
        // At the fixed end the wave reflects and doubles: half the doubled jump marks the front.
        if sc.tension_n[n - 1] >= t0 + step {
            arrival = Some(t);
            break;
        }
    }
    let arrival = arrival.expect("the wave arrived");
    eprintln!("axial: arrival {arrival:e} s, l sqrt(mu/EA) = {expected:e} s");
    assert!(
        (arrival / expected - 1.0).abs() < 0.02,
        "{arrival} vs {expected}"
    );
}

#[test]
fn the_transverse_wave_takes_l_sqrt_mu_over_t() {
    let (n, length, t0) = (200, 20.0, 10.0);
    let stretch = 1.0 + t0 / EA;
    let sys = CableSystem {
        consts: consts(n, length, 0.0, 0.0),
        winch: WinchEnd::Locked,
        far: FarEnd::Fixed([length * stretch, 0.0]),
        wind: Wind::Calm,
    };
    // A right-going pulse y = A exp(-((x - x0)/sigma)^2), y_t = -c y_x.
    let c = (t0 / (MU / stretch)).sqrt();
    let (a, sigma, x0) = (0.01, 1.0, 5.0);
    let mut z = State::zeros(n);
    for i in 0..n {
        let x = (i + 1) as f64 * length / n as f64 * stretch;
        let y = a * (-((x - x0) / sigma).powi(2)).exp();
        let dy = -2.0 * (x - x0) / (sigma * sigma) * y;
        z.pos[i] = [x, y];
        z.vel[i] = [0.0, -c * dy];
    }
    z.pos[n - 1] = [length * stretch, 0.0];
    z.vel[n - 1] = [0.0, 0.0];
    let probe = 3 * n / 4 - 1; // node at x = 15 m
    let probe_x = z.pos[probe][0];
    let mut sc = Scratch::new(n);
    let dt = 0.9 * sys.stable_step_s();
    let expected = (probe_x - x0) * (MU / (stretch * t0)).sqrt();
    let (mut t, mut best, mut t_best) = (0.0, 0.0, 0.0);
    while t < 1.5 * expected {
        sys.step(Integrator::Rk4, t, dt, &mut z, 0.0, &mut sc);
        t += dt;
        if z.pos[probe][1] > best {
            best = z.pos[probe][1];
            t_best = t;
        }
    }
    eprintln!(
        "transverse: peak at {t_best:e} s (amplitude {best:e} m), l sqrt(mu/T) = {expected:e} s"
    );
    assert!(
        (t_best / expected - 1.0).abs() < 0.02,
        "{t_best} vs {expected}"
    );
    assert!(best > 0.8 * a, "the pulse kept its shape: {best}");
}
