//! One-call analysis of a linearised loop: rightmost roots (checked with `N` and `2N` nodes),
//! spectral abscissa, delay margin, and for RTDC the GUUB conditions. The serialised field names of
//! [`StabilityReport`] are a contract with the CLI (`tautline stability --json`).

use crate::complex::C64;
use crate::dde::{RootOptions, Spectrum};
use crate::error::StabilityError;
use crate::guub::{self, GuubReport, ValidGuubSettings};
use crate::loops::LinearLoop;
use serde::Serialize;

/// A loop is reported stable when its spectral abscissa is below `-STABILITY_TOL` (1/s).
pub const STABILITY_TOL: f64 = 1e-9;

/// One root with its checks.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RootDetail {
    /// Real part (1/s).
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// Hadamard-normalised `|det Delta(s)|` of the state-space DDE.
    pub det_residual: f64,
    /// `|chi(s)| / sum |terms|` of the closed-loop characteristic equation (docs/math.md).
    pub char_residual: f64,
}

/// Convergence check of the collocation.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Convergence {
    /// Nodes `N` of the first pass.
    pub nodes: usize,
    /// Spectral abscissa from the `N`-node pass.
    pub abscissa_n: f64,
    /// Spectral abscissa from the `2N`-node pass.
    pub abscissa_2n: f64,
}

/// The full report. JSON keys `rightmost_roots`, `spectral_abscissa`, `stable`, `delay_margin_s`,
/// `crossing_frequency_rad_s`, `guub` are a contract.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityReport {
    /// `"rtdc"` or `"rc"`.
    pub controller: &'static str,
    /// Rightmost confirmed roots `[re, im]`, rightmost first.
    pub rightmost_roots: Vec<[f64; 2]>,
    /// Largest real part of the loop's roots (1/s).
    pub spectral_abscissa: f64,
    /// `spectral_abscissa < -STABILITY_TOL`.
    pub stable: bool,
    /// Smallest `tau >= 0` (tau_max held) with a root on the imaginary axis (s), if any.
    pub delay_margin_s: Option<f64>,
    /// Frequency of that crossing (rad/s).
    pub crossing_frequency_rad_s: Option<f64>,
    /// The largest delay at or below the loop's true tau (tau_max held) with a root on the
    /// imaginary axis (s), if any ([`crate::dde::LinearDde::crossings_around`]).
    pub crossing_below_s: Option<f64>,
    /// The smallest delay above the loop's true tau with a root on the imaginary axis (s), if
    /// any: for a stable loop, the delay up to which it stays stable.
    pub crossing_above_s: Option<f64>,
    /// Theorem 1 for RTDC (None for RC, or when no settings were given).
    pub guub: Option<GuubReport>,
    /// The roots with their residuals.
    pub roots: Vec<RootDetail>,
    /// Collocation eigenvalues removed as window bookkeeping (RTDC: the `s = 0` of `W`).
    pub bookkeeping_roots_removed: Vec<[f64; 2]>,
    /// `N` vs `2N`.
    pub convergence: Convergence,
    /// The loop analysed.
    pub input: LinearLoop,
}

fn merge(a: &Spectrum, b: &Spectrum, max_roots: usize) -> Vec<C64> {
    let mut all: Vec<C64> = Vec::new();
    for r in a.roots.iter().chain(b.roots.iter()) {
        if !all
            .iter()
            .any(|z| (*z - r.s).abs() <= 1e-7 * (1.0 + r.s.abs()))
        {
            all.push(r.s);
        }
    }
    all.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    all.truncate(max_roots);
    all
}

