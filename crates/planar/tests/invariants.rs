//! Property tests: a segment never pushes, whatever its ends do; the hover shape of the lumped
//! cable always reaches the asked altitude with the asked horizontal tension.

use proptest::prelude::*;
use tautline_planar::cable::{CableConsts, segment};
use tautline_planar::catenary::ChainStatics;

fn consts(damping: f64) -> CableConsts {
    CableConsts {
        segments: 1,
        segment_m: 1.0,
        axial_stiffness_n: 1e5,
        axial_damping_n_s: damping,
        node_mass_kg: 0.0125,
        gravity_m_s2: 9.81,
        drag_kg_m: 0.0,
    }
}

proptest! {
    #[test]
    fn a_segment_only_pulls(
        pa in prop::array::uniform2(-3.0f64..3.0),
        pb in prop::array::uniform2(-3.0f64..3.0),
        va in prop::array::uniform2(-50.0f64..50.0),
        vb in prop::array::uniform2(-50.0f64..50.0),
        rest in 0.1f64..3.0,
        rest_rate in -5.0f64..5.0,
        damping in 0.0f64..50.0,
    ) {
        let c = consts(damping);
        let (t, u) = segment(&c, &pa, &pb, &va, &vb, rest, rest_rate);
        prop_assert!(t >= 0.0 && t.is_finite());
        let len = (pb[0] - pa[0]).hypot(pb[1] - pa[1]);
        if len <= rest {
            prop_assert_eq!(t, 0.0);
        }
        if len > 0.0 {
            prop_assert!((u[0].hypot(u[1]) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn the_hover_shape_meets_altitude_and_tension(
        y_end in 2.0f64..40.0,
        extra in 1.05f64..3.0,
        h in 1.0f64..100.0,
        n in 1usize..60,
    ) {
        let length = y_end * extra;
        let s = ChainStatics::at_altitude(y_end, h, n, length, 0.0125 * 9.81, 1e5).unwrap();
        prop_assert!((s.nodes[n][1] - y_end).abs() < 1e-8 * y_end.max(1.0));
        prop_assert!(s.nodes[n][0] > 0.0);
        prop_assert!(s.tensions_n.iter().all(|&t| t >= h));
    }
}
