//! Prints the feasibility verdict of (14)-(17) over the HHO box for a few tau_max, and the
//! analysis of one RTDC and one RC loop.
//!
//! `cargo run -p tautline-stability --example feasibility`
#![allow(missing_docs, reason = "an example binary")]

use tautline_stability::guub::{GainBox, feasibility};
use tautline_stability::{LinearLoop, RootOptions, analyse};

#[path = "../tests/common/worked.rs"]
mod worked;
use worked::{DELAYS, RC, RTDC, paper_settings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for tau_max_s in [0.05, 0.2, 1.0, 2.0] {
        let s = paper_settings(tau_max_s).check()?;
        let t = std::time::Instant::now();
        let f = feasibility(&GainBox::paper_rtdc(), &s)?;
        println!(
            "tau_max {tau_max_s}: satisfiable {} best_min_margin {:.4} at {:?} margins {:?}; min_total_violation {:.4} at {:?}; certificate {:?}; {} evals in {:.2?}",
            f.satisfiable,
            f.best_min_margin,
            f.best_min_margin_at,
            f.best_margins,
            f.min_total_violation,
            f.min_total_violation_at,
            f.analytic,
            f.evaluations,
            t.elapsed()
        );
    }
    for c in [RTDC, RC] {
        let lp = LinearLoop::new(c, DELAYS, 1.0)?;
        let r = analyse(&lp, &RootOptions::default(), None)?;
        println!(
            "{}: abscissa {:.6} stable {} delay margin {:?} s at {:?} rad/s; rightmost {:?}",
            r.controller,
            r.spectral_abscissa,
            r.stable,
            r.delay_margin_s,
            r.crossing_frequency_rad_s,
            &r.rightmost_roots[..4]
        );
    }
    Ok(())
}
