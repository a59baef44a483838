//! The cable's parameters that Table 1 does not print (axial stiffness, internal damping, segment
//! count, the winch) and the hover point, read from `fixtures/planar/tether.json` through the one
//! typed loader and validated once.
//!
//! Precedence, lowest first: the tether file (`fixtures/planar/tether.json`, or the one `--tether
//! FILE` names), then the scenario's optional `tether` section field by field
//! ([`TetherParams::overridden_by`]), then the command-line flags `--segments` and
//! `--cable-length`. The file is the base set of a tether; the scenario describes the experiment,
//! so a value it states is never silently replaced by a file; a flag is the most specific choice.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_model::scenario::{MAX_TETHER_SEGMENTS, Scenario, TetherSection};

use crate::error::PlanarError;

/// The most segments a cable may have (every segment is evaluated four times per sub-step).
pub const MAX_SEGMENTS: usize = MAX_TETHER_SEGMENTS;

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
    /// These parameters with every field the scenario's `tether` section states put in their
    /// place (the section's source replaces the file's for those fields, or says that the value
    /// comes from the scenario); `section` `None` or empty returns them unchanged.
    pub fn overridden_by(&self, scenario_name: &str, section: Option<&TetherSection>) -> Self {
        let mut p = self.clone();
        let Some(t) = section else {
            return p;
        };
        let mut mark = |field: &str, given: bool| {
            if given {
                let text = t.source.get(field).cloned().unwrap_or_else(|| {
                    format!("scenario {scenario_name}: tether.{field} (no source given)")
                });
                p.source.insert(field.to_owned(), text);
            }
        };
        mark("axial_stiffness_n", t.axial_stiffness_n.is_some());
        mark("axial_damping_n_s", t.axial_damping_n_s.is_some());
        mark("segments", t.segments.is_some());
        mark("winch_time_constant_s", t.winch_time_constant_s.is_some());
        mark("winch_mass_kg", t.winch_mass_kg.is_some());
        mark("hover_altitude_m", t.hover_altitude_m.is_some());
        mark(
            "altitude_bandwidth_rad_s",
            t.altitude_bandwidth_rad_s.is_some(),
        );
        mark("cable_drag", t.cable_drag.is_some());
        p.axial_stiffness_n = t.axial_stiffness_n.unwrap_or(p.axial_stiffness_n);
        p.axial_damping_n_s = t.axial_damping_n_s.unwrap_or(p.axial_damping_n_s);
        p.segments = t.segments.unwrap_or(p.segments);
        p.winch_time_constant_s = t.winch_time_constant_s.unwrap_or(p.winch_time_constant_s);
        p.winch_mass_kg = t.winch_mass_kg.unwrap_or(p.winch_mass_kg);
        p.hover_altitude_m = t.hover_altitude_m.unwrap_or(p.hover_altitude_m);
        p.altitude_bandwidth_rad_s = t
            .altitude_bandwidth_rad_s
            .unwrap_or(p.altitude_bandwidth_rad_s);
        p.cable_drag = t.cable_drag.unwrap_or(p.cable_drag);
        p
    }

    /// [`Self::overridden_by`] with the scenario's own section.
    pub fn for_scenario(&self, scenario: &Scenario) -> Self {
        self.overridden_by(&scenario.name, scenario.tether.as_ref())
    }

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
    use tautline_model::fixtures::load_scenario;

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

    #[test]
    fn a_scenario_section_overrides_field_by_field() {
        let file = base();
        // No section: unchanged, sources included.
        let s = load_scenario("cable-20m").unwrap();
        assert!(s.tether.is_none());
        assert_eq!(file.for_scenario(&s), file);
        let section = TetherSection {
            axial_stiffness_n: Some(3.1e3),
            segments: Some(8),
            cable_drag: Some(false),
            source: BTreeMap::from([(
                "axial_stiffness_n".to_owned(),
                "a compliant tether".to_owned(),
            )]),
            ..TetherSection::default()
        };
        let p = file.overridden_by("x", Some(&section));
        assert_eq!(p.axial_stiffness_n, 3.1e3);
        assert_eq!(p.segments, 8);
        assert!(!p.cable_drag);
        assert_eq!(p.axial_damping_n_s, file.axial_damping_n_s);
        assert_eq!(p.hover_altitude_m, file.hover_altitude_m);
        assert_eq!(p.source["axial_stiffness_n"], "a compliant tether");
        assert_eq!(
            p.source["segments"],
            "scenario x: tether.segments (no source given)"
        );
        assert_eq!(
            p.source["axial_damping_n_s"],
            file.source["axial_damping_n_s"]
        );
        // The same numbers as a tether file give the same validated tether.
        let mut as_file = file.clone();
        as_file.axial_stiffness_n = 3.1e3;
        as_file.segments = 8;
        as_file.cable_drag = false;
        assert_eq!(p.check(20.0).unwrap(), as_file.check(20.0).unwrap());
        // An empty section changes nothing.
        assert_eq!(
            file.overridden_by("x", Some(&TetherSection::default())),
            file
        );
    }
}
