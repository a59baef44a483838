//! The lane kernel's arithmetic ([`Lanes`]) over one SIMD vector ([`One`]) or two interleaved
//! ones ([`Two`]).
//!
//! The kernel's step is one long dependency chain (four RK stages, each waiting for the last), so
//! with one vector of candidates the core spends most cycles waiting on latencies, not on
//! execution ports. [`Two`] runs two independent vectors through every operation side by side:
//! the same operations per lane, so every lane's numbers are unchanged, and the out-of-order core
//! overlaps the two chains. Both forward to `pulp`'s [`Simd`] operations; only the grouping
//! differs.

use pulp::{Simd, bytemuck};
use tautline_dynamics::lane::Lanes;

/// One vector of `S`.
#[derive(Clone, Copy)]
pub(crate) struct One<S>(pub S);

/// Two vectors of `S`, interleaved operation by operation.
#[derive(Clone, Copy)]
pub(crate) struct Two<S>(pub S);

macro_rules! forward {
    ($($bin:ident),*; $($cmp:ident),*; $($mop:ident),*) => {
        impl<S: Simd> Lanes for One<S> {
            type V = S::f64s;
            type M = S::m64s;
            const LANES: usize = S::F64_LANES;
            // AVX2's `vblendvpd` runs at one per cycle on Golden Cove cores (the development
            // machine's, `benches/mca/ports.rs`) against two for `vminpd`; AVX-512 blends under
            // a mask register, and the scalar select is a branch or a `cmov`.
            const BLEND_IS_SLOW: bool = S::F64_LANES == 4;
            #[inline(always)]
            fn splat_f64s(self, x: f64) -> Self::V {
                self.0.splat_f64s(x)
            }
            $(#[inline(always)]
            fn $bin(self, a: Self::V, b: Self::V) -> Self::V {
                self.0.$bin(a, b)
            })*
            $(#[inline(always)]
            fn $cmp(self, a: Self::V, b: Self::V) -> Self::M {
                self.0.$cmp(a, b)
            })*
            $(#[inline(always)]
            fn $mop(self, a: Self::M, b: Self::M) -> Self::M {
                self.0.$mop(a, b)
            })*
            #[inline(always)]
            fn abs_f64s(self, a: Self::V) -> Self::V {
                self.0.abs_f64s(a)
            }
            #[inline(always)]
            fn select_f64s(self, m: Self::M, a: Self::V, b: Self::V) -> Self::V {
                self.0.select_f64s(m, a, b)
            }
            #[inline(always)]
            fn not_m64s(self, a: Self::M) -> Self::M {
                self.0.not_m64s(a)
            }
            #[inline(always)]
            fn any(self, m: Self::M) -> bool {
                self.0.first_true_m64s(m) < S::F64_LANES
            }
            #[inline(always)]
            fn set(v: &mut Self::V, lane: usize, x: f64) {
                bytemuck::cast_slice_mut::<S::f64s, f64>(core::slice::from_mut(v))[lane] = x;
            }
            #[inline(always)]
            fn get(v: &Self::V, lane: usize) -> f64 {
                bytemuck::cast_slice::<S::f64s, f64>(core::slice::from_ref(v))[lane]
            }
            #[inline(always)]
            fn load(a: &[f64]) -> Self::V {
                S::as_simd_f64s(&a[..S::F64_LANES]).0[0]
            }
        }

        impl<G: Lanes> Lanes for Two<G> {
            type V = [G::V; 2];
            type M = [G::M; 2];
            const LANES: usize = 2 * G::LANES;
            const BLEND_IS_SLOW: bool = G::BLEND_IS_SLOW;
            #[inline(always)]
            fn splat_f64s(self, x: f64) -> Self::V {
                let v = self.0.splat_f64s(x);
                [v, v]
            }
            $(#[inline(always)]
            fn $bin(self, a: Self::V, b: Self::V) -> Self::V {
                [self.0.$bin(a[0], b[0]), self.0.$bin(a[1], b[1])]
            })*
            $(#[inline(always)]
            fn $cmp(self, a: Self::V, b: Self::V) -> Self::M {
                [self.0.$cmp(a[0], b[0]), self.0.$cmp(a[1], b[1])]
            })*
            $(#[inline(always)]
            fn $mop(self, a: Self::M, b: Self::M) -> Self::M {
                [self.0.$mop(a[0], b[0]), self.0.$mop(a[1], b[1])]
            })*
            #[inline(always)]
            fn abs_f64s(self, a: Self::V) -> Self::V {
                [self.0.abs_f64s(a[0]), self.0.abs_f64s(a[1])]
            }
            #[inline(always)]
            fn select_f64s(self, m: Self::M, a: Self::V, b: Self::V) -> Self::V {
                [
                    self.0.select_f64s(m[0], a[0], b[0]),
                    self.0.select_f64s(m[1], a[1], b[1]),
                ]
            }
            #[inline(always)]
            fn not_m64s(self, a: Self::M) -> Self::M {
                [self.0.not_m64s(a[0]), self.0.not_m64s(a[1])]
            }
            #[inline(always)]
            fn any(self, m: Self::M) -> bool {
                self.0.any(self.0.or_m64s(m[0], m[1]))
            }
            #[inline(always)]
            fn set(v: &mut Self::V, lane: usize, x: f64) {
                if lane < G::LANES {
                    G::set(&mut v[0], lane, x)
                } else {
                    G::set(&mut v[1], lane - G::LANES, x)
                }
            }
            #[inline(always)]
            fn get(v: &Self::V, lane: usize) -> f64 {
                if lane < G::LANES {
                    G::get(&v[0], lane)
                } else {
                    G::get(&v[1], lane - G::LANES)
                }
            }
            #[inline(always)]
            fn load(a: &[f64]) -> Self::V {
                let w = G::LANES;
                [G::load(&a[..w]), G::load(&a[w..2 * w])]
            }
        }
    };
}

