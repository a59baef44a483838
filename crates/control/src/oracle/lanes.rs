//! The oracle over many realisations, its ceiling paths in SIMD lanes: [`oracles`] is
//! `evs.iter().map(oracle)`, bit for bit (`tests/oracle.rs`).
//!
//! A realisation's verdict is almost always decided by its first ceiling path (the ceiling at the
//! first margin comes to rest, or stays inside to the end): that path is one long dependency chain
//! of RK4 stages, so eight realisations run side by side, each lane with its own stage table,
//! cable bounds, delay, drag constant and ceiling, the operations of [`Setup::ceiling`] in its
//! order (no fused multiply-add; selects for its branches). A lane hands in its path's end and
//! takes the next realisation at once. The rest of the decision (later margins, the bounding
//! paths, the DP pass) is the scalar [`decide`], given that first path.

use pulp::{Simd, WithSimd};
use tautline_dynamics::lane::Lanes;
use tautline_model::drag::DragForm;

use super::{
    CEILING_MARGINS_M, HOLD_OMEGA_RAD_S, OracleOutcome, PROOF_TOLERANCE_M, Proof, REST_OFFSET_M,
    REST_SPEED_M_S, Setup, StageScan, decide,
};
use crate::eval::Evaluator;
use crate::lanes::group::One;
use crate::lanes::{LaneWidth, Resolved};

/// The most realisations in flight (AVX-512: one vector of 8).
const MAX_LANES: usize = 8;

/// The oracle of every realisation of `evs`, in order: [`super::oracle`] of each, bit for bit,
/// their first ceiling paths integrated side by side in the lanes this CPU has.
pub fn oracles(evs: &[Evaluator]) -> Vec<Option<OracleOutcome>> {
    let setups: Vec<Option<Setup<'_>>> = evs.iter().map(Setup::new).collect();
    let scans: Vec<Option<StageScan>> =
        setups.iter().map(|s| s.as_ref().map(Setup::scan)).collect();
    let h0 = setups.iter().flatten().map(|s| s.h).next();
    // The lane path's realisations: signed drag, the delay on the grid, the start inside the
    // bound, a horizon, the common step.
    let lane_ok = |s: &Setup<'_>| {
        s.ev.plant().drag_parts().1 == DragForm::Signed
            && !s.straddle
            && s.n_steps > 0
            && Some(s.h) == h0
            && (s.x_lo..=s.x_hi).contains(&s.y0[0])
    };
    let jobs: Vec<usize> = (0..evs.len())
        .filter(|&j| setups[j].as_ref().is_some_and(lane_ok))
        .collect();
    let mut first: Vec<Option<Result<Proof, bool>>> = vec![None; evs.len()];
    if let Some(h) = h0
        && !jobs.is_empty()
    {
        let pass = Pass {
            setups: &setups,
            scans: &scans,
            jobs: &jobs,
            h,
            out: &mut first,
        };
        match LaneWidth::Auto.resolve() {
            Ok(Resolved::Scalar) | Err(_) => {
                Simd::vectorize(pulp::Scalar::new(), pass);
            }
            #[cfg(target_arch = "x86_64")]
            Ok(Resolved::V3(v3)) => {
                Simd::vectorize(v3, pass);
            }
            #[cfg(target_arch = "x86_64")]
            Ok(Resolved::V4(v4)) => {
                Simd::vectorize(v4, pass);
            }
        }
    }
    setups
        .iter()
        .zip(&scans)
        .zip(first)
        .map(|((s, scan), f)| match (s, scan) {
            (Some(s), Some(scan)) => Some(decide(s, scan, f)),
            _ => None,
        })
        .collect()
}

/// The lane pass over `jobs`: the first ceiling path of each into `out`.
struct Pass<'p, 'a> {
    setups: &'p [Option<Setup<'a>>],
    scans: &'p [Option<StageScan>],
    jobs: &'p [usize],
    h: f64,
    out: &'p mut [Option<Result<Proof, bool>>],
}

impl WithSimd for Pass<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        self.run(One(simd));
    }
}

