//! Time signals of Section 4: the coupling `g(t) = 1 + 0.2 sin 5t`, the disturbance
//! `d(t) = d1 + d2` with `d1 = 7 + sin 2t`, and their tabulation on the RK4 stage grid.
//!
//! A signal may also carry a [`StageSeries`]: values given on the stage grid itself (a realised
//! random gust, [`crate::scenario::uncertainty`]), added to its offset and sines. Files never hold one.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{Checker, ValidationError};

/// The most sine terms one signal of a scenario may have: every term is evaluated at every half
/// step of the horizon when the signal is tabulated.
pub const MAX_SINES: usize = 64;

/// One sinusoid `amplitude * sin(omega t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sine {
    /// Amplitude (unit of the signal).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega_rad_s: f64,
    /// Phase (rad).
    pub phase_rad: f64,
}

impl Sine {
    /// `amplitude sin(omega t + phase)` from `s = sin(omega t)` and `c = cos(omega t)`, by angle
    /// addition: `amplitude (s cos phase + c sin phase)`. A zero phase uses `s` alone, so a
    /// zero-phase term is exactly `amplitude * (omega t).sin()`. The one formula of a sine's
    /// value: [`Signal::value`] and [`SignalTable`] both use it, so a table holds the signal's
    /// values bit for bit, whether or not it was built from a shared [`SineBasis`].
    #[inline]
    pub fn term(&self, s: f64, c: f64) -> f64 {
        self.term_rotated(s, c, self.rotation())
    }

    /// `(cos phase, sin phase)`, `None` at a zero phase.
    #[inline]
    fn rotation(&self) -> Option<(f64, f64)> {
        (self.phase_rad != 0.0).then(|| (self.phase_rad.cos(), self.phase_rad.sin()))
    }

    /// [`Sine::term`] with the phase's rotation computed once ([`Sine::rotation`]).
    #[inline]
    fn term_rotated(&self, s: f64, c: f64, rotation: Option<(f64, f64)>) -> f64 {
        match rotation {
            None => self.amplitude * s,
            Some((cp, sp)) => self.amplitude * (s * cp + c * sp),
        }
    }

    /// `amplitude omega cos(omega t + phase)` from `s = sin(omega t)` and `c = cos(omega t)`
    /// (angle addition, as [`Sine::term`]; exactly `amplitude omega (omega t).cos()` at a zero
    /// phase).
    #[inline]
    pub fn slope_term(&self, s: f64, c: f64) -> f64 {
        let aw = self.amplitude * self.omega_rad_s;
        if self.phase_rad == 0.0 {
            aw * c
        } else {
            aw * (c * self.phase_rad.cos() - s * self.phase_rad.sin())
        }
    }
}

/// A signal `offset + sum_i a_i sin(omega_i t + phi_i)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Signal {
    /// Constant part.
    pub offset: f64,
    /// Sinusoidal parts (may be empty).
    #[serde(default)]
    pub sines: Vec<Sine>,
    /// A part tabulated on the stage grid (a realised gust), added to the rest; `None` for every
    /// signal read from a file (the field is not part of the schema: never read or written).
    #[serde(skip)]
    pub table: Option<StageSeries>,
}

impl Signal {
    /// Value at time `t_s`: offset, plus the sines, plus the table's value at `t_s` if there is
    /// one ([`StageSeries::value`]: linear between stage points).
    pub fn value(&self, t_s: f64) -> f64 {
        let v = self.sines.iter().fold(self.offset, |acc, s| {
            let wt = s.omega_rad_s * t_s;
            let c = if s.phase_rad == 0.0 { 0.0 } else { wt.cos() };
            acc + s.term(wt.sin(), c)
        });
        match &self.table {
            None => v,
            Some(tab) => v + tab.value(t_s),
        }
    }

    /// Time derivative at `t_s` (the table's part is the slope of its linear piece).
    pub fn derivative(&self, t_s: f64) -> f64 {
        let dv = self.sines.iter().fold(0.0, |acc, s| {
            let wt = s.omega_rad_s * t_s;
            let sn = if s.phase_rad == 0.0 { 0.0 } else { wt.sin() };
            acc + s.slope_term(sn, wt.cos())
        });
        match &self.table {
            None => dv,
            Some(tab) => dv + tab.slope(t_s),
        }
    }

