//! The variable-length cable at the winch: nodes wound on and paid out conserve the books (mass
//! and momentum through the drum and the mount), keep the unstretched airborne length and the
//! untouched segments' tensions continuous, and let a closed-loop run reel in past a segment.

mod common;

use tautline_control::ControllerKind;
use tautline_planar::cable::CableConsts;
use tautline_planar::catenary::ChainStatics;
use tautline_planar::run::MeshLimit;
use tautline_planar::system::{
    CableSystem, FarEnd, Integrator, MeshBooks, MeshChange, Scratch, State, WinchEnd, Wind,
};
use tautline_planar::{Model, PlanarSetup};

const MU: f64 = 0.0125;

/// A 10 m, 10-segment cable hanging from the winch to a fixed point 5.8 m away (its static
/// shape), in still air with gravity, driven directly by the winch force.
fn reel_system() -> (CableSystem<2>, State<2>) {
    let n = 10;
    let l = 1.0;
    let ea = 1e5;
    let end = [5.0, 3.0];
    let sys = CableSystem {
        consts: CableConsts {
            segments: n,
            segment_m: l,
            axial_stiffness_n: ea,
            axial_damping_n_s: 5.0,
            node_mass_kg: MU * l,
            gravity_m_s2: 9.81,
            drag_kg_m: 0.0,
        },
        winch: WinchEnd::Direct { mass_kg: 0.1 },
        far: FarEnd::Fixed(end),
        wind: Wind::Calm,
    };
    let chain = ChainStatics::through(end, n, n as f64 * l, MU * 9.81, ea).unwrap();
    let mut z = State::with_capacity(n, 2 * n);
    for i in 0..n {
        z.pos[i] = chain.nodes[i + 1];
    }
    (sys, z)
}

/// `cable-20m` on the planar-cable model with a cable of `length_m`.
fn cable_20m_at(length_m: f64) -> PlanarSetup {
    common::cable_20m_on(Model::PlanarCable, common::tether_at(length_m))
}

/// Tension of every segment at `z`.
fn tensions(sys: &CableSystem<2>, z: &State<2>, sc: &mut Scratch<2>) -> Vec<f64> {
    sys.tensions(0.0, z, sc);
    sc.tension_n.clone()
}

#[test]
fn winding_a_node_on_and_paying_it_out_keep_the_books_and_the_lengths() {
    let (mut sys, mut z) = reel_system();
    let n0 = sys.segments();
    let mut sc = Scratch::with_capacity(n0, 2 * n0);
    let mut books = MeshBooks::default();
    let dt = 0.5 * sys.stable_step_s();
    let mass0 = sys.airborne_mass_kg();
    let mut events = Vec::new();
    // Reel in (winch force 60 N against a few N of tension), then pay out (force 0).
    for k in 0..200_000 {
        let reel_in = k < 60_000;
        let cmd = if reel_in { 60.0 } else { 0.0 };
        sys.step(Integrator::Rk4, k as f64 * dt, dt, &mut z, cmd, &mut sc);
        let before = (
            sys.airborne_momentum(&z),
            sys.segments() as f64 * sys.consts.segment_m + z.payout_m,
            tensions(&sys, &z, &mut sc),
            books.mount_momentum,
            z.pos[0][0].hypot(z.pos[0][1]),
        );
        let change = sys.remesh(&mut z, &mut sc, 2 * n0, &mut books);
        if change == MeshChange::None {
            continue;
        }
        events.push(change);
        let n = sys.segments();
        // Mass: airborne plus wound, to rounding.
        let mass = sys.airborne_mass_kg() + books.wound_mass_kg;
        assert!(
            (mass - mass0).abs() < 1e-14,
            "{change:?}: {mass} vs {mass0}"
        );
        // Momentum: airborne plus what the mount took, to rounding.
        let p = sys.airborne_momentum(&z);
        for (k, pk) in p.iter().enumerate() {
            let now = pk + books.mount_momentum[k];
            let was = before.0[k] + before.3[k];
            assert!(
                (now - was).abs() < 1e-14,
                "{change:?}: momentum {now} vs {was}"
            );
        }
        // The unstretched airborne length N l + s does not jump.
        let length = n as f64 * sys.consts.segment_m + z.payout_m;
        assert!(
            (length - before.1).abs() < 1e-12,
            "{change:?}: {length} vs {}",
            before.1
        );
        // Segments beyond the winch's two are untouched: same tensions.
        let after = tensions(&sys, &z, &mut sc);
        match change {
            MeshChange::Removed => {
                assert_eq!(after[1..], before.2[2..], "removal");
            }
            MeshChange::Inserted => {
                assert_eq!(after[2..], before.2[1..], "insertion");
                // Same strain on both halves of the split segment (so the same elastic
                // tension; the Kelvin-Voigt part differs by O(C eps s' / l), eps ~ 1e-4).
                let l = sys.consts.segment_m;
                let len0 = z.pos[0][0].hypot(z.pos[0][1]);
                let len1 = (z.pos[1][0] - z.pos[0][0]).hypot(z.pos[1][1] - z.pos[0][1]);
                let eps_was = before.4 / (l + z.payout_m + l) - 1.0;
                assert!((len0 / (l + z.payout_m) - 1.0 - eps_was).abs() < 1e-12);
                assert!((len1 / l - 1.0 - eps_was).abs() < 1e-12);
                // The damping parts differ by C s' eps (1 - a) / (a l_0) and C s' eps / l_0
                // (a = (l_0 - l) / l_0 the split point): both below C |s' eps| / (l_0 - l).
                let bound = sys.consts.axial_damping_n_s * (z.payout_rate_m_s * eps_was).abs()
                    / (l + z.payout_m);
                for t in &after[..2] {
                    let d = (t - before.2[0]).abs();
                    assert!(
                        d <= bound * (1.0 + 1e-6) + 1e-9,
                        "{t} vs {}: {d} > {bound}",
                        before.2[0]
                    );
                }
            }
            _ => panic!("unexpected {change:?}"),
        }
        assert!(z.is_finite());
        if events.len() >= 6 {
            break;
        }
    }
    assert!(events.contains(&MeshChange::Removed), "{events:?}");
    assert!(events.contains(&MeshChange::Inserted), "{events:?}");
    assert_eq!(
        books.removed as i64 - books.inserted as i64,
        n0 as i64 - sys.segments() as i64
    );
}