/// The constants every lane shares, splatted.
struct Consts<S: Lanes> {
    z: S::V,
    hv: S::V,
    hh: S::V,
    h6: S::V,
    two: S::V,
    inf: S::V,
    /// Setup::ceiling's `-k1 * (x - cap) - k2 * v`, with `-k1` the exact negation.
    neg_k1: S::V,
    k2: S::V,
    neg_zero: S::V,
    rest_x: S::V,
    rest_v: S::V,
}

impl<S: Lanes> Consts<S> {
    #[inline(always)]
    fn new(s: S, h: f64) -> Self {
        Self {
            z: s.splat_f64s(0.0),
            hv: s.splat_f64s(h),
            hh: s.splat_f64s(0.5 * h),
            h6: s.splat_f64s(h / 6.0),
            two: s.splat_f64s(2.0),
            inf: s.splat_f64s(f64::INFINITY),
            neg_k1: s.splat_f64s(-HOLD_OMEGA_RAD_S.powi(2)),
            k2: s.splat_f64s(2.0 * HOLD_OMEGA_RAD_S),
            neg_zero: s.splat_f64s(-0.0),
            rest_x: s.splat_f64s(REST_OFFSET_M),
            rest_v: s.splat_f64s(REST_SPEED_M_S),
        }
    }
}

/// The signed drag `f(v) = (-c v)|v|` (`DragForm::accel`'s order).
#[inline(always)]
fn drag<S: Lanes>(s: S, neg_c: S::V, v: S::V) -> S::V {
    s.mul_f64s(s.mul_f64s(neg_c, v), s.abs_f64s(v))
}

/// The ceiling path's input at state `[x, v]`, node `nf`, with `[g, d]` at the step's middle:
/// 0 before the delay; after it slack while the braking distance keeps the UAV below the ceiling,
/// else the hold (`Setup::ceiling`, operation for operation; its branches as selects). Also the
/// lanes that rest at the ceiling with the hold admissible to the end (`ceiling-hold`).
#[inline(always)]
fn ceiling_input<S: Lanes>(
    s: S,
    k: &Consts<S>,
    c: &LaneConsts<S>,
    [x, v]: [S::V; 2],
    nf: S::V,
    [gm, dm]: [S::V; 2],
) -> (S::V, S::M) {
    let z = k.z;
    let pre = s.less_than_f64s(nf, c.n_before);
    let vv = s.mul_f64s(v, v);
    let stop = s.select_f64s(
        s.less_than_or_equal_f64s(v, z),
        z,
        s.select_f64s(
            s.greater_than_f64s(c.brake, z),
            s.div_f64s(vv, c.brake2),
            k.inf,
        ),
    );
    let slack = s.less_than_f64s(s.add_f64s(x, stop), c.cap);
    let dx = s.sub_f64s(x, c.cap);
    let two_n = s.mul_f64s(k.two, nf);
    let rest = s.and_m64s(
        s.and_m64s(
            s.less_than_f64s(s.abs_f64s(dx), k.rest_x),
            s.less_than_f64s(s.abs_f64s(v), k.rest_v),
        ),
        s.less_than_f64s(c.last_bad, two_n),
    );
    let hold_exit = s.and_m64s(s.not_m64s(s.or_m64s(pre, slack)), rest);
    let gap = s.sub_f64s(c.cap, x);
    let gap = s.select_f64s(s.greater_than_f64s(gap, k.rest_x), gap, k.rest_x);
    let stop_at_cap = s.select_f64s(
        s.greater_than_f64s(v, z),
        s.div_f64s(vv, s.mul_f64s(k.two, gap)),
        z,
    );
    let pd = s.sub_f64s(s.mul_f64s(k.neg_k1, dx), s.mul_f64s(k.k2, v));
    // `-stop_at_cap` exactly (`-0 - a` is `-a` for every `a`, zeros included).
    let lim = s.sub_f64s(k.neg_zero, stop_at_cap);
    let want = s.select_f64s(s.less_than_f64s(pd, lim), pd, lim);
    let u_pd = s.div_f64s(s.sub_f64s(s.sub_f64s(want, drag(s, c.neg_c, v)), dm), gm);
    let u_pd = s.select_f64s(s.less_than_f64s(u_pd, c.lo), c.lo, u_pd);
    let u_pd = s.select_f64s(s.greater_than_f64s(u_pd, c.hi), c.hi, u_pd);
    let u = s.select_f64s(pre, z, s.select_f64s(slack, c.hi, u_pd));
    (u, hold_exit)
}

