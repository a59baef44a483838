//! The time grid t_n = n h and the delay specification.

use crate::DynamicsError;

/// Relative tolerance, in units of one step, under which a time is taken to lie on the grid.
pub const GRID_SNAP: f64 = 1e-9;

/// Returns `Some(n)` if `t` lies on the grid `n h` within [`GRID_SNAP`] steps.
pub fn on_grid(t: f64, h: f64) -> Option<i64> {
    let r = t / h;
    let n = r.round();
    if (r - n).abs() <= GRID_SNAP * n.abs().max(1.0) {
        Some(n as i64)
    } else {
        None
    }
}

/// A validated fixed-step grid: step `h` (s) and a horizon of `n_steps` whole steps.
///
/// Times are computed as `n * h`, never by accumulating `h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeGrid {
    h: f64,
    n_steps: usize,
}

impl TimeGrid {
    /// Builds a grid from a step and a horizon (both in seconds).
    ///
    /// Errors: non-finite or non-positive `h`; negative or non-finite horizon; a horizon that is not a
    /// whole number of steps.
    pub fn new(h: f64, horizon: f64) -> Result<Self, DynamicsError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(DynamicsError::BadStep { h });
        }
        if !(horizon.is_finite() && horizon >= 0.0) {
            return Err(DynamicsError::BadHorizon { horizon });
        }
        let ratio = horizon / h;
        if ratio > 1e12 {
            return Err(DynamicsError::TooManySteps { steps: ratio });
        }
        match on_grid(horizon, h) {
            Some(n) if n >= 0 => Ok(Self {
                h,
                n_steps: n as usize,
            }),
            _ => Err(DynamicsError::HorizonNotWhole { horizon, h, ratio }),
        }
    }

    /// Builds a grid of `n_steps` steps of size `h`.
    pub fn with_steps(h: f64, n_steps: usize) -> Result<Self, DynamicsError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(DynamicsError::BadStep { h });
        }
        Ok(Self { h, n_steps })
    }

    /// The step h, in seconds.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The number of steps.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The horizon `n_steps * h`, in seconds.
    pub fn horizon(&self) -> f64 {
        self.n_steps as f64 * self.h
    }

    /// The time of node n, `n * h`.
    pub fn t(&self, n: usize) -> f64 {
        n as f64 * self.h
    }
}

/// The plant's input delay `tau` and the bound `tau_max` known to the controller (paper Assumption 4),
/// validated against a step `h`: `h <= tau <= tau_max` (within [`GRID_SNAP`] of a step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delays {
    tau: f64,
    tau_max: f64,
}

impl Delays {
    /// Validates `0 < tau <= tau_max`, `tau_max >= h` and `tau >= h` (all in seconds). Delays
    /// shorter than one step are refused ([`DynamicsError::DelayBelowStep`]), not supported.
    pub fn new(tau: f64, tau_max: f64, h: f64) -> Result<Self, DynamicsError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(DynamicsError::BadStep { h });
        }
        if !(tau.is_finite() && tau > 0.0) {
            return Err(DynamicsError::BadDelay { tau });
        }
        if !(tau_max.is_finite() && tau_max > 0.0) {
            return Err(DynamicsError::BadDelayBound { tau_max });
        }
        if tau > tau_max * (1.0 + 1e-12) {
            return Err(DynamicsError::DelayAboveBound { tau, tau_max });
        }
        if tau_max < h * (1.0 - GRID_SNAP) {
            return Err(DynamicsError::DelayBoundBelowStep { tau_max, h });
        }
        if tau < h * (1.0 - GRID_SNAP) {
            return Err(DynamicsError::DelayBelowStep { tau, h });
        }
        Ok(Self { tau, tau_max })
    }

    /// The plant's input delay tau, in seconds.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The bound tau_max, in seconds: the length of the sliding window.
    pub fn tau_max(&self) -> f64 {
        self.tau_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_accepts_whole_horizons() {
        let g = TimeGrid::new(1e-3, 10.0).unwrap();
        assert_eq!(g.n_steps(), 10_000);
        assert_eq!(g.t(10_000), 10.0);
        assert_eq!(TimeGrid::new(0.1, 0.3).unwrap().n_steps(), 3);
    }

    #[test]
    fn grid_rejects_bad_input() {
        assert!(matches!(
            TimeGrid::new(0.0, 1.0),
            Err(DynamicsError::BadStep { .. })
        ));
        assert!(matches!(
            TimeGrid::new(f64::NAN, 1.0),
            Err(DynamicsError::BadStep { .. })
        ));
        assert!(matches!(
            TimeGrid::new(-1e-3, 1.0),
            Err(DynamicsError::BadStep { .. })
        ));
        assert!(matches!(
            TimeGrid::new(1e-3, -1.0),
            Err(DynamicsError::BadHorizon { .. })
        ));
        assert!(matches!(
            TimeGrid::new(1e-3, f64::INFINITY),
            Err(DynamicsError::BadHorizon { .. })
        ));
        let e = TimeGrid::new(0.3, 1.0).unwrap_err();
        assert!(matches!(e, DynamicsError::HorizonNotWhole { .. }));
        assert!(e.to_string().contains("horizon = 1"), "{e}");
    }

    #[test]
    fn delays_are_validated() {
        assert!(Delays::new(0.5, 1.0, 1e-3).is_ok());
        assert!(Delays::new(1.0, 1.0, 1e-3).is_ok());
        assert!(matches!(
            Delays::new(0.0, 1.0, 1e-3),
            Err(DynamicsError::BadDelay { .. })
        ));
        assert!(matches!(
            Delays::new(-0.1, 1.0, 1e-3),
            Err(DynamicsError::BadDelay { .. })
        ));
        assert!(matches!(
            Delays::new(1.5, 1.0, 1e-3),
            Err(DynamicsError::DelayAboveBound { .. })
        ));
        assert!(matches!(
            Delays::new(1e-4, 5e-4, 1e-3),
            Err(DynamicsError::DelayBoundBelowStep { .. })
        ));
        assert!(matches!(
            Delays::new(0.5, f64::NAN, 1e-3),
            Err(DynamicsError::BadDelayBound { .. })
        ));
    }
}
