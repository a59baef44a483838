//! Static shapes: the elastic catenary in closed form (Irvine, *Cable Structures*, MIT Press
//! 1981, s.2.2, eqs. (2.24)-(2.25)) and the exact equilibrium of the lumped-mass cable of
//! [`crate::cable`] with the same end points, which the tests compare as the segment count grows.
//!
//! Coordinates: the lower end at the origin, `x` horizontal, `y` up; `s` the unstretched
//! (Lagrangian) arc length from the origin, `L0` the unstretched length, `w = mu g0` the weight per
//! unstretched length, `H > 0` the (constant) horizontal tension and `V0` the vertical tension
//! component at `s = 0` (positive: the cable leaves the origin upwards). The tension at `s` is
//! `(H, V0 + w s)`.

use crate::error::PlanarError;

/// An elastic catenary: its parameters and the closed form of its shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticCatenary {
    /// Unstretched length `L0` (m).
    pub length_m: f64,
    /// Weight per unstretched length `w` (N/m).
    pub weight_n_m: f64,
    /// Axial stiffness `EA` (N).
    pub axial_stiffness_n: f64,
    /// Horizontal tension `H` (N).
    pub horizontal_n: f64,
    /// Vertical tension at the origin `V0` (N).
    pub vertical0_n: f64,
}

impl ElasticCatenary {
    /// The point at unstretched arc length `s` (Irvine (2.24)-(2.25)):
    ///
    /// ```text
    /// x(s) = H s / EA + (H / w) [asinh((V0 + w s) / H) - asinh(V0 / H)]
    /// y(s) = (V0 s + w s^2 / 2) / EA + (H / w) [sqrt(1 + ((V0 + w s) / H)^2) - sqrt(1 + (V0 / H)^2)]
    /// ```
    pub fn point(&self, s: f64) -> [f64; 2] {
        let (h, v0, w, ea) = (
            self.horizontal_n,
            self.vertical0_n,
            self.weight_n_m,
            self.axial_stiffness_n,
        );
        let a0 = v0 / h;
        let a = (v0 + w * s) / h;
        let x = h * s / ea + (h / w) * (a.asinh() - a0.asinh());
        let y = (v0 * s + 0.5 * w * s * s) / ea
            + (h / w) * ((1.0 + a * a).sqrt() - (1.0 + a0 * a0).sqrt());
        [x, y]
    }

    /// The tension magnitude (N) at `s`.
    pub fn tension_n(&self, s: f64) -> f64 {
        self.horizontal_n
            .hypot(self.vertical0_n + self.weight_n_m * s)
    }

    /// The catenary from the origin to `end = (X, Y)` (X > 0) with unstretched length `L0`:
    /// solves `point(L0) = end` for `(H, V0)` by Newton's method on `(ln H, V0)`.
    pub fn through(
        end: [f64; 2],
        length_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
    ) -> Result<Self, PlanarError> {
        let make = |lnh: f64, v0: f64| Self {
            length_m,
            weight_n_m,
            axial_stiffness_n,
            horizontal_n: lnh.exp(),
            vertical0_n: v0,
        };
        let f = |lnh: f64, v0: f64| {
            let p = make(lnh, v0).point(length_m);
            [p[0] - end[0], p[1] - end[1]]
        };
        solve2(
            f,
            initial_guess(end, length_m, weight_n_m, axial_stiffness_n),
        )
        .map(|(a, b)| make(a, b))
    }
}

/// The exact static equilibrium of a lumped-mass cable of `segments` equal segments (rest length
/// `l = L0 / N`), interior nodes of weight `w l`, fixed ends at the origin and `end`, no drag:
/// segment `j` carries the force `(H, V0 + j w l)` (balance at every interior node), and its
/// stretched vector is `l (1 + T_j / EA) (H, V_j) / T_j`.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainStatics {
    /// Node positions `0..=N` (m).
    pub nodes: Vec<[f64; 2]>,
    /// Segment tensions `0..N` (N).
    pub tensions_n: Vec<f64>,
    /// Horizontal tension `H` (N).
    pub horizontal_n: f64,
    /// Vertical force in segment 0, `V0` (N).
    pub vertical0_n: f64,
    /// Weight of an interior node, `w l` (N).
    pub node_weight_n: f64,
}

/// The end point of a chain with force `(H, V0)` in segment 0 (rest length `l + extra0`).
fn chain_end(n: usize, l: f64, extra0: f64, wl: f64, ea: f64, h: f64, v0: f64) -> [f64; 2] {
    let mut p = [0.0, 0.0];
    for j in 0..n {
        let (d, _) = chain_segment(j, l, extra0, wl, ea, h, v0);
        p[0] += d[0];
        p[1] += d[1];
    }
    p
}

/// Segment `j` of a chain with force `(H, V0)` in segment 0 (rest length `l + extra0`, the others
/// `l`; weight `wl` per node): its stretched vector `(dx, dy)` along the force and its tension.
#[inline]
fn chain_segment(
    j: usize,
    l: f64,
    extra0: f64,
    wl: f64,
    ea: f64,
    h: f64,
    v0: f64,
) -> ([f64; 2], f64) {
    let v = v0 + j as f64 * wl;
    let t = h.hypot(v);
    let rest = if j == 0 { l + extra0 } else { l };
    let k = rest * (1.0 + t / ea) / t;
    ([k * h, k * v], t)
}