    /// Guaranteed lower bound `offset - sum |a_i|` (Assumption 5's `g_lo` for the coupling), plus
    /// the table's least value when there is one.
    pub fn lower_bound(&self) -> f64 {
        let lo = self.offset - self.amplitude_sum();
        match &self.table {
            None => lo,
            Some(tab) => lo + tab.min(),
        }
    }

    /// Guaranteed upper bound `offset + sum |a_i|` (Assumption 5's `g_hi`, Assumption 6's `d_bar`
    /// when the offset is non-negative), plus the table's greatest value when there is one.
    pub fn upper_bound(&self) -> f64 {
        let hi = self.offset + self.amplitude_sum();
        match &self.table {
            None => hi,
            Some(tab) => hi + tab.max(),
        }
    }

    fn amplitude_sum(&self) -> f64 {
        self.sines.iter().map(|s| s.amplitude.abs()).sum()
    }

    /// The sum of two signals (offsets added, sines concatenated, tables added: see
    /// [`StageSeries::plus`]).
    pub fn plus(&self, other: &Signal) -> Signal {
        Signal {
            offset: self.offset + other.offset,
            sines: self
                .sines
                .iter()
                .chain(other.sines.iter())
                .copied()
                .collect(),
            table: match (&self.table, &other.table) {
                (None, None) => None,
                (Some(a), None) => Some(a.clone()),
                (None, Some(b)) => Some(b.clone()),
                (Some(a), Some(b)) => Some(a.plus(b)),
            },
        }
    }

    /// Checks that every number is finite; `field` prefixes the field names in errors.
    pub(crate) fn check(&self, c: &Checker, field: &str) -> Result<(), ValidationError> {
        c.finite(&format!("{field}.offset"), self.offset)?;
        if self.sines.len() > MAX_SINES {
            return Err(c.fail(
                &format!("{field}.sines"),
                format!("{} terms", self.sines.len()),
                format!("must have at most {MAX_SINES} terms"),
            ));
        }
        for (i, s) in self.sines.iter().enumerate() {
            c.finite(&format!("{field}.sines[{i}].amplitude"), s.amplitude)?;
            c.finite(&format!("{field}.sines[{i}].omega_rad_s"), s.omega_rad_s)?;
            c.finite(&format!("{field}.sines[{i}].phase_rad"), s.phase_rad)?;
        }
        // The whole-series test first (a reduction the compiler vectorises), the position only
        // when it fails.
        if let Some(tab) = &self.table
            && tab.values.iter().fold(false, |bad, v| bad | !v.is_finite())
            && let Some((i, v)) = tab.values.iter().enumerate().find(|(_, v)| !v.is_finite())
        {
            return Err(c.fail(
                &format!("{field}.table[{i}]"),
                crate::error::shown(*v),
                "must be finite",
            ));
        }
        Ok(())
    }

    /// Tabulates the signal on the RK4 stage grid of `n_steps` steps of `step_s`;
    /// see [`SignalTable`].
    pub fn tabulate(&self, step_s: f64, n_steps: usize) -> SignalTable {
        SignalTable::new(self, step_s, n_steps)
    }
}

/// A [`Signal`] sampled once on the RK4 stage grid, so that a simulation loop never
/// re-evaluates a sine.
///
/// Grid point `i` (for `i` in `0..=2 N`) is at `t = i * (h / 2)`; hence step `n`, stage `k`
/// (`0`: `t_n`, `1`: `t_n + h/2`, `2`: `t_n + h = t_{n+1}`) is point `2 n + k`. Stage 2 of step `n`
/// and stage 0 of step `n + 1` are the same stored value. All allocation happens in
/// [`SignalTable::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct SignalTable {
    step_s: f64,
    n_steps: usize,
    values: Vec<f64>,
}

impl SignalTable {
    /// Samples `signal` at `t = i h / 2` for `i` in `0..=2 n_steps`. A table the signal carries
    /// on this grid (same step, a point `i`) contributes its stored value `i` exactly; otherwise
    /// its value at `t` ([`StageSeries::value`]).
    pub fn new(signal: &Signal, step_s: f64, n_steps: usize) -> Self {
        Self::with_basis(signal, step_s, n_steps, None)
    }

