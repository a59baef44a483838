//! Table 1 of the paper ("UAV parameters"), with provenance, and its validated form.
//!
//! The file `fixtures/paper/table1.json` stores every value as an [`Entry`] with its symbol,
//! value, unit and source. [`Table1File::check`] verifies units and ranges once and returns the
//! plain-number [`Table1`] that the rest of the code uses.

use serde::{Deserialize, Serialize};

use crate::constants::GRAVITY_M_S2;
use crate::drag::CableDragForm;
use crate::error::{Checker, ValidationError, shown};

/// The largest value any Table 1 entry may take, in its SI unit: far above any UAV or cable, and
/// small enough that every product and square of Section 2's formulas stays finite (a lift of
/// 1e300 N would make `U1^2` infinite).
pub const MAX_TABLE1_VALUE: f64 = 1e12;

/// One tabulated quantity with its provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// The paper's symbol, e.g. `m_UAV`.
    pub symbol: String,
    /// The value in the unit below.
    pub value: f64,
    /// SI unit (`1` for dimensionless).
    pub unit: String,
    /// Where the number comes from (table, remark or equation).
    pub source: String,
}

/// Table 1 as stored on disk (`fixtures/paper/table1.json`), before validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1File {
    /// Mass of the UAV `m_UAV` (kg).
    pub uav_mass: Entry,
    /// Maximum length of the cable `l_max` (m).
    pub cable_max_length: Entry,
    /// Diameter of the cable `d` (m; the table prints 3 mm).
    pub cable_diameter: Entry,
    /// Linear density of the cable `mu` (kg/m).
    pub cable_linear_density: Entry,
    /// Atmospheric density `rho` (kg/m^3).
    pub air_density: Entry,
    /// Characteristic area of the UAV `S` (m^2).
    pub uav_area: Entry,
    /// Drag coefficient of the UAV `C_Dx` (dimensionless).
    pub uav_drag_coefficient: Entry,
    /// Drag coefficient of the cable `C_LDx` (dimensionless).
    pub cable_drag_coefficient: Entry,
    /// Maximum lift of the UAV `U1_bar` (N).
    pub uav_max_lift: Entry,
    /// Base wind speed of Remark 1 (m/s); not in Table 1 itself.
    pub reference_wind_speed: Entry,
}

/// Validated Table 1 in SI units. Obtain it only through [`Table1File::check`] (or
/// [`crate::fixtures::load_table1`]); it has no `Default` on purpose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table1 {
    /// Mass of the UAV (kg).
    pub uav_mass_kg: f64,
    /// Maximum (and, in Remark 1, actual) cable length (m).
    pub cable_max_length_m: f64,
    /// Cable diameter (m).
    pub cable_diameter_m: f64,
    /// Cable linear density (kg/m).
    pub cable_linear_density_kg_m: f64,
    /// Air density (kg/m^3).
    pub air_density_kg_m3: f64,
    /// UAV characteristic (drag) area (m^2).
    pub uav_area_m2: f64,
    /// UAV drag coefficient.
    pub uav_drag_coefficient: f64,
    /// Cable drag coefficient.
    pub cable_drag_coefficient: f64,
    /// Maximum rotor lift (N).
    pub uav_max_lift_n: f64,
    /// Remark 1's base wind speed (m/s).
    pub reference_wind_speed_m_s: f64,
}

