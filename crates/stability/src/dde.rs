//! Linear retarded DDEs with several discrete delays, `z'(t) = A0 z(t) + sum_k A_k z(t - tau_k)`.
//!
//! This module knows nothing about UAVs or controllers. It offers
//! - the characteristic matrix `Delta(s) = s I - A0 - sum_k A_k exp(-s tau_k)` and its determinant;
//! - the rightmost characteristic roots: infinitesimal-generator Chebyshev collocation on
//!   `[-tau_max, 0]` (Breda, Maset, Vermiglio 2005), eigenvalues by faer (`Par::Seq`, safe inside a
//!   parallel population loop), each root refined by Newton's method on `det Delta(s) = 0`;
//! - "bookkeeping" roots: zeros of `det Delta` that are known a priori not to belong to the
//!   dynamics of interest (for example the `s = 0` root created by carrying a window integral
//!   as a state). They are divided out of the characteristic function (deflation) and the
//!   collocation eigenvalue nearest to each is removed and reported separately;
//! - imaginary-axis crossings and the delay margin with respect to one delay whose matrix has rank 1
//!   (then `det Delta` is affine in `exp(-s tau_k)`).

use crate::cheb;
use crate::complex::C64;
use crate::error::{StabilityError, check};
use faer::Mat;
use serde::Serialize;

/// A linear DDE `z' = a[0] z(t) + sum_k a[k+1] z(t - delays[k])`.
#[derive(Clone, Debug)]
pub struct LinearDde {
    /// Coefficient matrices: `a[0]` multiplies `z(t)`, `a[k + 1]` multiplies `z(t - delays[k])`.
    pub a: Vec<Mat<f64>>,
    /// Discrete delays in seconds, all `>= 0`.
    pub delays: Vec<f64>,
    /// Roots of `det Delta(s)` divided out of the characteristic function (see module docs).
    pub bookkeeping_roots: Vec<C64>,
}

/// Numerical settings of the root computation (not physical constants, so they have defaults).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RootOptions {
    /// Chebyshev collocation nodes `N` (the collocation matrix is `n (N + 1)` square).
    pub nodes: usize,
    /// How many rightmost roots to report at most.
    pub max_roots: usize,
    /// Newton stops when the step is below `newton_tol * (1 + |s|)`.
    pub newton_tol: f64,
    /// Newton iteration cap.
    pub max_newton_iter: usize,
    /// A refined point is accepted as a root when its relative residual (see
    /// [`LinearDde::relative_residual`]) is below this.
    pub residual_tol: f64,
}

impl Default for RootOptions {
    fn default() -> Self {
        Self {
            nodes: 24,
            max_roots: 12,
            newton_tol: 1e-13,
            max_newton_iter: 60,
            residual_tol: 1e-9,
        }
    }
}

/// One refined characteristic root.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Root {
    /// The root `s` (1/s).
    pub s: C64,
    /// The collocation eigenvalue Newton started from.
    pub collocation_estimate: C64,
    /// Relative residual of `det Delta(s)`, see [`LinearDde::relative_residual`].
    pub relative_residual: f64,
    /// Newton iterations used.
    pub newton_iterations: usize,
}

/// The rightmost part of the spectrum.
#[derive(Clone, Debug, Serialize)]
pub struct Spectrum {
    /// Confirmed roots, rightmost first (ties: larger imaginary part first).
    pub roots: Vec<Root>,
    /// Collocation eigenvalues removed as bookkeeping roots (one per entry of
    /// [`LinearDde::bookkeeping_roots`]).
    pub removed: Vec<C64>,
    /// Largest real part among the collocation eigenvalues that were not removed.
    pub collocation_abscissa: f64,
    /// Nodes used.
    pub nodes: usize,
}

impl Spectrum {
    /// Spectral abscissa: the largest real part of the confirmed roots (1/s).
    #[must_use]
    pub fn spectral_abscissa(&self) -> f64 {
        self.roots.first().map_or(f64::NEG_INFINITY, |r| r.s.re)
    }
}