    /// [`SignalTable::new`], reading `sin(omega t)` and `cos(omega t)` from `basis` for every
    /// sine whose frequency it holds on this grid (and computing them otherwise). The values are
    /// the same bits with or without a basis: the basis only saves the transcendental calls when
    /// many signals of the same frequencies and grid are tabulated (the realisations of an
    /// uncertain scenario, whose drawn phases and amplitudes differ).
    pub fn with_basis(
        signal: &Signal,
        step_s: f64,
        n_steps: usize,
        basis: Option<&SineBasis>,
    ) -> Self {
        let mut values = vec![signal.offset; 2 * n_steps + 1];
        add_to_column::<1, 0>(signal, step_s, basis, values.as_chunks_mut::<1>().0);
        Self {
            step_s,
            n_steps,
            values,
        }
    }

    /// Two signals tabulated side by side, `[a, b]` at every stage-grid point (the plant's `[g,
    /// d]`): each column the same bits as [`SignalTable::with_basis`] of its signal, in one
    /// buffer (no separate tables to interleave).
    pub fn pair_with_basis(
        a: &Signal,
        b: &Signal,
        step_s: f64,
        n_steps: usize,
        basis: Option<&SineBasis>,
    ) -> Vec<[f64; 2]> {
        let mut values = vec![[a.offset, b.offset]; 2 * n_steps + 1];
        add_to_column::<2, 0>(a, step_s, basis, &mut values);
        add_to_column::<2, 1>(b, step_s, basis, &mut values);
        values
    }

    /// Step length `h` (s).
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Number of steps `N`.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// Value at step `n`, stage `k` (`0`: `t_n`, `1`: `t_n + h/2`, `2`: `t_n + h`).
    ///
    /// # Panics
    /// If `k > 2` or the point lies past `t_N` (`2 n + k > 2 N`); use [`SignalTable::get`] for a
    /// checked lookup.
    #[inline]
    pub fn stage(&self, n: usize, k: usize) -> f64 {
        assert!(k <= 2, "RK4 stage index {k} must be 0, 1 or 2");
        self.values[2 * n + k]
    }

    /// Checked version of [`SignalTable::stage`].
    #[inline]
    pub fn get(&self, n: usize, k: usize) -> Option<f64> {
        if k > 2 {
            return None;
        }
        self.values.get(2 * n + k).copied()
    }

    /// All samples, point `i` at `t = i h / 2` (length `2 N + 1`).
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }
}

/// Column `C` of `values` (point `i` at `t = i h / 2`), holding `signal`'s offset, made `signal`
/// on the stage grid of step `step_s`: the offset, plus each sine in order ([`Sine::term`], `sin`/`cos` from `basis`
/// when it holds the frequency on this grid), plus the signal's table (its stored value `i` on
/// the same grid, else [`StageSeries::value`]). The one tabulation of a signal:
/// [`SignalTable::with_basis`] (one column) and [`SignalTable::pair_with_basis`] (two) use it.
fn add_to_column<const W: usize, const C: usize>(
    signal: &Signal,
    step_s: f64,
    basis: Option<&SineBasis>,
    values: &mut [[f64; W]],
) {
    let half = 0.5 * step_s;
    let n_steps = values.len().saturating_sub(1) / 2;
    let basis = basis.filter(|b| b.step_s == step_s && b.n_steps == n_steps);
    // Each sine's rotation and basis row once; then the points in blocks, every term added to a
    // block while it is in the first-level cache (a point's additions keep their order).
    let terms: Vec<_> = signal
        .sines
        .iter()
        .map(|s| (s, s.rotation(), basis.and_then(|b| b.get(s.omega_rad_s))))
        .collect();
    let table = signal.table.as_ref().map(|tab| {
        // Every point stored on this grid: added as stored, without the per-point branch.
        let whole = tab.step_s == step_s && tab.values.len() >= values.len();
        (tab, tab.step_s == step_s, whole)
    });
    for (b, block) in values.chunks_mut(TABULATE_BLOCK).enumerate() {
        let first = b * TABULATE_BLOCK;
        let from = |row: &'_ [f64]| -> usize { first.min(row.len()) };
        for &(sine, rot, row) in &terms {
            match row {
                // `term_rotated` with its rotation matched once, outside the loop.
                Some((sin, _)) if rot.is_none() => {
                    for (v, &sn) in block.iter_mut().zip(&sin[from(sin)..]) {
                        v[C] += sine.term_rotated(sn, 0.0, None);
                    }
                }
                Some((sin, cos)) => {
                    let pairs = sin[from(sin)..].iter().zip(&cos[from(cos)..]);
                    for (v, (&sn, &cn)) in block.iter_mut().zip(pairs) {
                        v[C] += sine.term_rotated(sn, cn, rot);
                    }
                }
                None => {
                    for (j, v) in block.iter_mut().enumerate() {
                        let wt = sine.omega_rad_s * ((first + j) as f64 * half);
                        let cn = if rot.is_some() { wt.cos() } else { 0.0 };
                        v[C] += sine.term_rotated(wt.sin(), cn, rot);
                    }
                }
            }
        }
        match table {
            None => {}
            Some((tab, _, true)) => {
                for (v, &x) in block.iter_mut().zip(&tab.values[first..]) {
                    v[C] += x;
                }
            }
            Some((tab, same_grid, false)) => {
                for (j, v) in block.iter_mut().enumerate() {
                    let i = first + j;
                    v[C] += match tab.values.get(i) {
                        Some(&x) if same_grid => x,
                        _ => tab.value(i as f64 * half),
                    };
                }
            }
        }
    }
}

