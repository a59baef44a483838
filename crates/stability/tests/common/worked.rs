//! The worked loops of docs/math.md chapter 4 and the paper's GUUB settings, shared by the
//! tests (through `common`) and by the examples and benches (included by `#[path]`).
#![allow(dead_code, reason = "each binary uses a part")]

use tautline_stability::guub::GuubSettings;
use tautline_stability::{LinearLoop, LoopDelays, LoopGains, RcGains, RtdcGains};

/// The worked loops' delays: tau = 0.1 s, tau_max = 0.2 s.
pub const DELAYS: LoopDelays = LoopDelays {
    tau_s: 0.1,
    tau_max_s: 0.2,
};

/// The worked RTDC: alpha = 1, beta = 0.2, gamma = 1, K = 2.
pub const RTDC: LoopGains = LoopGains::Rtdc(RtdcGains {
    alpha: 1.0,
    beta: 0.2,
    gamma: 1.0,
    k: 2.0,
});

/// The worked RC: Kp = 1, Ki = 0.2, Kd = 1.5, K1 = 1, K2 = 0.05.
pub const RC: LoopGains = LoopGains::Rc(RcGains {
    kp: 1.0,
    ki: 0.2,
    kd: 1.5,
    k1: 1.0,
    k2: 0.05,
});

/// `gains` at [`DELAYS`] and g0 = 1.
pub fn worked(gains: LoopGains) -> LinearLoop {
    LinearLoop::new(gains, DELAYS, 1.0).unwrap()
}

/// The paper's GUUB settings (mu1 = mu2 = 1, eta = 10, T = 10 s, g in [0.8, 1.2]) with
/// tau_hat = tau_max = `tau_max_s`.
pub fn paper_settings(tau_max_s: f64) -> GuubSettings {
    GuubSettings {
        mu1: 1.0,
        mu2: 1.0,
        eta: 10.0,
        tau_hat_s: tau_max_s,
        t_max_s: 10.0,
        g_lo: 0.8,
        g_hi: 1.2,
        tau_max_s,
    }
}