/// An imaginary-axis crossing `s = i omega` reached when one delay takes the value `delay_s`.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Crossing {
    /// The delay value (s) at which `i omega` is a root (smallest non-negative one for this omega).
    pub delay_s: f64,
    /// Crossing frequency (rad/s), `> 0`.
    pub omega_rad_s: f64,
}

impl LinearDde {
    /// Builds and validates a DDE: square matrices of one size, `a.len() == delays.len() + 1`,
    /// finite entries, finite delays `>= 0`.
    ///
    /// # Errors
    /// [`StabilityError::Dimension`] or [`StabilityError::InvalidParameter`].
    pub fn new(a: Vec<Mat<f64>>, delays: Vec<f64>) -> Result<Self, StabilityError> {
        if a.len() != delays.len() + 1 {
            return Err(StabilityError::Dimension {
                field: "a (one matrix per delay plus A0)",
                expected: delays.len() + 1,
                got: a.len(),
            });
        }
        let n = a[0].nrows();
        if n == 0 {
            return Err(StabilityError::Dimension {
                field: "a[0] rows",
                expected: 1,
                got: 0,
            });
        }
        for m in &a {
            if m.nrows() != n || m.ncols() != n {
                return Err(StabilityError::Dimension {
                    field: "a[k] (square, same size as a[0])",
                    expected: n,
                    got: if m.nrows() == n { m.ncols() } else { m.nrows() },
                });
            }
            for j in 0..n {
                for i in 0..n {
                    check("a[k] entry", m[(i, j)], true, "must be finite")?;
                }
            }
        }
        for &d in &delays {
            check("delays", d, d >= 0.0, "must be finite and >= 0")?;
        }
        Ok(Self {
            a,
            delays,
            bookkeeping_roots: Vec::new(),
        })
    }

    /// Declares roots of `det Delta` that are not part of the dynamics of interest.
    #[must_use]
    pub fn with_bookkeeping_roots(mut self, roots: Vec<C64>) -> Self {
        self.bookkeeping_roots = roots;
        self
    }