forward!(add_f64s, sub_f64s, mul_f64s, div_f64s, min_f64s, max_f64s;
    equal_f64s, greater_than_f64s, greater_than_or_equal_f64s, less_than_f64s,
    less_than_or_equal_f64s;
    and_m64s, or_m64s);

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane `l` of a grouped vector is element `l` of the slice it was loaded from, and every
    /// operation acts lane by lane.
    fn lanes_line_up<G: Lanes>(g: G) {
        let n = G::LANES;
        let a: Vec<f64> = (0..n).map(|l| l as f64 - 1.5).collect();
        let mut v = G::load(&a);
        for (l, x) in a.iter().enumerate() {
            assert_eq!(G::get(&v, l), *x);
        }
        G::set(&mut v, n - 1, 100.0);
        let w = g.add_f64s(v, g.splat_f64s(1.0));
        for (l, x) in a.iter().enumerate() {
            let want = if l == n - 1 { 101.0 } else { x + 1.0 };
            assert_eq!(G::get(&w, l), want);
        }
        let big = g.greater_than_f64s(w, g.splat_f64s(50.0));
        assert!(!g.any(g.greater_than_f64s(w, g.splat_f64s(500.0))));
        let picked = g.select_f64s(big, g.splat_f64s(0.0), w);
        assert_eq!(G::get(&picked, n - 1), 0.0);
        if n > 1 {
            assert_eq!(G::get(&picked, 0), a[0] + 1.0);
        }
        // `any` sees every lane on its own.
        for l in 0..n {
            let mut one = g.splat_f64s(0.0);
            G::set(&mut one, l, 1.0);
            let set = g.greater_than_f64s(one, g.splat_f64s(0.5));
            assert!(g.any(set), "lane {l} of {n}");
            assert!(!g.any(g.not_m64s(g.or_m64s(set, g.not_m64s(set)))));
        }
    }

    #[test]
    fn groups_of_scalar_lanes_line_up() {
        let s = pulp::Scalar::new();
        lanes_line_up(One(s));
        lanes_line_up(Two(One(s)));
        lanes_line_up(Two(Two(One(s))));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn groups_of_avx2_lanes_line_up() {
        struct Run;
        impl pulp::WithSimd for Run {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: Simd>(self, s: S) {
                lanes_line_up(One(s));
                lanes_line_up(Two(One(s)));
            }
        }
        if let Some(v3) = pulp::x86::V3::try_new() {
            Simd::vectorize(v3, Run);
        }
    }
}