/// Points of a stage grid tabulated at a time by [`add_to_column`]: a block of two columns and
/// three basis rows (what a realisation's disturbance reads) stays in a 32 KiB first-level cache.
const TABULATE_BLOCK: usize = 512;

/// The largest [`SineBasis`] built (bytes): past it a scenario tabulates its sines directly,
/// which gives the same values.
pub const MAX_BASIS_BYTES: usize = 64 << 20;

/// `sin(omega t)` and `cos(omega t)` at every point `t = i h / 2` of a stage grid, for a set of
/// frequencies: what the tabulation of any sine of those frequencies needs besides its amplitude
/// and phase ([`Sine::term`]). Built once for an uncertain scenario and shared by its
/// realisations, so tabulating a realisation costs no transcendental call per point.
#[derive(Clone, PartialEq)]
pub struct SineBasis {
    step_s: f64,
    n_steps: usize,
    rows: Vec<(u64, Vec<f64>, Vec<f64>)>,
}

impl std::fmt::Debug for SineBasis {
    /// The grid and the frequencies, not the tables (up to [`MAX_BASIS_BYTES`] of numbers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SineBasis")
            .field("step_s", &self.step_s)
            .field("n_steps", &self.n_steps)
            .field(
                "omegas_rad_s",
                &self
                    .rows
                    .iter()
                    .map(|r| f64::from_bits(r.0))
                    .collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl SineBasis {
    /// The basis of `omegas` (rad/s; repeats kept once) on the grid of `n_steps` steps of
    /// `step_s`; `None` when it would exceed [`MAX_BASIS_BYTES`].
    pub fn new(step_s: f64, n_steps: usize, omegas: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut bits: Vec<u64> = omegas.into_iter().map(f64::to_bits).collect();
        bits.sort_unstable();
        bits.dedup();
        let points = n_steps.checked_mul(2)?.checked_add(1)?;
        let bytes = points.checked_mul(16)?.checked_mul(bits.len())?;
        if bytes > MAX_BASIS_BYTES {
            return None;
        }
        let half = 0.5 * step_s;
        let rows = bits
            .into_iter()
            .map(|b| {
                let w = f64::from_bits(b);
                let (sin, cos) = (0..points)
                    .map(|i| {
                        let wt = w * (i as f64 * half);
                        (wt.sin(), wt.cos())
                    })
                    .unzip();
                (b, sin, cos)
            })
            .collect();
        Some(Self {
            step_s,
            n_steps,
            rows,
        })
    }

    /// The `(sin, cos)` rows of frequency `omega`, if the basis holds it.
    fn get(&self, omega: f64) -> Option<(&[f64], &[f64])> {
        let b = omega.to_bits();
        self.rows
            .iter()
            .find(|r| r.0 == b)
            .map(|r| (r.1.as_slice(), r.2.as_slice()))
    }
}

/// Values given on the RK4 stage grid of step `h`: point `i` at `t = i h / 2` (step `n`, stage `k`
/// is point `2 n + k`, as in [`SignalTable`]). A realised Dryden gust ([`crate::scenario::uncertainty`]) is
/// one.
///
/// Off the grid (a step split at a delay breakpoint) the value is the linear interpolation between
/// the two neighbouring stage points; before `t = 0` it is the first value and after the last point
/// the last value (held). The values are shared (`Arc`): cloning a scenario does not copy them.
#[derive(Debug, Clone, PartialEq)]
pub struct StageSeries {
    step_s: f64,
    // `Arc<Vec<_>>`, not `Arc<[_]>`: the drawn series moves in without a copy of its values.
    values: Arc<Vec<f64>>,
}

impl StageSeries {
    /// A series of `values` (point `i` at `t = i step_s / 2`); `None` when `values` is empty or
    /// `step_s` is not finite and > 0.
    pub fn new(step_s: f64, values: Vec<f64>) -> Option<Self> {
        (step_s.is_finite() && step_s > 0.0 && !values.is_empty()).then(|| Self {
            step_s,
            values: Arc::new(values),
        })
    }

    /// Step `h` (s) of the grid (points are `h / 2` apart).
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The values, point `i` at `t = i h / 2`.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }

    /// The piece of `t_s`: the index `j` of its left point and the fraction `s` in `[0, 1]` towards
    /// `j + 1`; `(last, 0)` past the end, `(0, 0)` before the start.
    fn piece(&self, t_s: f64) -> (usize, f64) {
        let x = t_s / (0.5 * self.step_s);
        let last = self.values.len() - 1;
        // A NaN time gives the first value, never a NaN index.
        if x.is_nan() || x <= 0.0 {
            return (0, 0.0);
        }
        if x >= last as f64 {
            return (last, 0.0);
        }
        let j = (x.floor() as usize).min(last - 1);
        (j, x - j as f64)
    }

    /// Value at `t_s`: linear between stage points, held before the first and after the last.
    pub fn value(&self, t_s: f64) -> f64 {
        let (j, s) = self.piece(t_s);
        if s == 0.0 {
            return self.values[j];
        }
        self.values[j] + s * (self.values[j + 1] - self.values[j])
    }

    /// Slope (unit per s) of the linear piece holding `t_s`; 0 where the value is held.
    pub fn slope(&self, t_s: f64) -> f64 {
        let x = t_s / (0.5 * self.step_s);
        let last = self.values.len() - 1;
        if x.is_nan() || x < 0.0 || x >= last as f64 {
            return 0.0;
        }
        let j = (x.floor() as usize).min(last - 1);
        (self.values[j + 1] - self.values[j]) / (0.5 * self.step_s)
    }

    /// Least value (the series is finite, so this bounds it).
    pub fn min(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Greatest value.
    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The sum of two series on the grid of `self`: point by point when both have the same step
    /// (over the longer length, a shorter one held at its last value), else `self` plus `other`
    /// evaluated at `self`'s points.
    pub fn plus(&self, other: &StageSeries) -> StageSeries {
        let half = 0.5 * self.step_s;
        let same = self.step_s == other.step_s;
        let len = if same {
            self.values.len().max(other.values.len())
        } else {
            self.values.len()
        };
        let values: Vec<f64> = (0..len)
            .map(|i| {
                let t = i as f64 * half;
                let a = self.values.get(i).copied().unwrap_or_else(|| self.value(t));
                let b = match other.values.get(i) {
                    Some(&b) if same => b,
                    _ => other.value(t),
                };
                a + b
            })
            .collect();
        StageSeries {
            step_s: self.step_s,
            values: Arc::new(values),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Signal {
        Signal {
            offset: 1.0,
            sines: vec![Sine {
                amplitude: 0.2,
                omega_rad_s: 5.0,
                phase_rad: 0.0,
            }],
            table: None,
        }
    }

    #[test]
    fn value_and_bounds_of_coupling() {
        let s = g();
        assert_eq!(s.value(0.0), 1.0);
        let t = std::f64::consts::FRAC_PI_2 / 5.0;
        assert!((s.value(t) - 1.2).abs() < 1e-12);
        assert!((s.lower_bound() - 0.8).abs() < 1e-15);
        assert!((s.upper_bound() - 1.2).abs() < 1e-15);
    }

    #[test]
    fn derivative_matches_central_difference() {
        let s = g().plus(&Signal {
            offset: 7.0,
            sines: vec![
                Sine {
                    amplitude: 1.0,
                    omega_rad_s: 2.0,
                    phase_rad: 0.3,
                },
                Sine {
                    amplitude: 0.5,
                    omega_rad_s: 20.0,
                    phase_rad: 0.0,
                },
            ],
            table: None,
        });
        for t in [0.0, 0.37, 1.9, 7.2] {
            let h = 1e-5;
            let fd = (s.value(t + h) - s.value(t - h)) / (2.0 * h);
            // error of the central difference ~ h^2 |f'''| / 6 <= 1e-10 * 4000 / 6
            assert!((fd - s.derivative(t)).abs() < 1e-6, "t={t}: fd={fd}");
        }
    }

    #[test]
    fn table_matches_direct_evaluation_and_shares_step_boundaries() {
        let s = g();
        let h = 0.001;
        let n = 100;
        let tab = s.tabulate(h, n);
        assert_eq!(tab.as_slice().len(), 2 * n + 1);
        for step in [0, 1, 37, n - 1] {
            assert_eq!(tab.stage(step, 0), s.value(2.0 * step as f64 * (h / 2.0)));
            assert_eq!(
                tab.stage(step, 1),
                s.value((2 * step + 1) as f64 * (h / 2.0))
            );
            assert_eq!(tab.stage(step, 2), tab.stage(step + 1, 0));
        }
        assert_eq!(tab.get(n, 0), Some(s.value(n as f64 * h)));
        assert_eq!(tab.get(n, 1), None);
        assert_eq!(tab.get(0, 3), None);
    }

    #[test]
    fn stage_series_interpolates_holds_and_adds() {
        // h = 0.1 s: points 0.05 s apart.
        let a = StageSeries::new(0.1, vec![0.0, 1.0, 3.0]).unwrap();
        assert_eq!(a.value(0.0), 0.0);
        assert_eq!(a.value(0.05), 1.0);
        // Linear between points: 1 + 0.4 * (3 - 1), to rounding of t / (h / 2).
        assert!((a.value(0.07) - 1.8).abs() < 1e-12);
        // Held before 0, after the last point, and at a NaN time.
        assert_eq!(a.value(-1.0), 0.0);
        assert_eq!(a.value(5.0), 3.0);
        assert_eq!(a.value(f64::NAN), 0.0);
        assert!((a.slope(0.07) - 40.0).abs() < 1e-9);
        assert_eq!(a.slope(5.0), 0.0);
        assert_eq!((a.min(), a.max()), (0.0, 3.0));
        assert!(StageSeries::new(0.1, vec![]).is_none());
        assert!(StageSeries::new(0.0, vec![1.0]).is_none());
        // Same grid: point by point; another grid: the other read at this grid's points.
        let b = StageSeries::new(0.1, vec![1.0, 1.0, 1.0]).unwrap();
        assert_eq!(a.plus(&b).as_slice(), &[1.0, 2.0, 4.0]);
        let c = StageSeries::new(0.2, vec![0.0, 2.0]).unwrap();
        let sum = a.plus(&c);
        assert_eq!(sum.step_s(), 0.1);
        assert!((sum.as_slice()[1] - (1.0 + 1.0)).abs() < 1e-12);
        // A signal with a table: value, bounds and tabulation include it.
        let s = Signal {
            offset: 2.0,
            sines: Vec::new(),
            table: Some(a.clone()),
        };
        assert_eq!(s.value(0.05), 3.0);
        assert_eq!((s.lower_bound(), s.upper_bound()), (2.0, 5.0));
        assert_eq!(s.tabulate(0.1, 1).as_slice(), &[2.0, 3.0, 5.0]);
        assert!((s.derivative(0.07) - 40.0).abs() < 1e-9);
    }

    /// The tabulation in blocks: over several blocks (and a part-block), two columns side by
    /// side are each the one-column table, and every point is the signal's value there, bit for
    /// bit, with the table on the same grid (stored values), on a coarser one (interpolated) and
    /// shorter than the grid (held).
    #[test]
    fn a_pair_of_columns_in_blocks_is_each_signal_point_by_point() {
        let (h, n) = (0.002, TABULATE_BLOCK + 190);
        let points = 2 * n + 1;
        assert!(points > 2 * TABULATE_BLOCK && points % TABULATE_BLOCK != 0);
        let sine = |amplitude, omega_rad_s, phase_rad| Sine {
            amplitude,
            omega_rad_s,
            phase_rad,
        };
        let a = Signal {
            offset: 1.0,
            sines: vec![sine(0.2, 5.0, 0.0)],
            table: StageSeries::new(0.004, (0..points / 2).map(|i| 0.01 * i as f64).collect()),
        };
        let b = Signal {
            offset: 7.0,
            sines: vec![
                sine(1.0, 2.0, 0.7),
                sine(0.5, 20.0, -2.0),
                sine(0.1, 3.0, 0.0),
            ],
            table: StageSeries::new(h, (0..points).map(|i| (i as f64).sqrt()).collect()),
        };
        let basis = SineBasis::new(h, n, [5.0, 2.0, 20.0]).unwrap();
        for basis in [None, Some(&basis)] {
            let pair = SignalTable::pair_with_basis(&a, &b, h, n, basis);
            assert_eq!(pair.len(), points);
            for (col, sig) in [(0, &a), (1, &b)] {
                let one = SignalTable::with_basis(sig, h, n, basis);
                let smooth = Signal {
                    table: None,
                    ..sig.clone()
                };
                let tab = sig.table.as_ref().unwrap();
                for (i, p) in pair.iter().enumerate() {
                    assert_eq!(p[col].to_bits(), one.as_slice()[i].to_bits(), "{col} {i}");
                    let t = i as f64 * 0.5 * h;
                    let stored = if tab.step_s() == h {
                        tab.as_slice()[i]
                    } else {
                        tab.value(t)
                    };
                    let expect = smooth.value(t) + stored;
                    assert_eq!(p[col].to_bits(), expect.to_bits(), "column {col} point {i}");
                }
            }
        }
    }

    #[test]
    fn a_basis_gives_the_same_bits_and_a_zero_phase_the_plain_sine() {
        let sig = Signal {
            offset: 7.0,
            sines: vec![
                Sine {
                    amplitude: 1.0,
                    omega_rad_s: 2.0,
                    phase_rad: 1.234,
                },
                Sine {
                    amplitude: 0.5,
                    omega_rad_s: 20.0,
                    phase_rad: 0.0,
                },
                Sine {
                    amplitude: 0.3,
                    omega_rad_s: 3.0,
                    phase_rad: -0.5,
                },
            ],
            table: StageSeries::new(0.01, (0..201).map(|i| (i as f64).sqrt()).collect()),
        };
        let (h, n) = (0.01, 100);
        // The basis lacks omega = 3: that sine is computed directly, the others read.
        let basis = SineBasis::new(h, n, [2.0, 20.0, 2.0]).unwrap();
        let with = SignalTable::with_basis(&sig, h, n, Some(&basis));
        let without = sig.tabulate(h, n);
        let other_grid = SineBasis::new(h, n + 1, [2.0, 20.0]).unwrap();
        assert_eq!(
            SignalTable::with_basis(&sig, h, n, Some(&other_grid)),
            without
        );
        assert_eq!(with, without);
        // Point i is the smooth part's value at t_i plus the stored table value i.
        let smooth = Signal {
            table: None,
            ..sig.clone()
        };
        for (i, &v) in with.as_slice().iter().enumerate() {
            let expect = smooth.value(i as f64 * 0.005) + (i as f64).sqrt();
            assert_eq!(v.to_bits(), expect.to_bits(), "point {i}");
        }
        // A zero phase is exactly the plain sine; a non-zero one agrees with sin(wt + phase) to
        // rounding: the direct form rounds its argument (ulp(21.2) = 3.6e-15 at t = 9.99), so
        // 1e-14 is a few of those ulps.
        for t in [0.0, 0.37, 9.99] {
            let plain = Signal {
                offset: 0.0,
                sines: vec![sig.sines[1]],
                table: None,
            };
            assert_eq!(plain.value(t).to_bits(), (0.5 * (20.0 * t).sin()).to_bits());
            let s0 = sig.sines[0];
            let direct = s0.amplitude * (s0.omega_rad_s * t + s0.phase_rad).sin();
            let wt = s0.omega_rad_s * t;
            assert!((s0.term(wt.sin(), wt.cos()) - direct).abs() < 1e-14);
            assert!(
                (s0.slope_term(wt.sin(), wt.cos()) - 2.0 * (wt + s0.phase_rad).cos()).abs() < 3e-14
            );
        }
        assert!(SineBasis::new(1e-9, usize::MAX / 4, [1.0]).is_none());
    }
}