impl ChainStatics {
    /// The chain's shape for the given force in segment 0.
    pub fn from_forces(
        segments: usize,
        length_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
        h: f64,
        v0: f64,
    ) -> Self {
        Self::from_forces_paid_out(
            segments,
            length_m,
            0.0,
            weight_n_m,
            axial_stiffness_n,
            h,
            v0,
        )
    }

    /// As [`Self::from_forces`], with `payout_m` more cable in segment 0 (the winch's).
    pub fn from_forces_paid_out(
        segments: usize,
        length_m: f64,
        payout_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
        h: f64,
        v0: f64,
    ) -> Self {
        let l = length_m / segments as f64;
        let wl = weight_n_m * l;
        let mut nodes = Vec::with_capacity(segments + 1);
        let mut tensions_n = Vec::with_capacity(segments);
        let mut p = [0.0, 0.0];
        nodes.push(p);
        for j in 0..segments {
            let (d, t) = chain_segment(j, l, payout_m, wl, axial_stiffness_n, h, v0);
            p[0] += d[0];
            p[1] += d[1];
            nodes.push(p);
            tensions_n.push(t);
        }
        Self {
            nodes,
            tensions_n,
            horizontal_n: h,
            vertical0_n: v0,
            node_weight_n: wl,
        }
    }

    /// The force the chain exerts on its far end (N): the last segment's pull plus the weight of
    /// the half segment the end carries, `|(H, V0 + (N - 1) w l + w l / 2)|`. It converges to the
    /// continuous cable's end tension `T(L)` at second order in `1/N` (a midpoint rule), where the
    /// last segment's own tension, `T` near `s = L - l/2`, converges at first order.
    pub fn far_end_force_n(&self) -> f64 {
        let n = self.tensions_n.len();
        let v = self.vertical0_n + (n as f64 - 0.5) * self.node_weight_n;
        self.horizontal_n.hypot(v)
    }

    /// The force the chain exerts on its near end (the winch, N): `|(H, V0 - w l / 2)|`, second
    /// order as [`Self::far_end_force_n`].
    pub fn near_end_force_n(&self) -> f64 {
        self.horizontal_n
            .hypot(self.vertical0_n - 0.5 * self.node_weight_n)
    }

    /// The chain from the origin to `end` (X > 0).
    pub fn through(
        end: [f64; 2],
        segments: usize,
        length_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
    ) -> Result<Self, PlanarError> {
        let l = length_m / segments as f64;
        let wl = weight_n_m * l;
        let f = |lnh: f64, v0: f64| {
            let p = chain_end(segments, l, 0.0, wl, axial_stiffness_n, lnh.exp(), v0);
            [p[0] - end[0], p[1] - end[1]]
        };
        let (lnh, v0) = solve2(
            f,
            initial_guess(end, length_m, weight_n_m, axial_stiffness_n),
        )?;
        Ok(Self::from_forces(
            segments,
            length_m,
            weight_n_m,
            axial_stiffness_n,
            lnh.exp(),
            v0,
        ))
    }

    /// The chain of `segments` segments of `length_m / segments` through `end` whose horizontal
    /// tension is `h` (N), with the winch's payout into segment 0 that this needs: Newton on
    /// `(payout, V0)`. Returns the chain and the payout (m).
    pub fn through_with_tension(
        end: [f64; 2],
        h: f64,
        segments: usize,
        length_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
    ) -> Result<(Self, f64), PlanarError> {
        let l = length_m / segments as f64;
        let wl = weight_n_m * l;
        let f = |s0: f64, v0: f64| {
            let p = chain_end(segments, l, s0, wl, axial_stiffness_n, h, v0);
            [p[0] - end[0], p[1] - end[1]]
        };
        let chord = end[0].hypot(end[1]);
        let (_, v_guess) = initial_guess(end, length_m, weight_n_m, axial_stiffness_n);
        let (s0, v0) = solve2(f, (chord - length_m, v_guess))?;
        Ok((
            Self::from_forces_paid_out(
                segments,
                length_m,
                s0,
                weight_n_m,
                axial_stiffness_n,
                h,
                v0,
            ),
            s0,
        ))
    }

    /// The chain whose far end is at altitude `y_end` with horizontal tension `h`: the hover
    /// shape of the lumped cable (bisection on `V0`; the end height grows with `V0`).
    pub fn at_altitude(
        y_end: f64,
        h: f64,
        segments: usize,
        length_m: f64,
        weight_n_m: f64,
        axial_stiffness_n: f64,
    ) -> Result<Self, PlanarError> {
        let l = length_m / segments as f64;
        let wl = weight_n_m * l;
        let y = |v0: f64| chain_end(segments, l, 0.0, wl, axial_stiffness_n, h, v0)[1];
        let span = 1e3 * (h + weight_n_m * length_m) + 1.0;
        let (mut lo, mut hi) = (-span, span);
        if !(y(lo) < y_end && y(hi) > y_end) {
            return Err(PlanarError::invalid(
                "hover_altitude_m",
                y_end,
                format!("cannot be reached by a {length_m} m cable with {h} N horizontal tension"),
            ));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if y(mid) < y_end { lo = mid } else { hi = mid }
        }
        Ok(Self::from_forces(
            segments,
            length_m,
            weight_n_m,
            axial_stiffness_n,
            h,
            0.5 * (lo + hi),
        ))
    }
}