/// What a loop's delay crossings mean, in words, with `digits` decimals: `first_s`, `below_s` and
/// `above_s` are [`StabilityReport`]'s `delay_margin_s` (the smallest `tau >= 0` with a root on
/// the imaginary axis), `crossing_below_s` and `crossing_above_s`, and `tau_s` the true delay
/// (tau_max held throughout).
///
/// A stable loop's margin is `crossing_above_s`: no root crosses between `crossing_below_s` (or 0)
/// and it, so the loop stays stable on that interval. When a crossing lies below the true delay the
/// loop is stable only in a window of delays, and the text says so. An unstable loop has no margin.
#[must_use]
pub fn describe_delay_margin(
    stable: bool,
    first_s: Option<f64>,
    below_s: Option<f64>,
    above_s: Option<f64>,
    tau_s: f64,
    digits: usize,
) -> String {
    let d = digits;
    if !stable {
        // A crossing at the true delay itself: the loop is on the boundary there, and which side
        // of it is unstable is not known from the crossings alone.
        if below_s.is_some_and(|a| (a - tau_s).abs() <= 1e-9 * tau_s.max(1.0)) {
            return format!(
                "none: a root sits on the imaginary axis at the true {tau_s:.d$} s (the loop is marginal there)"
            );
        }
        // The nearest crossings bound the interval of delays on which the loop stays unstable;
        // the smallest crossing at any delay is added when it is not one of them.
        let near = match (below_s, above_s) {
            (Some(a), Some(b)) => format!(
                "; the nearest delays with a root on the imaginary axis are {a:.d$} s below and {b:.d$} s above, so it is unstable for every tau in between"
            ),
            (Some(a), None) => format!(
                "; the nearest delay with a root on the imaginary axis is {a:.d$} s below, none above, so it is unstable for every tau above {a:.d$} s"
            ),
            (None, Some(b)) => format!(
                "; no root crosses the imaginary axis below it, so it is unstable for every tau from 0 up to {b:.d$} s, where a root next reaches the axis"
            ),
            (None, None) => String::new(),
        };
        return match first_s {
            Some(m) if below_s != Some(m) && above_s != Some(m) => format!(
                "none: unstable at the true {tau_s:.d$} s{near} (the smallest delay with a root on the axis is {m:.d$} s)"
            ),
            Some(_) => format!("none: unstable at the true {tau_s:.d$} s{near}"),
            None => format!("none: unstable at the true {tau_s:.d$} s and at every delay"),
        };
    }
    // The extra delay the loop takes, as a share of the true delay.
    let share = |b: f64| {
        if tau_s > 0.0 {
            format!(", +{:.0}%", 100.0 * (b - tau_s) / tau_s)
        } else {
            String::new()
        }
    };
    match (below_s, above_s) {
        (None, Some(b)) => {
            format!(
                "stable for tau < {b:.d$} s (true {tau_s:.d$} s{})",
                share(b)
            )
        }
        (None, None) => {
            format!("stable for every delay (no crossing found; true {tau_s:.d$} s)")
        }
        (Some(a), Some(b)) => format!(
            "stable only for tau in ({a:.d$}, {b:.d$}) s (true {tau_s:.d$} s{})",
            share(b)
        ),
        (Some(a), None) => {
            format!("stable for every tau above {a:.d$} s, not below it (true {tau_s:.d$} s)")
        }
    }
}

/// Spectral abscissa of the loop with one collocation pass (fast path for tuners and maps).
///
/// # Errors
/// As [`crate::dde::LinearDde::rightmost_roots`].
pub fn spectral_abscissa(lp: &LinearLoop, opts: &RootOptions) -> Result<f64, StabilityError> {
    Ok(lp.dde()?.rightmost_roots(opts)?.spectral_abscissa())
}