#[test]
fn a_closed_loop_run_that_reels_in_past_a_segment_completes() {
    // 50 m, RTDC 5,1,1,200: on a fixed mesh (`with_remesh(false)`) this run ends as diverged at
    // the winch segment's margin.
    let setup = cable_20m_at(50.0);
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let r = setup.run(&spec, false).unwrap();
    assert_eq!(
        r.metrics.outcome,
        tautline_control::metrics::RunEnd::Completed
    );
    let m = r.mesh;
    assert_eq!(m.segments_start, 20);
    assert!(m.segments_min < 20, "{m:?}");
    assert!(m.segments_max <= setup.max_segments(), "{m:?}");
    assert_eq!(m.limit, None);
    assert_eq!(
        m.segments_end as i64,
        20 + m.nodes_inserted as i64 - m.nodes_removed as i64
    );
    let fixed = setup.clone().with_remesh(false).run(&spec, false).unwrap();
    assert_eq!(
        fixed.metrics.outcome,
        tautline_control::metrics::RunEnd::Diverged
    );
    assert_eq!(fixed.mesh.nodes_removed + fixed.mesh.nodes_inserted, 0);
}

#[test]
fn the_mesh_limits_are_outcomes_not_crashes() {
    // One segment reeled in below the window: the whole cable is on the drum.
    let (mut sys, _) = reel_system();
    sys.consts.segments = 1;
    let mut z = State::with_capacity(1, 2);
    z.pos[0] = [0.3, 0.0];
    z.payout_m = -0.7;
    let mut sc = Scratch::with_capacity(1, 2);
    let mut books = MeshBooks::default();
    assert_eq!(
        sys.remesh(&mut z, &mut sc, 2, &mut books),
        MeshChange::ReeledIn
    );
    // At the cap, a pay-out beyond the window is refused.
    let (mut sys, mut z) = reel_system();
    z.payout_m = 0.9;
    let mut sc = Scratch::with_capacity(10, 10);
    assert_eq!(
        sys.remesh(&mut z, &mut sc, 10, &mut books),
        MeshChange::PaidOut
    );
    assert_eq!(
        sys.remesh(&mut z, &mut sc, 11, &mut books),
        MeshChange::Inserted
    );
    assert_eq!(sys.segments(), 11);
    assert_eq!(books.inserted, 1);
    // The run's report names the limit.
    assert_eq!(
        serde_json::to_string(&MeshLimit::ReeledIn).unwrap(),
        "\"reeled-in\""
    );
}

#[test]
fn a_start_outside_the_winch_window_moves_into_it_by_whole_segments() {
    // `cable-20m` starts the UAV 1 m downwind of its hover point: at 20 m the hover's tension
    // needs 0.81 m more cable, which in one winch segment would rest at 1.81 segments, above
    // the re-mesh window's 1.75. The start is the same airborne cable as 21 segments.
    let setup = cable_20m_at(20.0);
    let l = 1.0;
    let mut sys = setup.cable_system();
    let z = setup.initial_cable_state(&mut sys).unwrap();
    assert_eq!(sys.segments(), 21);
    let rest = (l + z.payout_m) / l;
    let window = CableSystem::<2>::REMOVE_BELOW..=CableSystem::<2>::INSERT_ABOVE;
    assert!(window.contains(&rest), "winch segment at {rest} segments");
    // Without re-meshing the start keeps its 20 segments and the long winch segment.
    let fixed = setup.clone().with_remesh(false);
    let mut sys20 = fixed.cable_system();
    let z20 = fixed.initial_cable_state(&mut sys20).unwrap();
    assert_eq!(sys20.segments(), 20);
    let rest20 = (l + z20.payout_m) / l;
    assert!((1.79..1.83).contains(&rest20), "{rest20}");
    // The same airborne cable within 1 mm (the payout's statics differ by the moved node's
    // weight), and the same UAV position.
    let airborne = |n: usize, s: f64| n as f64 * l + s;
    assert!((airborne(21, z.payout_m) - airborne(20, z20.payout_m)).abs() < 1e-3);
    for k in 0..2 {
        assert!(
            (z.pos[20][k] - z20.pos[19][k]).abs() < 1e-9,
            "UAV at {:?}",
            z.pos[20]
        );
    }
    // The run starts with 21 segments and completes.
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let r = setup.run(&spec, false).unwrap();
    assert_eq!(r.mesh.segments_start, 21);
    assert_eq!(
        r.metrics.outcome,
        tautline_control::metrics::RunEnd::Completed
    );
}