    /// State dimension `n`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.a[0].nrows()
    }

    /// Largest delay (0 for an ODE).
    #[must_use]
    pub fn max_delay(&self) -> f64 {
        self.delays.iter().copied().fold(0.0, f64::max)
    }

    /// Characteristic matrix `Delta(s) = s I - A0 - sum_k A_k exp(-s tau_k)` (row-major) and its
    /// derivative `Delta'(s) = I + sum_k tau_k A_k exp(-s tau_k)`.
    #[must_use]
    pub fn char_matrix(&self, s: C64) -> (Vec<Vec<C64>>, Vec<Vec<C64>>) {
        let n = self.dim();
        let mut m = vec![vec![C64::ZERO; n]; n];
        let mut dm = vec![vec![C64::ZERO; n]; n];
        let ex: Vec<C64> = self.delays.iter().map(|&t| (-s * t).exp()).collect();
        for i in 0..n {
            for j in 0..n {
                let mut v = C64::real(-self.a[0][(i, j)]);
                let mut dv = C64::ZERO;
                for (k, &t) in self.delays.iter().enumerate() {
                    let akij = self.a[k + 1][(i, j)];
                    if akij != 0.0 {
                        v -= ex[k] * akij;
                        dv += ex[k] * (akij * t);
                    }
                }
                if i == j {
                    v += s;
                    dv += C64::ONE;
                }
                m[i][j] = v;
                dm[i][j] = dv;
            }
        }
        (m, dm)
    }

    /// `det Delta(s)` (not deflated).
    #[must_use]
    pub fn char_det(&self, s: C64) -> C64 {
        det(self.char_matrix(s).0)
    }

    /// Relative residual `|det Delta(s)| / prod_i sum_j t_ij(s)`, where `t_ij` is the sum of the moduli
    /// of the terms of entry `(i, j)` (`|s| delta_ij + |A0_ij| + sum_k |A_k,ij| |exp(-s tau_k)|`).
    /// In `[0, 1]` (Hadamard's inequality), zero at a root, invariant under row scaling.
    #[must_use]
    pub fn relative_residual(&self, s: C64) -> f64 {
        let (m, _) = self.char_matrix(s);
        let n = self.dim();
        let ex: Vec<f64> = self.delays.iter().map(|&t| (-s * t).exp().abs()).collect();
        let mut scale = 1.0;
        for i in 0..n {
            let mut r = 0.0;
            for j in 0..n {
                let mut t = self.a[0][(i, j)].abs();
                for (k, e) in ex.iter().enumerate() {
                    t += self.a[k + 1][(i, j)].abs() * e;
                }
                if i == j {
                    t += s.abs();
                }
                r += t;
            }
            scale *= r.max(f64::MIN_POSITIVE);
        }
        let d = det(m).abs();
        if scale.is_finite() {
            (d / scale).min(1.0)
        } else {
            1.0
        }
    }

    /// Logarithmic derivative of the deflated characteristic function
    /// `f(s) = det Delta(s) / prod_b (s - b)`: `f'/f = tr(Delta^{-1} Delta') - sum_b 1/(s - b)`
    /// (Jacobi's formula). `None` when `Delta(s)` is exactly singular (then `s` is a root).
    #[must_use]
    pub fn log_derivative(&self, s: C64) -> Option<C64> {
        let (m, dm) = self.char_matrix(s);
        let lu = Lu::factor(m)?;
        let n = self.dim();
        let mut tr = C64::ZERO;
        for j in 0..n {
            let col: Vec<C64> = (0..n).map(|i| dm[i][j]).collect();
            let x = lu.solve(col);
            tr += x[j];
        }
        for &b in &self.bookkeeping_roots {
            tr -= (s - b).recip();
        }
        Some(tr)
    }

    /// Newton's method on the deflated characteristic function from `s0`.
    /// Returns `(s, iterations, converged)`.
    #[must_use]
    pub fn newton(&self, s0: C64, opts: &RootOptions) -> (C64, usize, bool) {
        let mut s = s0;
        for it in 1..=opts.max_newton_iter {
            let Some(ld) = self.log_derivative(s) else {
                return (s, it, true);
            };
            let mut step = ld.recip();
            if !step.is_finite() {
                return (s, it, false);
            }
            // Trust region: never jump further than the current scale of s.
            let cap = 1.0 + s.abs();
            if step.abs() > cap {
                step = step.scale(cap / step.abs());
            }
            s -= step;
            if step.abs() <= opts.newton_tol * (1.0 + s.abs()) {
                return (s, it, true);
            }
        }
        (s, opts.max_newton_iter, false)
    }

    /// The dense infinitesimal-generator collocation matrix `A_N` of size `n (N + 1)`.
    ///
    /// Block row 0 is the splicing condition `phi'(0) = A0 phi(0) + sum_k A_k phi(-tau_k)` with
    /// `phi(-tau_k)` by barycentric interpolation; block rows `1..=N` are `phi'(theta_j)` by the
    /// Chebyshev differentiation matrix.
    #[must_use]
    pub fn collocation_matrix(&self, nodes: usize) -> Mat<f64> {
        let n = self.dim();
        let h = self.max_delay();
        let nn = nodes;
        let size = n * (nn + 1);
        let mut m = Mat::<f64>::zeros(size, size);
        let d = cheb::diff_matrix(nn, h);
        for j in 1..=nn {
            for k in 0..=nn {
                let v = d[j][k];
                if v != 0.0 {
                    for i in 0..n {
                        m[(j * n + i, k * n + i)] = v;
                    }
                }
            }
        }
        for r in 0..n {
            for c in 0..n {
                m[(r, c)] += self.a[0][(r, c)];
            }
        }
        for (k, &tau) in self.delays.iter().enumerate() {
            let w = cheb::interpolation_row(nn, h, -tau);
            for (node, &wj) in w.iter().enumerate() {
                if wj == 0.0 {
                    continue;
                }
                for r in 0..n {
                    for c in 0..n {
                        let v = self.a[k + 1][(r, c)];
                        if v != 0.0 {
                            m[(r, node * n + c)] += wj * v;
                        }
                    }
                }
            }
        }
        m
    }

    /// Eigenvalues of the collocation matrix (or of `A0 + sum A_k` when every delay is 0),
    /// computed sequentially (`Par::Seq`).
    ///
    /// # Errors
    /// [`StabilityError::Eigen`] if faer's QR algorithm fails.
    pub fn collocation_eigenvalues(&self, nodes: usize) -> Result<Vec<C64>, StabilityError> {
        let m = if self.max_delay() == 0.0 {
            let mut s = self.a[0].clone();
            for ak in &self.a[1..] {
                s += ak;
            }
            s
        } else {
            self.collocation_matrix(nodes)
        };
        eigenvalues_seq(&m)
    }

    /// Rightmost characteristic roots, each refined by Newton and confirmed by its residual.
    ///
    /// # Errors
    /// [`StabilityError::InvalidParameter`] for fewer than 2 nodes, [`StabilityError::Eigen`],
    /// [`StabilityError::NoRoots`] if nothing could be confirmed.
    pub fn rightmost_roots(&self, opts: &RootOptions) -> Result<Spectrum, StabilityError> {
        check(
            "nodes",
            opts.nodes as f64,
            (2..=2000).contains(&opts.nodes),
            "must be in 2..=2000",
        )?;
        let mut eig = self.collocation_eigenvalues(opts.nodes)?;
        let mut removed = Vec::new();
        for &b in &self.bookkeeping_roots {
            if let Some((idx, _)) = eig
                .iter()
                .enumerate()
                .min_by(|x, y| (*x.1 - b).abs().total_cmp(&(*y.1 - b).abs()))
            {
                removed.push(eig.swap_remove(idx));
            }
        }
        eig.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
        let collocation_abscissa = eig.first().map_or(f64::NEG_INFINITY, |z| z.re);
        let n_cand = (3 * opts.max_roots + 6).min(eig.len());
        let mut roots: Vec<Root> = Vec::new();
        for &z in &eig[..n_cand] {
            let (s, iters, ok) = self.newton(z, opts);
            if !ok || !s.is_finite() {
                continue;
            }
            let res = self.relative_residual(s);
            if res > opts.residual_tol {
                continue;
            }
            // A Newton iterate that lands on a bookkeeping root is not a loop root.
            if self
                .bookkeeping_roots
                .iter()
                .any(|&b| (s - b).abs() <= 1e-7 * (1.0 + b.abs()))
                && self.log_derivative(s).is_some_and(|ld| ld.abs() < 1e6)
            {
                continue;
            }
            if roots
                .iter()
                .any(|r| (r.s - s).abs() <= 1e-7 * (1.0 + s.abs()))
            {
                continue;
            }
            roots.push(Root {
                s,
                collocation_estimate: z,
                relative_residual: res,
                newton_iterations: iters,
            });
        }
        if roots.is_empty() {
            return Err(StabilityError::NoRoots { nodes: opts.nodes });
        }
        roots.sort_by(|x, y| y.s.re.total_cmp(&x.s.re).then(y.s.im.total_cmp(&x.s.im)));
        roots.truncate(opts.max_roots);
        Ok(Spectrum {
            roots,
            removed,
            collocation_abscissa,
            nodes: opts.nodes,
        })
    }

    /// Imaginary-axis crossings as delay `index` varies (the others held): every `omega` in
    /// `(0, omega_max]` at which `|P(i omega)| = |Q(i omega)|`, where
    /// `det Delta = P(s) + Q(s) exp(-s tau_index)` (requires `rank A_{index+1} <= 1`), with the
    /// smallest non-negative delay making `i omega` a root. Found by a sign scan of
    /// `ln|P| - ln|Q|` on a grid refined by bisection; tangential touches can be missed.
    ///
    /// # Errors
    /// [`StabilityError::NotRankOne`], or invalid `index` / `omega_max`.
    pub fn crossings(&self, index: usize, omega_max: f64) -> Result<Vec<Crossing>, StabilityError> {
        check(
            "delay index",
            index as f64,
            index < self.delays.len(),
            "must name an existing delay",
        )?;
        check("omega_max", omega_max, omega_max > 0.0, "must be > 0")?;
        let ak = &self.a[index + 1];
        let minor = max_minor(ak);
        let norm2: f64 = (0..ak.nrows())
            .flat_map(|i| (0..ak.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| ak[(i, j)] * ak[(i, j)])
            .sum();
        if minor > 1e-12 * norm2.max(f64::MIN_POSITIVE) {
            return Err(StabilityError::NotRankOne { index, minor });
        }
        if norm2 == 0.0 {
            return Ok(Vec::new());
        }
        let mut held1 = self.clone();
        held1.delays[index] = 0.0;
        held1.bookkeeping_roots.clear();
        let mut held0 = held1.clone();
        held0.a[index + 1] = Mat::<f64>::zeros(self.dim(), self.dim());
        // D(z) = det(i w I - A0 - others - z A_index) is affine in z: P = D(0), Q = D(1) - D(0).
        let pq = |w: f64| -> (C64, C64) {
            let s = C64::new(0.0, w);
            let p = held0.char_det(s);
            let p1 = held1.char_det(s);
            (p, p1 - p)
        };
        let h = |w: f64| {
            let (p, q) = pq(w);
            p.abs().ln() - q.abs().ln()
        };
        // Grid: uniform fine enough for the other delays' oscillation (period 2 pi / tau) plus
        // log-spaced near zero.
        let other = self
            .delays
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != index)
            .map(|(_, &t)| t)
            .fold(0.0, f64::max);
        let mut dw = omega_max / 4000.0;
        if other > 0.0 {
            dw = dw.min(2.0 * std::f64::consts::PI / (40.0 * other));
        }
        let n_uni = ((omega_max / dw).ceil() as usize).min(400_000);
        let mut grid: Vec<f64> = (1..=n_uni)
            .map(|i| omega_max * i as f64 / n_uni as f64)
            .collect();
        let w_lo = (omega_max * 1e-7).min(1e-4);
        let n_log = 400;
        let first = grid[0];
        if first > w_lo {
            for i in 0..n_log {
                let w = w_lo * (first / w_lo).powf(i as f64 / n_log as f64);
                grid.push(w);
            }
        }
        grid.sort_by(f64::total_cmp);
        let mut out = Vec::new();
        let mut prev: Option<(f64, f64)> = None;
        for &w in &grid {
            let hv = h(w);
            if !hv.is_finite() {
                prev = None;
                continue;
            }
            if let Some((w0, h0)) = prev
                && (h0 < 0.0) != (hv < 0.0)
            {
                let (mut a, mut b, mut ha) = (w0, w, h0);
                for _ in 0..100 {
                    let m = 0.5 * (a + b);
                    let hm = h(m);
                    if (hm < 0.0) == (ha < 0.0) {
                        a = m;
                        ha = hm;
                    } else {
                        b = m;
                    }
                    if b - a <= 1e-15 * b {
                        break;
                    }
                }
                let wc = 0.5 * (a + b);
                let (p, q) = pq(wc);
                let z = -(p / q);
                // z = exp(-i omega tau)  =>  tau = (-arg z mod 2 pi) / omega
                let tau = (-z.arg()).rem_euclid(2.0 * std::f64::consts::PI) / wc;
                out.push(Crossing {
                    delay_s: tau,
                    omega_rad_s: wc,
                });
            }
            prev = Some((w, hv));
        }
        Ok(out)
    }

    /// Delay margin for delay `index`: the smallest delay `>= 0` at which a characteristic root lies
    /// on the imaginary axis (`omega > 0`), with its frequency; `None` if no crossing exists below
    /// `omega_max`. See [`LinearDde::crossings`].
    ///
    /// # Errors
    /// As [`LinearDde::crossings`].
    pub fn delay_margin(
        &self,
        index: usize,
        omega_max: f64,
    ) -> Result<Option<Crossing>, StabilityError> {
        Ok(self
            .crossings(index, omega_max)?
            .into_iter()
            .min_by(|a, b| a.delay_s.total_cmp(&b.delay_s)))
    }

    /// The crossings nearest to delay value `tau_s` for delay `index` (the others held): the
    /// largest delay `<= tau_s` and the smallest delay `> tau_s` at which a characteristic root
    /// lies on the imaginary axis (`omega > 0`), each `None` if there is none. A crossing at
    /// `(tau_c, omega)` repeats at `tau_c + 2 pi k / omega` for every `k >= 0`, and the repeats
    /// count. Between the two no root crosses, so the loop's stability at `tau_s` holds on the
    /// whole open interval (on `[0, above)` when nothing lies below). See [`LinearDde::crossings`]
    /// for what can be missed.
    ///
    /// # Errors
    /// As [`LinearDde::crossings`].
    pub fn crossings_around(
        &self,
        index: usize,
        omega_max: f64,
        tau_s: f64,
    ) -> Result<(Option<f64>, Option<f64>), StabilityError> {
        let (mut below, mut above): (Option<f64>, Option<f64>) = (None, None);
        for c in self.crossings(index, omega_max)? {
            let period = 2.0 * std::f64::consts::PI / c.omega_rad_s;
            let (lo, hi) = if c.delay_s > tau_s {
                (None, c.delay_s)
            } else {
                let k = ((tau_s - c.delay_s) / period).floor();
                let mut lo = c.delay_s + k * period;
                let mut hi = c.delay_s + (k + 1.0) * period;
                // Rounding of k: keep lo <= tau_s < hi.
                if lo > tau_s {
                    (lo, hi) = (lo - period, lo);
                }
                if hi <= tau_s {
                    (lo, hi) = (hi, hi + period);
                }
                (Some(lo), hi)
            };
            if let Some(lo) = lo {
                below = Some(below.map_or(lo, |b: f64| b.max(lo)));
            }
            above = Some(above.map_or(hi, |a: f64| a.min(hi)));
        }
        Ok((below, above))
    }

    /// A bound beyond which no imaginary-axis root can exist for any delays:
    /// `omega > sum_k ||A_k||_F` makes `Delta(i omega)` nonsingular.
    #[must_use]
    pub fn omega_bound(&self) -> f64 {
        let s: f64 = self
            .a
            .iter()
            .map(|m| {
                (0..m.nrows())
                    .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
                    .map(|(i, j)| m[(i, j)] * m[(i, j)])
                    .sum::<f64>()
                    .sqrt()
            })
            .sum();
        1.01 * s + 1e-9
    }
}

