//! The lumped-mass elastic cable, generic over the dimension `D` (2 here; the last axis is
//! vertical, axis 0 is the wind's): `N` segments between node 0 (the winch, at the origin) and
//! node `N` (the far end: the UAV or a fixed point), interior nodes `1..N` of mass `mu l`.
//!
//! Segment `j` joins nodes `j` and `j + 1`; its rest length is `l = L / N` (segment 0: `l + s`,
//! with `s` the cable the winch has paid out). Its tension is Kelvin-Voigt and cannot push:
//!
//! ```text
//! eps = |p_{j+1} - p_j| / l_j - 1,   T_j = max(0, EA eps + C eps')  if eps > 0,  else 0
//! ```
//!
//! Each interior node carries gravity `-mu l g0` on the vertical axis and the normal drag
//! `(1/2) rho C_LDx d l |v_n| v_n` of the air's velocity relative to it, `v_n` its part normal to
//! the local tangent `p_{i+1} - p_{i-1}` (Table 1's cable diameter and drag coefficient).

#![allow(
    clippy::needless_range_loop,
    reason = "the node arithmetic indexes several same-length arrays over the D axes in lockstep"
)]

/// Gravity and drag constants of the cable nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableConsts {
    /// Segments `N`.
    pub segments: usize,
    /// Rest length of one segment `l = L / N` (m).
    pub segment_m: f64,
    /// `EA` (N).
    pub axial_stiffness_n: f64,
    /// `C` (N s).
    pub axial_damping_n_s: f64,
    /// Interior node mass `mu l` (kg).
    pub node_mass_kg: f64,
    /// Gravity (m/s^2), 0 to switch it off.
    pub gravity_m_s2: f64,
    /// `(1/2) rho C_LDx d l` (kg/m): drag force per squared normal speed on one node; 0: off.
    pub drag_kg_m: f64,
}

/// The tension of one segment (N) from its end positions and velocities and its rest length.
#[inline(always)]
pub fn segment<const D: usize>(
    c: &CableConsts,
    pa: &[f64; D],
    pb: &[f64; D],
    va: &[f64; D],
    vb: &[f64; D],
    rest_m: f64,
    rest_rate_m_s: f64,
) -> (f64, [f64; D]) {
    let mut d = [0.0; D];
    let mut dv = [0.0; D];
    let mut len2 = 0.0;
    let mut rate = 0.0;
    for k in 0..D {
        d[k] = pb[k] - pa[k];
        dv[k] = vb[k] - va[k];
        len2 += d[k] * d[k];
        rate += d[k] * dv[k];
    }
    let len = len2.sqrt();
    let unit = {
        let inv = if len > 0.0 { 1.0 / len } else { 0.0 };
        let mut u = [0.0; D];
        for k in 0..D {
            u[k] = d[k] * inv;
        }
        u
    };
    let eps = len / rest_m - 1.0;
    if eps <= 0.0 || len == 0.0 {
        return (0.0, unit);
    }
    // eps' = len' / l - len l' / l^2 (segment 0's rest length changes with the payout).
    let eps_rate = rate / (len * rest_m) - len * rest_rate_m_s / (rest_m * rest_m);
    let t = (c.axial_stiffness_n * eps + c.axial_damping_n_s * eps_rate).max(0.0);
    (t, unit)
}

/// The elastic energy (J) of a segment: `EA l eps^2 / 2` for `eps > 0`, else 0.
pub fn segment_energy<const D: usize>(
    c: &CableConsts,
    pa: &[f64; D],
    pb: &[f64; D],
    rest_m: f64,
) -> f64 {
    let len = (0..D).map(|k| (pb[k] - pa[k]).powi(2)).sum::<f64>().sqrt();
    let eps = len / rest_m - 1.0;
    if eps > 0.0 {
        0.5 * c.axial_stiffness_n * rest_m * eps * eps
    } else {
        0.0
    }
}

/// The force (N) on interior node `i` besides the segments: gravity and normal drag in the
/// wind `wind` (m/s along axis 0), with tangent from `prev` to `next`.
#[inline(always)]
pub fn node_load<const D: usize>(
    c: &CableConsts,
    prev: &[f64; D],
    next: &[f64; D],
    v: &[f64; D],
    wind_m_s: f64,
) -> [f64; D] {
    let mut f = [0.0; D];
    f[D - 1] = -c.node_mass_kg * c.gravity_m_s2;
    if c.drag_kg_m > 0.0 {
        let mut t = [0.0; D];
        let mut n2 = 0.0;
        for k in 0..D {
            t[k] = next[k] - prev[k];
            n2 += t[k] * t[k];
        }
        let inv = if n2 > 0.0 { 1.0 / n2.sqrt() } else { 0.0 };
        let mut rel = [0.0; D];
        rel[0] = wind_m_s;
        let mut along = 0.0;
        for k in 0..D {
            rel[k] -= v[k];
            t[k] *= inv;
            along += rel[k] * t[k];
        }
        let mut vn = [0.0; D];
        let mut vn2 = 0.0;
        for k in 0..D {
            vn[k] = rel[k] - along * t[k];
            vn2 += vn[k] * vn[k];
        }
        let s = c.drag_kg_m * vn2.sqrt();
        for k in 0..D {
            f[k] += s * vn[k];
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consts() -> CableConsts {
        CableConsts {
            segments: 1,
            segment_m: 1.0,
            axial_stiffness_n: 1e5,
            axial_damping_n_s: 5.0,
            node_mass_kg: 0.0125,
            gravity_m_s2: 9.81,
            drag_kg_m: 0.5 * 1.2245 * 0.8 * 0.003,
        }
    }

    #[test]
    fn a_slack_segment_does_not_push_and_damping_never_makes_it_push() {
        let c = consts();
        let (t, _) = segment(
            &c,
            &[0.0, 0.0],
            &[0.99, 0.0],
            &[0.0; 2],
            &[0.0; 2],
            1.0,
            0.0,
        );
        assert_eq!(t, 0.0);
        // Stretched but closing fast: the damping would push; the tension stops at 0.
        let (t, _) = segment(
            &c,
            &[0.0, 0.0],
            &[1.0001, 0.0],
            &[0.0; 2],
            &[-100.0, 0.0],
            1.0,
            0.0,
        );
        assert_eq!(t, 0.0);
        let (t, u) = segment(
            &c,
            &[0.0, 0.0],
            &[0.0, 1.001],
            &[0.0; 2],
            &[0.0; 2],
            1.0,
            0.0,
        );
        assert!((t - 100.0).abs() < 1e-9 && u == [0.0, 1.0], "{t} {u:?}");
    }

    #[test]
    fn drag_is_normal_to_the_cable_and_grows_with_the_square_of_the_speed() {
        let c = consts();
        // Vertical cable in a 6 m/s wind: the whole wind is normal.
        let f = node_load(&c, &[0.0, 0.0], &[0.0, 2.0], &[0.0; 2], 6.0);
        assert!((f[0] - c.drag_kg_m * 36.0).abs() < 1e-15);
        assert!((f[1] + c.node_mass_kg * 9.81).abs() < 1e-15);
        // A cable along the wind feels none.
        let f = node_load(&c, &[0.0, 0.0], &[2.0, 0.0], &[0.0; 2], 6.0);
        assert!(f[0].abs() < 1e-15);
    }
}