impl Table1File {
    /// Validates units and ranges; `context` names the file in error messages.
    ///
    /// Checks: every value finite; masses, lengths, diameter, densities, area, coefficients and
    /// lift > 0; wind speed >= 0; the unit of each entry is the expected SI unit; and the
    /// maximum lift exceeds the weight `m g0` (otherwise the UAV cannot hover and eq. (1) has no
    /// critical pitch).
    pub fn check(&self, context: &str) -> Result<Table1, ValidationError> {
        let c = Checker::new(context);
        let entry = |name: &str, e: &Entry, unit: &str| -> Result<f64, ValidationError> {
            if e.unit != unit {
                return Err(c.fail(
                    &format!("{name}.unit"),
                    format!("{:?}", e.unit),
                    format!("must be {unit:?}"),
                ));
            }
            c.non_empty(&format!("{name}.source"), &e.source)?;
            c.finite(&format!("{name}.value"), e.value)
        };
        let positive = |name: &str, e: &Entry, unit: &str| -> Result<f64, ValidationError> {
            let v = entry(name, e, unit)?;
            c.positive(&format!("{name}.value"), v)?;
            if v > MAX_TABLE1_VALUE {
                return Err(c.fail(
                    &format!("{name}.value"),
                    shown(v),
                    format!("must be <= {MAX_TABLE1_VALUE:e} (in {unit})"),
                ));
            }
            Ok(v)
        };
        let t = Table1 {
            uav_mass_kg: positive("uav_mass", &self.uav_mass, "kg")?,
            cable_max_length_m: positive("cable_max_length", &self.cable_max_length, "m")?,
            cable_diameter_m: positive("cable_diameter", &self.cable_diameter, "m")?,
            cable_linear_density_kg_m: positive(
                "cable_linear_density",
                &self.cable_linear_density,
                "kg/m",
            )?,
            air_density_kg_m3: positive("air_density", &self.air_density, "kg/m^3")?,
            uav_area_m2: positive("uav_area", &self.uav_area, "m^2")?,
            uav_drag_coefficient: positive(
                "uav_drag_coefficient",
                &self.uav_drag_coefficient,
                "1",
            )?,
            cable_drag_coefficient: positive(
                "cable_drag_coefficient",
                &self.cable_drag_coefficient,
                "1",
            )?,
            uav_max_lift_n: positive("uav_max_lift", &self.uav_max_lift, "N")?,
            reference_wind_speed_m_s: {
                let v = entry("reference_wind_speed", &self.reference_wind_speed, "m/s")?;
                c.non_negative("reference_wind_speed.value", v)?;
                if v > MAX_TABLE1_VALUE {
                    return Err(c.fail(
                        "reference_wind_speed.value",
                        shown(v),
                        format!("must be <= {MAX_TABLE1_VALUE:e} (in m/s)"),
                    ));
                }
                v
            },
        };
        let weight = t.weight_n();
        if t.uav_max_lift_n <= weight {
            return Err(c.fail(
                "uav_max_lift.value",
                t.uav_max_lift_n,
                format!("must exceed the weight m_UAV g0 = {weight} N"),
            ));
        }
        Ok(t)
    }
}

impl Table1 {
    /// UAV weight `G = m_UAV g0` (N), with `g0` = [`GRAVITY_M_S2`]. Section 2.
    pub fn weight_n(&self) -> f64 {
        self.uav_mass_kg * GRAVITY_M_S2
    }

    /// Weight of the full cable `mu l_max g0` (N). Remark 1 (about 2.45 N).
    pub fn cable_weight_n(&self) -> f64 {
        self.cable_linear_density_kg_m * self.cable_max_length_m * GRAVITY_M_S2
    }

    /// Projected area of the full cable seen by a horizontal wind when the cable is vertical,
    /// `d l_max` (m^2). This is the area that reproduces Remark 1's 2.12 N.
    pub fn cable_projected_area_m2(&self) -> f64 {
        self.cable_diameter_m * self.cable_max_length_m
    }

    /// Horizontal drag on the full cable at wind speed `wind_m_s` (N), Remark 1:
    /// `F = k C_LDx rho v^2 d l_max` with `k` set by `form` (see [`CableDragForm`]).
    pub fn cable_drag_n(&self, wind_m_s: f64, form: CableDragForm) -> f64 {
        form.factor()
            * self.cable_drag_coefficient
            * self.air_density_kg_m3
            * wind_m_s
            * wind_m_s
            * self.cable_projected_area_m2()
    }

    /// `c = C_Dx rho S / (2 m)` (1/m), the drag constant of eq. (4).
    pub fn drag_c_per_m(&self) -> f64 {
        crate::drag::drag_c_per_m(
            self.uav_drag_coefficient,
            self.air_density_kg_m3,
            self.uav_area_m2,
            self.uav_mass_kg,
        )
    }
}