fn max_minor(m: &Mat<f64>) -> f64 {
    let n = m.nrows();
    let mut best = 0.0_f64;
    for i in 0..n {
        for k in (i + 1)..n {
            for j in 0..n {
                for l in (j + 1)..n {
                    let v = m[(i, j)] * m[(k, l)] - m[(i, l)] * m[(k, j)];
                    best = best.max(v.abs());
                }
            }
        }
    }
    best
}

/// Eigenvalues of a real square matrix with faer, sequentially (`Par::Seq`).
///
/// # Errors
/// [`StabilityError::Eigen`] when the QR iteration does not converge.
pub fn eigenvalues_seq(m: &Mat<f64>) -> Result<Vec<C64>, StabilityError> {
    use faer::diag::Diag;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{self, ComputeEigenvectors};
    let n = m.nrows();
    let par = faer::Par::Seq;
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let mut buf = MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        par,
        Default::default(),
    ));
    evd::evd_real(
        m.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| StabilityError::Eigen { size: n })?;
    let out: Vec<C64> = (0..n).map(|i| C64::new(s_re[i], s_im[i])).collect();
    if out.iter().any(|z| !z.is_finite()) {
        return Err(StabilityError::Eigen { size: n });
    }
    Ok(out)
}

/// LU factorisation with partial pivoting of a small complex matrix.
struct Lu {
    lu: Vec<Vec<C64>>,
    perm: Vec<usize>,
}