/// One RK4 step of eq. (4) from `[x, v]` with the input `u` held, `[g, d]` at the step's start,
/// middle and end (`Setup::step`, operation for operation).
#[inline(always)]
fn rk4_step<S: Lanes>(
    s: S,
    k: &Consts<S>,
    neg_c: S::V,
    [x, v]: [S::V; 2],
    u: S::V,
    [g0, d0, gm, dm, g1, d1]: [S::V; 6],
) -> [S::V; 2] {
    let acc =
        |v: S::V, g: S::V, d: S::V| s.add_f64s(s.add_f64s(drag(s, neg_c, v), s.mul_f64s(g, u)), d);
    let two = k.two;
    let a1 = acc(v, g0, d0);
    let v2 = s.add_f64s(v, s.mul_f64s(k.hh, a1));
    let a2 = acc(v2, gm, dm);
    let v3 = s.add_f64s(v, s.mul_f64s(k.hh, a2));
    let a3 = acc(v3, gm, dm);
    let v4 = s.add_f64s(v, s.mul_f64s(k.hv, a3));
    let a4 = acc(v4, g1, d1);
    let sum_v = s.add_f64s(
        s.add_f64s(s.add_f64s(v, s.mul_f64s(two, v2)), s.mul_f64s(two, v3)),
        v4,
    );
    let sum_a = s.add_f64s(
        s.add_f64s(s.add_f64s(a1, s.mul_f64s(two, a2)), s.mul_f64s(two, a3)),
        a4,
    );
    [
        s.add_f64s(x, s.mul_f64s(k.h6, sum_v)),
        s.add_f64s(v, s.mul_f64s(k.h6, sum_a)),
    ]
}

/// Per-lane constants of the ceiling path, in vectors.
struct LaneConsts<S: Lanes> {
    lo: S::V,
    hi: S::V,
    cap: S::V,
    brake: S::V,
    brake2: S::V,
    last_bad: S::V,
    neg_c: S::V,
    n_before: S::V,
    n_end: S::V,
    x_lo_tol: S::V,
    x_hi_tol: S::V,
}

