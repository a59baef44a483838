//! Prints the feasibility verdict of (14)-(17) over the HHO box for a few tau_max, and the
//! analysis of one RTDC and one RC loop.
//!
//! `cargo run -p tautline-stability --example feasibility`
#![allow(missing_docs, reason = "an example binary")]

use tautline_stability::guub::{GainBox, GuubSettings, feasibility};
use tautline_stability::{
    LinearLoop, LoopDelays, LoopGains, RcGains, RootOptions, RtdcGains, analyse,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for tau_max_s in [0.05, 0.2, 1.0, 2.0] {
        let s = GuubSettings {
            mu1: 1.0,
            mu2: 1.0,
            eta: 10.0,
            tau_hat_s: tau_max_s,
            t_max_s: 10.0,
            g_lo: 0.8,
            g_hi: 1.2,
            tau_max_s,
        }
        .check()?;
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
    let d = LoopDelays {
        tau_s: 0.1,
        tau_max_s: 0.2,
    };
    for c in [
        LoopGains::Rtdc(RtdcGains {
            alpha: 1.0,
            beta: 0.2,
            gamma: 1.0,
            k: 2.0,
        }),
        LoopGains::Rc(RcGains {
            kp: 1.0,
            ki: 0.2,
            kd: 1.5,
            k1: 1.0,
            k2: 0.05,
        }),
    ] {
        let lp = LinearLoop::new(c, d, 1.0)?;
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