impl Lu {
    #[allow(
        clippy::needless_range_loop,
        reason = "dense elimination reads clearer with indices"
    )]
    fn factor(mut a: Vec<Vec<C64>>) -> Option<Self> {
        let n = a.len();
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            let p = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
            if a[p][k].abs() == 0.0 || !a[p][k].is_finite() {
                return None;
            }
            a.swap(k, p);
            perm.swap(k, p);
            let piv = a[k][k];
            for i in (k + 1)..n {
                let f = a[i][k] / piv;
                a[i][k] = f;
                for j in (k + 1)..n {
                    let t = a[k][j];
                    a[i][j] -= f * t;
                }
            }
        }
        Some(Self { lu: a, perm })
    }

    fn solve(&self, b: Vec<C64>) -> Vec<C64> {
        let n = self.lu.len();
        let mut x: Vec<C64> = self.perm.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            for j in 0..i {
                let t = self.lu[i][j] * x[j];
                x[i] -= t;
            }
        }
        for i in (0..n).rev() {
            for j in (i + 1)..n {
                let t = self.lu[i][j] * x[j];
                x[i] -= t;
            }
            x[i] = x[i] / self.lu[i][i];
        }
        x
    }
}

/// Determinant of a small complex matrix by Gaussian elimination with partial pivoting.
#[must_use]
#[allow(
    clippy::needless_range_loop,
    reason = "dense elimination reads clearer with indices"
)]
pub fn det(mut a: Vec<Vec<C64>>) -> C64 {
    let n = a.len();
    let mut d = C64::ONE;
    for k in 0..n {
        let Some(p) = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())) else {
            return C64::ZERO;
        };
        if a[p][k].abs() == 0.0 {
            return C64::ZERO;
        }
        if p != k {
            a.swap(k, p);
            d = -d;
        }
        let piv = a[k][k];
        d = d * piv;
        for i in (k + 1)..n {
            let f = a[i][k] / piv;
            for j in (k + 1)..n {
                let t = a[k][j];
                a[i][j] -= f * t;
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(a: f64, tau: f64) -> LinearDde {
        LinearDde::new(
            vec![Mat::zeros(1, 1), Mat::from_fn(1, 1, |_, _| -a)],
            vec![tau],
        )
        .unwrap()
    }

    #[test]
    fn det_matches_closed_form_2x2() {
        let m = vec![
            vec![C64::new(1.0, 2.0), C64::new(0.5, -1.0)],
            vec![C64::new(-3.0, 0.0), C64::new(2.0, 1.0)],
        ];
        let expect = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        assert!((det(m) - expect).abs() < 1e-14);
    }

    #[test]
    fn ode_case_gives_matrix_eigenvalues() {
        // tau = 0: x' = -a x has the single root -a.
        let d = scalar(2.5, 0.0);
        let sp = d.rightmost_roots(&RootOptions::default()).unwrap();
        assert_eq!(sp.roots.len(), 1);
        assert!((sp.roots[0].s - C64::real(-2.5)).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(LinearDde::new(vec![Mat::zeros(1, 1)], vec![1.0]).is_err());
        assert!(LinearDde::new(vec![Mat::zeros(1, 1), Mat::zeros(1, 1)], vec![-1.0]).is_err());
        assert!(LinearDde::new(vec![Mat::zeros(1, 1), Mat::zeros(2, 2)], vec![1.0]).is_err());
        let d = scalar(1.0, 1.0);
        let opts = RootOptions {
            nodes: 1,
            ..RootOptions::default()
        };
        assert!(d.rightmost_roots(&opts).is_err());
        assert!(d.crossings(3, 10.0).is_err());
    }
}
