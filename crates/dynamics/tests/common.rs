//! Test systems with known solutions, shared by the integration tests.
#![allow(
    dead_code,
    missing_docs,
    reason = "shared test helpers: each test binary uses a part"
)]

use tautline_dynamics::{Controller, Plant, SampledController, Stage, StageValues};

/// x' = -u(t - tau): with the feedthrough below, the DDE x'(t) = -x(t - tau).
pub struct NegDelayed;
impl Plant<1> for NegDelayed {
    fn rhs(&self, _s: Stage, _y: &[f64; 1], ud: f64) -> [f64; 1] {
        [-ud]
    }
}

/// u = x (no controller state).
pub struct Feedthrough;
impl Controller<1, 0> for Feedthrough {
    fn initial_state(&self, _y0: &[f64; 1]) -> [f64; 0] {
        []
    }
    fn rhs(&self, _s: Stage, _y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> [f64; 0] {
        []
    }
    fn output(&self, _t: f64, y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> f64 {
        y[0]
    }
    fn output_rate(&self, at: &StageValues<'_, 1, 0>) -> f64 {
        let StageValues { dy, .. } = *at;
        dy[0]
    }
}

/// x'' + 2 zeta omega x' + omega^2 x = omega^2 u(t - tau).
pub struct Oscillator {
    pub zeta: f64,
    pub omega: f64,
}
impl Plant<2> for Oscillator {
    fn rhs(&self, _s: Stage, y: &[f64; 2], ud: f64) -> [f64; 2] {
        let w2 = self.omega * self.omega;
        [
            y[1],
            -2.0 * self.zeta * self.omega * y[1] - w2 * y[0] + w2 * ud,
        ]
    }
}

impl Oscillator {
    fn wd(&self) -> f64 {
        self.omega * (1.0 - self.zeta * self.zeta).sqrt()
    }
    /// Response to u = 1 for t >= 0 (0 before), from rest, delayed by tau.
    pub fn step_response(&self, t: f64, tau: f64) -> f64 {
        let s = t - tau;
        if s <= 0.0 {
            return 0.0;
        }
        let (zw, wd) = (self.zeta * self.omega, self.wd());
        1.0 - (-zw * s).exp() * ((wd * s).cos() + zw / wd * (wd * s).sin())
    }
    /// Response to u = sin(big_omega t) for t >= 0 (0 before), from rest, delayed by tau.
    pub fn sine_response(&self, t: f64, tau: f64, big_omega: f64) -> f64 {
        let s = t - tau;
        if s <= 0.0 {
            return 0.0;
        }
        let w2 = self.omega * self.omega;
        let (zw, wd) = (self.zeta * self.omega, self.wd());
        let re = w2 - big_omega * big_omega;
        let im = 2.0 * zw * big_omega;
        let amp = w2 / (re * re + im * im).sqrt();
        let phi = im.atan2(re);
        let c1 = amp * phi.sin();
        let c2 = (zw * c1 - amp * big_omega * phi.cos()) / wd;
        amp * (big_omega * s - phi).sin()
            + (-zw * s).exp() * (c1 * (wd * s).cos() + c2 * (wd * s).sin())
    }
}

/// An open-loop input signal: a unit step or a sine starting at t = 0.
pub enum Signal {
    Step,
    Sine(f64),
}
impl<const NP: usize> Controller<NP, 0> for Signal {
    fn initial_state(&self, _y0: &[f64; NP]) -> [f64; 0] {
        []
    }
    fn rhs(&self, _s: Stage, _y: &[f64; NP], _xc: &[f64; 0], _w: f64) -> [f64; 0] {
        []
    }
    fn output(&self, t: f64, _y: &[f64; NP], _xc: &[f64; 0], _w: f64) -> f64 {
        match self {
            Signal::Step => 1.0,
            Signal::Sine(w) => (w * t).sin(),
        }
    }
    fn output_rate(&self, at: &StageValues<'_, NP, 0>) -> f64 {
        let StageValues { t, .. } = *at;
        match self {
            Signal::Step => 0.0,
            Signal::Sine(w) => w * (w * t).cos(),
        }
    }
}
impl<const NP: usize> SampledController<NP, 0> for Signal {
    fn initial_state(&self, _y0: &[f64; NP]) -> [f64; 0] {
        []
    }
    fn sample(&self, t: f64, _y: &[f64; NP], _xc: &mut [f64; 0], _w: f64, _p: f64) -> f64 {
        match self {
            Signal::Step => 1.0,
            Signal::Sine(w) => (w * t).sin(),
        }
    }
}

/// The paper's loop shape on x'' = -c v|v| + g(t) u(t - tau) + d(t):
/// lambda = e' + a e + b I - gamma W - u, u' = -gamma u + K lambda, I' = e, e = -x.
pub struct PaperPlant {
    pub c: f64,
}
impl Plant<2> for PaperPlant {
    fn rhs(&self, s: Stage, y: &[f64; 2], ud: f64) -> [f64; 2] {
        let t = s.t;
        let g = 1.0 + 0.2 * (5.0 * t).sin();
        let d = 7.0 + (2.0 * t).sin() + 0.5 * (20.0 * t).sin();
        [y[1], -self.c * y[1] * y[1].abs() + g * ud + d]
    }
}

pub struct Rtdc {
    pub a: f64,
    pub b: f64,
    pub gamma: f64,
    pub k: f64,
}
impl Controller<2, 2> for Rtdc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }
    fn decay_rates(&self) -> [f64; 2] {
        [0.0, self.gamma + self.k]
    }
    fn rhs(&self, _s: Stage, y: &[f64; 2], xc: &[f64; 2], w: f64) -> [f64; 2] {
        let e = -y[0];
        let lambda = -y[1] + self.a * e + self.b * xc[0] - self.gamma * w - xc[1];
        [e, -self.gamma * xc[1] + self.k * lambda]
    }
    fn output(&self, _t: f64, _y: &[f64; 2], xc: &[f64; 2], _w: f64) -> f64 {
        xc[1]
    }
    fn output_rate(&self, at: &StageValues<'_, 2, 2>) -> f64 {
        let StageValues { dxc, .. } = *at;
        dxc[1]
    }
}
