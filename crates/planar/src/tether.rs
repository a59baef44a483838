//! The cable's parameters that Table 1 does not print (axial stiffness, internal damping, segment
//! count, the winch) and the hover point, read from `fixtures/planar/tether.json` through the one
//! typed loader and validated once.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tautline_model::fixtures;
use tautline_model::format::significant;

use crate::error::PlanarError;

/// The most segments a cable may have (every segment is evaluated four times per sub-step).
pub const MAX_SEGMENTS: usize = 2000;

/// The longest cable (m) a run may use.
pub const MAX_CABLE_LENGTH_M: f64 = 10_000.0;

/// `fixtures/planar/tether.json` as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TetherParams {
    /// Axial stiffness `EA` (N).
    pub axial_stiffness_n: f64,
    /// Kelvin-Voigt internal damping `C` in `T = EA eps + C eps'` (N s).
    pub axial_damping_n_s: f64,
    /// Number of segments `N` of the lumped-mass cable.
    pub segments: usize,
    /// Time constant of the winch's first-order force actuator (s).
    pub winch_time_constant_s: f64,
    /// Inertia of drum and motor reflected to the cable (kg).
    pub winch_mass_kg: f64,
    /// Altitude of the hover point above the winch (m).
    pub hover_altitude_m: f64,
    /// Bandwidth of the altitude (lift) loop: the PID's triple pole (rad/s).
    pub altitude_bandwidth_rad_s: f64,
    /// Normal aerodynamic drag on the cable nodes on or off.
    pub cable_drag: bool,
    /// Where each number comes from.
    pub source: BTreeMap<String, String>,
}

impl TetherParams {
    /// Validates every field; `cable_length_m` is the unstretched length the run uses.
    pub fn check(&self, cable_length_m: f64) -> Result<Tether, PlanarError> {
        let pos = |field: &str, v: f64| -> Result<f64, PlanarError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(PlanarError::invalid(
                    field,
                    significant(v, 6),
                    "must be finite and > 0",
                ))
            }
        };
        let ea = pos("tether.axial_stiffness_n", self.axial_stiffness_n)?;
        if !(self.axial_damping_n_s.is_finite() && self.axial_damping_n_s >= 0.0) {
            return Err(PlanarError::invalid(
                "tether.axial_damping_n_s",
                significant(self.axial_damping_n_s, 6),
                "must be finite and >= 0",
            ));
        }
        if self.segments == 0 || self.segments > MAX_SEGMENTS {
            return Err(PlanarError::invalid(
                "tether.segments",
                self.segments,
                format!("must be in [1, {MAX_SEGMENTS}]"),
            ));
        }
        let tau_w = pos("tether.winch_time_constant_s", self.winch_time_constant_s)?;
        let m_w = pos("tether.winch_mass_kg", self.winch_mass_kg)?;
        let y_h = pos("tether.hover_altitude_m", self.hover_altitude_m)?;
        let bw = pos(
            "tether.altitude_bandwidth_rad_s",
            self.altitude_bandwidth_rad_s,
        )?;
        if !(cable_length_m.is_finite()
            && cable_length_m > 0.0
            && cable_length_m <= MAX_CABLE_LENGTH_M)
        {
            return Err(PlanarError::invalid(
                "cable_length_m",
                significant(cable_length_m, 6),
                format!("must be > 0 and <= {MAX_CABLE_LENGTH_M} m"),
            ));
        }
        if cable_length_m <= y_h {
            return Err(PlanarError::invalid(
                "cable_length_m",
                significant(cable_length_m, 6),
                format!(
                    "is too short to reach the hover point: it must exceed tether.hover_altitude_m = {} m",
                    significant(y_h, 6)
                ),
            ));
        }
        Ok(Tether {
            axial_stiffness_n: ea,
            axial_damping_n_s: self.axial_damping_n_s,
            segments: self.segments,
            winch_time_constant_s: tau_w,
            winch_mass_kg: m_w,
            hover_altitude_m: y_h,
            altitude_bandwidth_rad_s: bw,
            cable_drag: self.cable_drag,
            cable_length_m,
        })
    }
}

/// Validated cable and hover parameters (exists only through [`TetherParams::check`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tether {
    /// `EA` (N), > 0.
    pub axial_stiffness_n: f64,
    /// `C` (N s), >= 0.
    pub axial_damping_n_s: f64,
    /// Segments, in `[1, MAX_SEGMENTS]`.
    pub segments: usize,
    /// Winch actuator time constant (s).
    pub winch_time_constant_s: f64,
    /// Winch reflected mass (kg).
    pub winch_mass_kg: f64,
    /// Hover altitude (m).
    pub hover_altitude_m: f64,
    /// Altitude loop bandwidth (rad/s).
    pub altitude_bandwidth_rad_s: f64,
    /// Cable drag on or off.
    pub cable_drag: bool,
    /// Unstretched cable length (m), greater than the hover altitude.
    pub cable_length_m: f64,
}

/// `fixtures/planar/tether.json`.
pub fn default_tether_path() -> PathBuf {
    fixtures::fixtures_dir().join("planar").join("tether.json")
}

/// Loads a tether file through the typed fixture loader (errors name the file and the field).
pub fn load_tether(path: &Path) -> Result<TetherParams, PlanarError> {
    fixtures::load_json(path).map_err(|e| PlanarError::Setup(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> TetherParams {
        load_tether(&default_tether_path()).unwrap()
    }

    #[test]
    fn the_shipped_file_loads_and_checks() {
        let t = base().check(20.0).unwrap();
        assert_eq!(t.segments, 20);
        assert_eq!(t.axial_stiffness_n, 1e5);
        for k in [
            "axial_stiffness_n",
            "axial_damping_n_s",
            "segments",
            "winch_time_constant_s",
            "winch_mass_kg",
            "hover_altitude_m",
            "altitude_bandwidth_rad_s",
            "cable_drag",
        ] {
            assert!(base().source.contains_key(k), "no source for {k}");
        }
    }

    #[test]
    fn bad_values_name_field_and_value() {
        let mut p = base();
        p.segments = 0;
        let e = p.check(20.0).unwrap_err().to_string();
        assert_eq!(e, "field tether.segments = 0 must be in [1, 2000]");
        let mut p = base();
        p.axial_stiffness_n = 0.0;
        let e = p.check(20.0).unwrap_err().to_string();
        assert!(e.contains("tether.axial_stiffness_n = 0"), "{e}");
        p.axial_stiffness_n = -3.0;
        let e = p.check(20.0).unwrap_err().to_string();
        assert!(e.contains("tether.axial_stiffness_n = -3"), "{e}");
        let e = base().check(-5.0).unwrap_err().to_string();
        assert!(e.contains("cable_length_m = -5"), "{e}");
        let e = base().check(10.0).unwrap_err().to_string();
        assert!(e.contains("cable_length_m = 10 is too short"), "{e}");
        assert!(e.contains("hover_altitude_m = 12"), "{e}");
        let mut p = base();
        p.axial_damping_n_s = f64::NAN;
        assert!(
            p.check(20.0)
                .unwrap_err()
                .to_string()
                .contains("axial_damping_n_s = NaN")
        );
    }
}