/// A start for Newton: the straight chord's stretch if the chord is longer than the cable, else a
/// parabolic sag estimate `H = w X^2 / (8 sag)` with the sag from the excess length.
fn initial_guess(end: [f64; 2], length_m: f64, w: f64, ea: f64) -> (f64, f64) {
    let chord = end[0].hypot(end[1]);
    let h = if chord >= length_m {
        (ea * (chord / length_m - 1.0)).max(1e-3 * ea * 1e-6 + w * length_m) * end[0] / chord
    } else {
        let excess = (length_m - chord).max(1e-9 * length_m);
        // Parabola of span `chord`: extra length 8 sag^2 / (3 chord).
        let sag = (3.0 * chord * excess / 8.0).sqrt();
        (w * length_m * chord / (8.0 * sag)).max(1e-9)
    };
    // The vertical force at the origin: half the weight below the chord's slope, plus the slope.
    let v0 = h * end[1] / end[0].max(1e-12) - 0.5 * w * length_m;
    (h.ln(), v0)
}

/// Newton's method with a backtracking line search for two equations in two unknowns
/// (finite-difference Jacobian with relative steps).
fn solve2<F: Fn(f64, f64) -> [f64; 2]>(f: F, start: (f64, f64)) -> Result<(f64, f64), PlanarError> {
    let (mut a, mut b) = start;
    let norm = |r: [f64; 2]| r[0].hypot(r[1]);
    let mut r = f(a, b);
    for _ in 0..200 {
        if norm(r) < 1e-13 {
            return Ok((a, b));
        }
        let da = 1e-7 * (1.0 + a.abs());
        let db = 1e-7 * (1.0 + b.abs());
        let ra = f(a + da, b);
        let rb = f(a, b + db);
        let j = [
            [(ra[0] - r[0]) / da, (rb[0] - r[0]) / db],
            [(ra[1] - r[1]) / da, (rb[1] - r[1]) / db],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !det.is_finite() || det == 0.0 {
            break;
        }
        let sa = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
        let sb = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
        let mut t = 1.0;
        let n0 = norm(r);
        loop {
            let (na, nb) = (a - t * sa, b - t * sb);
            let rn = f(na, nb);
            if norm(rn).is_finite() && norm(rn) < n0 {
                a = na;
                b = nb;
                r = rn;
                break;
            }
            t *= 0.5;
            if t < 1e-12 {
                return if n0 < 1e-9 {
                    Ok((a, b))
                } else {
                    Err(PlanarError::Setup(format!(
                        "the static cable shape did not converge (residual {n0:e} m)"
                    )))
                };
            }
        }
    }
    if norm(r) < 1e-9 {
        Ok((a, b))
    } else {
        Err(PlanarError::Setup(format!(
            "the static cable shape did not converge (residual {:e} m)",
            norm(r)
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_form_meets_its_end_and_its_derivative_is_the_tangent() {
        let c = ElasticCatenary::through([15.0, 10.0], 20.0, 0.0125 * 9.81, 1e5).unwrap();
        let p = c.point(20.0);
        assert!(
            (p[0] - 15.0).abs() < 1e-9 && (p[1] - 10.0).abs() < 1e-9,
            "{p:?}"
        );
        // |dp/ds| = 1 + T/EA (the stretch), by central differences.
        for s in [1.0, 7.0, 19.0] {
            let (a, b) = (c.point(s - 1e-5), c.point(s + 1e-5));
            let d = (b[0] - a[0]).hypot(b[1] - a[1]) / 2e-5;
            assert!((d - (1.0 + c.tension_n(s) / 1e5)).abs() < 1e-7, "{d}");
        }
    }

    #[test]
    fn a_taut_chord_longer_than_the_cable_stretches_it() {
        let c = ElasticCatenary::through([20.01, 0.0], 20.0, 1e-6, 1e5).unwrap();
        // Nearly straight: T ~ EA * 0.01/20 = 50 N.
        assert!((c.horizontal_n - 50.0).abs() < 0.1, "{}", c.horizontal_n);
    }

    #[test]
    fn the_chain_hover_shape_has_the_asked_altitude_and_tension() {
        let s = ChainStatics::at_altitude(12.0, 9.8, 20, 20.0, 0.0125 * 9.81, 1e5).unwrap();
        let end = s.nodes[20];
        assert!((end[1] - 12.0).abs() < 1e-9);
        assert!(end[0] > 15.0 && end[0] < 16.0, "{end:?}");
        assert_eq!(s.horizontal_n, 9.8);
    }
}