impl Pass<'_, '_> {
    #[inline(always)]
    fn run<S: Lanes>(self, s: S) {
        let lanes = S::LANES.min(MAX_LANES);
        let Pass {
            setups,
            scans,
            jobs,
            h,
            out,
        } = self;
        let k = Consts::new(s, h);
        let z = k.z;
        let mut c = LaneConsts::<S> {
            lo: z,
            hi: z,
            cap: z,
            brake: z,
            brake2: z,
            last_bad: z,
            neg_c: z,
            n_before: z,
            n_end: z,
            x_lo_tol: z,
            x_hi_tol: z,
        };
        let (mut x, mut v, mut nf) = (z, z, z);
        const IDLE: [[f64; 2]; 3] = [[1.0, 0.0]; 3];
        let mut tabs: [&[[f64; 2]]; MAX_LANES] = [&IDLE; MAX_LANES];
        let mut job = [usize::MAX; MAX_LANES];
        let mut start = [0usize; MAX_LANES];
        let mut next = 0usize;
        let mut g = 0usize;
        let mut active = 0usize;

        macro_rules! refill {
            ($l:expr) => {{
                let l = $l;
                job[l] = usize::MAX;
                tabs[l] = &IDLE;
                if next < jobs.len() {
                    let j = jobs[next];
                    next += 1;
                    if let (Some(st), Some(sc)) = (&setups[j], &scans[j]) {
                        let margin = CEILING_MARGINS_M[0].min(0.5 * st.e_bound);
                        S::set(&mut c.lo, l, st.lo);
                        S::set(&mut c.hi, l, st.hi);
                        S::set(&mut c.cap, l, st.x_hi - margin);
                        S::set(&mut c.brake, l, sc.brake);
                        S::set(&mut c.brake2, l, 2.0 * sc.brake);
                        S::set(
                            &mut c.last_bad,
                            l,
                            sc.last_bad_stage.map_or(-1.0, |b| b as f64),
                        );
                        S::set(&mut c.neg_c, l, -st.ev.plant().drag_parts().0);
                        S::set(&mut c.n_before, l, st.n_before as f64);
                        S::set(&mut c.n_end, l, st.n_steps as f64);
                        S::set(&mut c.x_lo_tol, l, st.x_lo + PROOF_TOLERANCE_M);
                        S::set(&mut c.x_hi_tol, l, st.x_hi - PROOF_TOLERANCE_M);
                        S::set(&mut x, l, st.y0[0]);
                        S::set(&mut v, l, st.y0[1]);
                        S::set(&mut nf, l, 0.0);
                        job[l] = j;
                        tabs[l] = st.gd;
                        start[l] = g;
                        active += 1;
                    }
                }
            }};
        }

        for l in 0..lanes {
            refill!(l);
        }
        let mut rows = [[0.0f64; MAX_LANES]; 6];
        while active > 0 {
            for l in 0..lanes {
                let n = if job[l] == usize::MAX {
                    0
                } else {
                    g - start[l]
                };
                let r = &tabs[l][2 * n..2 * n + 3];
                rows[0][l] = r[0][0];
                rows[1][l] = r[0][1];
                rows[2][l] = r[1][0];
                rows[3][l] = r[1][1];
                rows[4][l] = r[2][0];
                rows[5][l] = r[2][1];
            }
            let [g0, d0, gm, dm, g1, d1] = rows.map(|a| S::load(&a[..lanes]));
            let (u, hold_exit) = ceiling_input(s, &k, &c, [x, v], nf, [gm, dm]);
            let [xn, vn] = rk4_step(s, &k, c.neg_c, [x, v], u, [g0, d0, gm, dm, g1, d1]);
            let nf1 = s.add_f64s(nf, s.splat_f64s(1.0));
            let out_down = s.not_m64s(s.less_than_or_equal_f64s(xn, c.x_hi_tol));
            let out_up = s.less_than_f64s(xn, c.x_lo_tol);
            let done = s.greater_than_or_equal_f64s(nf1, c.n_end);
            let attention = s.or_m64s(s.or_m64s(hold_exit, out_down), s.or_m64s(out_up, done));
            x = xn;
            v = vn;
            nf = nf1;
            g += 1;
            if s.any(attention) {
                for l in 0..lanes {
                    let j = job[l];
                    let Some(st) = setups.get(j).and_then(Option::as_ref) else {
                        continue;
                    };
                    let n = g - 1 - start[l];
                    let xl = S::get(&x, l);
                    let result = if mask_lane::<S>(s, hold_exit, l) {
                        Some(Ok(Proof::CeilingHold))
                    } else if xl.is_nan() || xl > st.x_hi - PROOF_TOLERANCE_M {
                        Some(Err(false))
                    } else if xl < st.x_lo + PROOF_TOLERANCE_M {
                        Some(Err(true))
                    } else if n + 1 == st.n_steps {
                        Some(Ok(Proof::Ceiling))
                    } else {
                        None
                    };
                    if let Some(r) = result {
                        out[j] = Some(r);
                        active -= 1;
                        refill!(l);
                    }
                }
            }
        }
    }
}

/// Whether lane `l` of mask `m` is set (a select of 1 and 0 read back).
#[inline(always)]
fn mask_lane<S: Lanes>(s: S, m: S::M, l: usize) -> bool {
    let v = s.select_f64s(m, s.splat_f64s(1.0), s.splat_f64s(0.0));
    S::get(&v, l) == 1.0
}