/// Full analysis of one loop.
///
/// # Errors
/// Root computation failures, or invalid GUUB gains (RTDC).
pub fn analyse(
    lp: &LinearLoop,
    opts: &RootOptions,
    guub_settings: Option<&ValidGuubSettings>,
) -> Result<StabilityReport, StabilityError> {
    let dde = lp.dde()?;
    let sp1 = dde.rightmost_roots(opts)?;
    let opts2 = RootOptions {
        nodes: 2 * opts.nodes,
        ..*opts
    };
    let sp2 = dde.rightmost_roots(&opts2)?;
    let roots = merge(&sp1, &sp2, opts.max_roots);
    let spectral_abscissa = roots.first().map_or(f64::NEG_INFINITY, |z| z.re);
    let margin = dde.delay_margin(0, lp.omega_max())?;
    let (crossing_below_s, crossing_above_s) =
        dde.crossings_around(0, lp.omega_max(), lp.delays.tau_s)?;
    let guub = match (lp.controller.rtdc(), guub_settings) {
        (Some(g), Some(s)) => Some(guub::evaluate(g, s)?),
        _ => None,
    };
    Ok(StabilityReport {
        controller: lp.controller.name(),
        rightmost_roots: roots.iter().map(|z| [z.re, z.im]).collect(),
        spectral_abscissa,
        stable: spectral_abscissa < -STABILITY_TOL,
        delay_margin_s: margin.map(|c| c.delay_s),
        crossing_frequency_rad_s: margin.map(|c| c.omega_rad_s),
        crossing_below_s,
        crossing_above_s,
        guub,
        roots: roots
            .iter()
            .map(|&z| RootDetail {
                re: z.re,
                im: z.im,
                det_residual: dde.relative_residual(z),
                char_residual: lp.char_residual(z),
            })
            .collect(),
        bookkeeping_roots_removed: sp1.removed.iter().map(|z| [z.re, z.im]).collect(),
        convergence: Convergence {
            nodes: opts.nodes,
            abscissa_n: sp1.spectral_abscissa(),
            abscissa_2n: sp2.spectral_abscissa(),
        },
        input: *lp,
    })
}

#[cfg(test)]
mod tests {
    use super::describe_delay_margin;

    #[test]
    fn a_delay_margin_is_the_next_crossing_above_the_true_delay_of_a_stable_loop() {
        let f = describe_delay_margin;
        assert_eq!(
            f(true, Some(0.75), None, Some(0.75), 0.5, 4),
            "stable for tau < 0.7500 s (true 0.5000 s, +50%)"
        );
        assert_eq!(
            f(true, Some(0.103), None, Some(0.103), 0.1, 2),
            "stable for tau < 0.10 s (true 0.10 s, +3%)"
        );
        assert_eq!(
            f(true, Some(0.75), None, Some(0.75), 0.0, 2),
            "stable for tau < 0.75 s (true 0.00 s)"
        );
        // A crossing below the true delay: stable in a window only.
        assert_eq!(
            f(true, Some(0.149), Some(0.40), Some(0.57), 0.5, 3),
            "stable only for tau in (0.400, 0.570) s (true 0.500 s, +14%)"
        );
        assert!(
            f(true, Some(0.2), Some(0.3), None, 0.5, 4).starts_with("stable for every tau above")
        );
        assert!(f(true, None, None, None, 0.5, 4).starts_with("stable for every delay"));
        // An unstable loop has no margin, whatever its crossings.
        for cell in [
            f(false, Some(0.0053), None, Some(0.0053), 0.1, 4),
            f(false, Some(1.94), None, Some(1.94), 0.1, 4),
            f(false, Some(0.05), Some(0.05), Some(0.3), 0.1, 4),
            f(false, None, None, None, 0.1, 4),
        ] {
            assert!(
                cell.starts_with("none: unstable at the true 0.1000 s"),
                "{cell}"
            );
        }
        // A crossing at the true delay: marginal, no interval claimed.
        assert_eq!(
            f(false, Some(0.5), Some(0.5), Some(0.9), 0.5, 4),
            "none: a root sits on the imaginary axis at the true 0.5000 s (the loop is marginal there)"
        );
        // Unstable from 0 up to the next crossing.
        assert_eq!(
            f(false, Some(1.94), None, Some(1.94), 0.1, 4),
            "none: unstable at the true 0.1000 s; no root crosses the imaginary axis below it, so it is unstable for every tau from 0 up to 1.9400 s, where a root next reaches the axis"
        );
        // Between two crossings, with a smaller one further down (table2.rc's shape).
        assert_eq!(
            f(false, Some(0.0106), Some(0.463), Some(3.04), 0.5, 4),
            "none: unstable at the true 0.5000 s; the nearest delays with a root on the imaginary axis are 0.4630 s below and 3.0400 s above, so it is unstable for every tau in between (the smallest delay with a root on the axis is 0.0106 s)"
        );
        assert!(
            f(false, Some(0.05), Some(0.05), None, 0.1, 4)
                .ends_with("none above, so it is unstable for every tau above 0.0500 s")
        );
    }
}
