//! Uncertainty in a scenario: the optional `uncertainty` section of a scenario file, its
//! validation, and the draw of one realised (fully nominal) scenario per sample index.
//!
//! * [`UncertaintyParams`] is the section as parsed: `samples` (optional), `quantities` (a map
//!   from the path of a scenario number to its [`Distribution`]) and `gust` (an optional
//!   [`GustParams`], the Dryden longitudinal turbulence of MIL-F-8785C / MIL-HDBK-1797).
//! * [`Uncertainty`] is the section validated once, against the nominal scenario, by
//!   [`super::ScenarioParams::check`]: every range finite and ordered, the delay range
//!   inside `[time.step_s, controller_knowledge.tau_max_s]`, the coupling positive over every
//!   combination of its ranges, masses and drag coefficients positive, every nominal value inside
//!   its range.
//! * [`super::Scenario::sample`] draws sample `k` of seed `s`: each quantity from its
//!   own keyed random stream ([`stream`]), so sample `k` is the same numbers whatever else is
//!   drawn, in whatever order, by whatever controller or thread (common random numbers).
//!
//! A file without the section is nominal and its scenario is unchanged. `docs/math.md`, section
//! "Uncertainty and gusts", gives the equations; the schema table is in the crate docs.

use std::fmt;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{INITIAL_STATE_BOUND, MAX_DISTURBANCE_COMPONENTS, ScenarioParams};
use crate::drag::DragForm;
use crate::error::{Checker, ValidationError, shown};

/// The most values a `list` distribution may hold.
pub const MAX_LIST_VALUES: usize = 1024;

/// The largest `uncertainty.samples` a file may ask for.
pub const MAX_SAMPLES: u64 = 1_000_000;

/// The largest Dryden gust intensity `sigma` (m/s): MIL-HDBK-1797's severe low-altitude
/// turbulence is about 7 m/s and thunderstorm gusts reach about 30 m/s. Unbounded, a checked
/// section could realise a gust table past `f64` at an ordinary mass (a property test found
/// `sigma = 2.9e271`); a mass near 0 can still overflow it, and that realisation's error names
/// the sample and the seed.
pub const MAX_GUST_SIGMA_M_S: f64 = 100.0;

/// The largest airspeed `V` (m/s) of the gust model: the speed of sound at sea level.
pub const MAX_AIRSPEED_M_S: f64 = 343.0;

/// The most steps a scenario with a gust may have: the realised gust is a table of `2 N + 1`
/// values (16 bytes a step; 256 MiB at this limit, which is above what the evaluator's memory
/// budget lets a plant tabulate anyway), allocated by [`super::Scenario::sample`].
pub const MAX_GUST_STEPS: usize = 1 << 24;

/// Name of the disturbance component a realised Dryden gust is added as.
pub const GUST_COMPONENT: &str = "gust";

/// The stream name of the gust's white noise (see [`stream_id`]).
pub const GUST_STREAM: &str = "uncertainty.gust";

/// The 16 bytes that end every stream key: they set these streams apart from any other ChaCha20
/// use of the same seed.
const KEY_TAG: &[u8; 16] = b"tautline/unc/v1\0";

/// The `uncertainty` section of a scenario file, as parsed (unknown fields rejected).
///
/// ```json
/// "uncertainty": {
///   "samples": 16,
///   "quantities": {
///     "plant.delay_s": { "uniform": [0.05, 0.2] },
///     "plant.mass_kg": { "normal": { "mean": 1.4, "sd": 0.07, "lo": 1.26, "hi": 1.54 } },
///     "coupling.offset": { "list": [0.9, 1.0, 1.1] },
///     "disturbance.components[0].sines[*].phase_rad": { "uniform": [0.0, 6.283185307179586] }
///   },
///   "gust": { "dryden": { "sigma_m_s": 2.77, "length_m": 116.0, "airspeed_m_s": 6.0 } }
/// }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyParams {
    /// Number of samples `M` a robust evaluation should draw (optional; in `[1, 1e6]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// The uncertain numbers: path of the field in the scenario file -> distribution.
    #[serde(default)]
    pub quantities: Quantities,
    /// A stochastic gust added to the disturbance (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gust: Option<GustParams>,
}

/// One uncertain number: how it is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform on `[lo, hi]` (`lo == hi` is the point `lo`).
    Uniform([f64; 2]),
    /// Normal `(mean, sd)` truncated to `[lo, hi]` (`sd = 0` is the point `mean`).
    Normal(TruncatedNormal),
    /// One of the listed values, each with the same probability.
    List(Vec<f64>),
}

/// Parameters of [`Distribution::Normal`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruncatedNormal {
    /// Mean of the untruncated normal, inside `[lo, hi]`.
    pub mean: f64,
    /// Standard deviation of the untruncated normal, >= 0.
    pub sd: f64,
    /// Lower truncation bound.
    pub lo: f64,
    /// Upper truncation bound, >= `lo`.
    pub hi: f64,
}

/// The uncertain quantities of a file: `path -> distribution`, in file order. A path named twice
/// is refused when parsed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Quantities(pub Vec<(String, Distribution)>);

impl Serialize for Quantities {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Quantities {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Quantities;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from a scenario field's path to a distribution")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Quantities, A::Error> {
                let mut out: Vec<(String, Distribution)> = Vec::new();
                while let Some(key) = m.next_key::<String>()? {
                    if out.iter().any(|(k, _)| *k == key) {
                        return Err(serde::de::Error::custom(format!(
                            "the quantity {key:?} is given twice"
                        )));
                    }
                    let dist = m.next_value::<Distribution>()?;
                    out.push((key, dist));
                }
                Ok(Quantities(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// The stochastic gust model of the `gust` field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GustParams {
    /// Dryden longitudinal turbulence, MIL-F-8785C / MIL-HDBK-1797.
    Dryden(DrydenSpec),
}

/// How the gust velocity `u_g` becomes an acceleration on the UAV at rest (`docs/math.md` ch. 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GustMapping {
    /// The drag of the relative wind, kept quadratic: `f(-(W + u_g)) - f(-W)`, which is
    /// `c [(W + u_g)|W + u_g| - W^2]` for the signed drag: the push follows the sign of the real
    /// relative wind `W + u_g`. The default.
    #[default]
    Quadratic,
    /// The drag linearised about the mean wind: `-f'(-W) u_g = 2 c W u_g` (signed drag). It turns
    /// the push negative while the relative wind still blows downwind (at `u_g < -W/2` against
    /// the offset `c W^2`); kept for comparison (the scenario `unknown-delay-linear`).
    Linear,
}

/// The turbulence intensity of the low-altitude Dryden model (MIL-HDBK-1797 appendix A,
/// MIL-F-8785C s.3.7.3.2): `sigma_w = 0.1 W20` with `W20` the mean wind at 20 ft.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GustIntensity {
    /// `W20` is the scenario's mean wind `airspeed_m_s` referred from `altitude_m` to 20 ft by
    /// MIL-F-8785C's logarithmic profile (`z0 = 0.15 ft`). The default.
    #[default]
    FromMeanWind,
    /// `W20 = 15 kn` (MIL-HDBK-1797 light).
    Light,
    /// `W20 = 30 kn` (moderate).
    Moderate,
    /// `W20 = 45 kn` (severe).
    Severe,
}

/// Metres per foot.
const FT_M: f64 = 0.3048;
/// Metres per second per knot.
const KN_M_S: f64 = 1852.0 / 3600.0;
/// Surface roughness `z0` of MIL-F-8785C's wind profile `u(h) = W20 ln(h / z0) / ln(20 / z0)`
/// for Category C flight phases (terminal, near the ground), in ft.
pub const PROFILE_Z0_FT: f64 = 0.15;
/// The low-altitude Dryden model's altitude range, 10 ft to 1000 ft, in m.
pub const LOW_ALTITUDE_RANGE_M: [f64; 2] = [10.0 * FT_M, 1000.0 * FT_M];

impl GustIntensity {
    /// `W20` (m/s) of this intensity for a mean wind `mean_wind_m_s` at `altitude_m`.
    pub fn w20_m_s(self, mean_wind_m_s: f64, altitude_m: f64) -> f64 {
        match self {
            GustIntensity::FromMeanWind => {
                let h_ft = altitude_m / FT_M;
                mean_wind_m_s * (20.0 / PROFILE_Z0_FT).ln() / (h_ft / PROFILE_Z0_FT).ln()
            }
            GustIntensity::Light => 15.0 * KN_M_S,
            GustIntensity::Moderate => 30.0 * KN_M_S,
            GustIntensity::Severe => 45.0 * KN_M_S,
        }
    }

    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            GustIntensity::FromMeanWind => "from-mean-wind",
            GustIntensity::Light => "light",
            GustIntensity::Moderate => "moderate",
            GustIntensity::Severe => "severe",
        }
    }
}

/// The low-altitude Dryden model at `altitude_m` for `W20 = w20_m_s` (MIL-HDBK-1797 appendix A,
/// `h` in ft): `sigma_w = 0.1 W20`, `sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4`,
/// `L_u = h / (0.177 + 0.000823 h)^1.2`. Returns `(sigma_u` m/s, `L_u` m`)`.
pub fn low_altitude_dryden(w20_m_s: f64, altitude_m: f64) -> (f64, f64) {
    let h_ft = altitude_m / FT_M;
    let base = 0.177 + 0.000823 * h_ft;
    let sigma_w = 0.1 * w20_m_s;
    (sigma_w / base.powf(0.4), h_ft / base.powf(1.2) * FT_M)
}

/// The `dryden` gust as written in a file: the mean wind `W` (required), the spectrum either
/// given (`sigma_m_s`, `length_m`) or derived from the low-altitude model at `altitude_m`
/// (intensity `from-mean-wind` by default, or `light` / `moderate` / `severe`), and the mapping
/// to an acceleration (`quadratic` by default). Resolved by the section's check into a
/// [`Gust`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenSpec {
    /// The mean wind `W` (m/s), > 0, at the hovering UAV: it carries the frozen turbulence past it
    /// (Taylor, the filter's `V`) and the relative wind of the drag is `W + u_g`.
    pub airspeed_m_s: f64,
    /// Turbulence intensity `sigma_u` (m/s); absent: from the low-altitude model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m_s: Option<f64>,
    /// Scale length `L_u` (m); absent: from the low-altitude model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// The altitude (m) of the low-altitude model, in [10 ft, 1000 ft]; needed when `sigma_m_s`
    /// or `length_m` is absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude_m: Option<f64>,
    /// The intensity; only without `sigma_m_s` (default `from-mean-wind`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intensity: Option<GustIntensity>,
    /// The mapping to an acceleration (default `quadratic`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mapping: Option<GustMapping>,
    /// The spacing (s) of the gust velocity's draws: the exact AR(1) of the spectrum at this
    /// spacing, interpolated linearly onto the stage grid; a whole number of half-steps
    /// `time.step_s / 2`, at most the horizon (the half-step itself draws the exact process on
    /// the stage grid, no interpolation). Absent: the most whole half-steps within
    /// [`DEFAULT_GUST_KNOT_STEP_S`] and the horizon, at least one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knot_step_s: Option<f64>,
}

/// The default spacing of the gust velocity's draws (s): 10 ms. Against the exact process on
/// the stage grid, linear interpolation between exact draws `Delta` apart (correlation time
/// `T = L / V`) loses `(1 - phi) / 3` of the variance on average (`phi = exp(-Delta / T)`), has
/// an rms error `sigma sqrt(Delta / (2 T))` at mid-interval, and shapes the spectrum by
/// `sinc^4(omega Delta / 2)`: for `unknown-delay` (`T = 18 s`) 1.8e-4, 1.7 % of sigma, and 0.66 %
/// low at 20 rad/s (0.04 % at 5 rad/s), for 1/20 of the normals (docs/math.md ch. 9).
pub const DEFAULT_GUST_KNOT_STEP_S: f64 = 0.01;

/// A validated gust: its spectrum, its mapping, and where its intensity came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    /// The Dryden spectrum (sigma, L, and the mean wind `V = W`).
    pub dryden: DrydenParams,
    /// How `u_g` becomes an acceleration.
    pub mapping: GustMapping,
    /// The intensity and the `W20` (m/s) it was derived from, `None` when `sigma_m_s` was given.
    pub intensity: Option<(GustIntensity, f64)>,
    /// Stage points (half-steps) between the exact draws, >= 1 (1: the exact process on the
    /// stage grid).
    pub knot_stride: usize,
}

impl Gust {
    /// The acceleration (m/s^2) of gust velocity `u_g_m_s` on the UAV at rest, for the drag form
    /// `form` and constant `c_per_m` of the realisation: [`GustMapping::Quadratic`]
    /// `f(-(W + u_g)) - f(-W)` (exactly 0 at `u_g = 0`), [`GustMapping::Linear`] `k u_g` with
    /// `k = -f'(-W)`.
    pub fn accel(&self, form: DragForm, c_per_m: f64, u_g_m_s: f64) -> f64 {
        let w = self.dryden.airspeed_m_s;
        match self.mapping {
            GustMapping::Quadratic => form.accel(c_per_m, -(w + u_g_m_s)) - form.accel(c_per_m, -w),
            GustMapping::Linear => self.dryden.accel_gain(form, c_per_m) * u_g_m_s,
        }
    }
}

/// Dryden longitudinal turbulence `u_g` (MIL-F-8785C section 3.7.3.2, MIL-HDBK-1797 appendix A):
/// shaping filter `H(s) = sigma sqrt(2 L / (pi V)) / (1 + (L / V) s)` on unit white noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenParams {
    /// Turbulence intensity `sigma_u` (m/s), >= 0: the gust velocity's standard deviation.
    pub sigma_m_s: f64,
    /// Scale length `L_u` (m), > 0.
    pub length_m: f64,
    /// Airspeed `V` (m/s), > 0: the mean wind `W` past the hovering UAV, which both carries the
    /// frozen turbulence past it (Taylor) and is the relative wind's mean in the drag.
    pub airspeed_m_s: f64,
}

impl DrydenParams {
    /// Correlation time `L / V` (s).
    pub fn correlation_time_s(&self) -> f64 {
        self.length_m / self.airspeed_m_s
    }

    /// One-sided power spectral density (m^2/s^2 per rad/s) of the gust velocity at angular
    /// frequency `omega_rad_s >= 0`, MIL-F-8785C's form in temporal frequency:
    /// `Phi_u(omega) = sigma^2 (2 L / (pi V)) / (1 + (L omega / V)^2)`; its integral over
    /// `[0, inf)` is `sigma^2`.
    pub fn psd(&self, omega_rad_s: f64) -> f64 {
        let l_v = self.correlation_time_s();
        self.sigma_m_s.powi(2) * (2.0 * l_v / std::f64::consts::PI)
            / (1.0 + (l_v * omega_rad_s).powi(2))
    }

    /// Autocovariance `R(lag) = sigma^2 exp(-V |lag| / L)` (m^2/s^2), the Fourier pair of
    /// [`DrydenParams::psd`].
    pub fn autocovariance(&self, lag_s: f64) -> f64 {
        self.sigma_m_s.powi(2) * (-lag_s.abs() / self.correlation_time_s()).exp()
    }

    /// The exact one-step factor `phi = exp(-V dt / L)` of the filter sampled every `dt_s`.
    pub fn phi(&self, dt_s: f64) -> f64 {
        (-dt_s / self.correlation_time_s()).exp()
    }

    /// `n` samples of the gust velocity `u_g` (m/s), `dt_s` apart: the exact discretisation of
    /// the shaping filter, `x_{j+1} = phi x_j + sigma sqrt(1 - phi^2) w_{j+1}` with
    /// `phi = exp(-V dt / L)`, from the stationary start `x_0 = sigma w_0`; `w_j` standard normal
    /// from `rng`, one per sample in order. Every `x_j` is `N(0, sigma^2)` and
    /// `cov(x_j, x_{j+m}) = sigma^2 phi^m = R(m dt)`: no discretisation error.
    pub fn velocity_series<R: Rng + ?Sized>(&self, dt_s: f64, n: usize, rng: &mut R) -> Vec<f64> {
        let a = dt_s / self.correlation_time_s();
        let phi = (-a).exp();
        // 1 - phi^2 = -expm1(-2a), accurate when V dt / L is small.
        let drive = self.sigma_m_s * (-(-2.0 * a).exp_m1()).sqrt();
        let mut out = Vec::with_capacity(n);
        if n == 0 {
            return out;
        }
        let w0: f64 = rng.sample(StandardNormal);
        let mut x = self.sigma_m_s * w0;
        out.push(x);
        for _ in 1..n {
            let w: f64 = rng.sample(StandardNormal);
            x = phi * x + drive * w;
            out.push(x);
        }
        out
    }

    /// `n` values of the gust velocity `u_g` (m/s), `dt_s` apart, drawn exactly every `stride`
    /// values and interpolated linearly between: the draws are [`DrydenParams::velocity_series`]
    /// at `stride dt_s` (so the knots are the exact process at that spacing), value `j stride + r`
    /// is `x_j + (r / stride) (x_{j+1} - x_j)`. `stride = 1` is `velocity_series` itself, bit for
    /// bit. The error against the exact process at `dt_s`: [`DEFAULT_GUST_KNOT_STEP_S`].
    pub fn interpolated_series<R: Rng + ?Sized>(
        &self,
        dt_s: f64,
        stride: usize,
        n: usize,
        rng: &mut R,
    ) -> Vec<f64> {
        let stride = stride.max(1);
        if stride == 1 || n == 0 {
            return self.velocity_series(dt_s, n, rng);
        }
        let knots = self.velocity_series(stride as f64 * dt_s, (n - 1).div_ceil(stride) + 1, rng);
        let k = stride as f64;
        let weights: Vec<f64> = (0..stride).map(|r| r as f64 / k).collect();
        let mut out = Vec::with_capacity(n);
        for (j, pair) in knots.windows(2).enumerate() {
            let (a, b) = (pair[0], pair[1]);
            let take = stride.min(n - j * stride);
            out.push(a);
            out.extend(weights[1..take].iter().map(|&w| a + w * (b - a)));
        }
        if out.len() < n {
            out.push(knots[knots.len() - 1]);
        }
        out
    }

    /// Gain `k` (1/s) of the gust's acceleration `d_gust = k u_g`: the plant's drag acts on the
    /// velocity relative to the air, `f(v - W)`, with wind `W = V + u_g` (`+x` downwind); at rest
    /// (`v = 0`) and linearised about the mean wind `V`, `d f(v - W) / d W = -f'(-V)`. For the
    /// signed drag `-c v|v|` this is `2 c V`; for the literal `-c v^2` it is `-2 c V`.
    pub fn accel_gain(&self, form: DragForm, c_per_m: f64) -> f64 {
        -form.daccel_dv(c_per_m, -self.airspeed_m_s)
    }
}

/// A scenario number that can be uncertain, with its indices resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Target {
    /// `plant.delay_s`.
    DelayS,
    /// `plant.mass_kg`.
    MassKg,
    /// `plant.drag_coefficient`.
    DragCoefficient,
    /// `initial.x0_m`.
    X0M,
    /// `coupling.offset`.
    CouplingOffset,
    /// `coupling.sines[sine].amplitude`.
    CouplingAmplitude {
        /// Index of the sine.
        sine: usize,
    },
    /// `disturbance.components[component].offset`.
    DisturbanceOffset {
        /// Index of the component.
        component: usize,
    },
    /// `disturbance.components[component].sines[sine].amplitude`.
    DisturbanceAmplitude {
        /// Index of the component.
        component: usize,
        /// Index of the sine.
        sine: usize,
    },
    /// `disturbance.components[component].sines[sine].phase_rad`.
    DisturbancePhase {
        /// Index of the component.
        component: usize,
        /// Index of the sine.
        sine: usize,
    },
}

impl Target {
    /// The field's path in the scenario file, e.g. `disturbance.components[0].sines[1].phase_rad`.
    pub fn path(&self) -> String {
        match *self {
            Target::DelayS => "plant.delay_s".to_owned(),
            Target::MassKg => "plant.mass_kg".to_owned(),
            Target::DragCoefficient => "plant.drag_coefficient".to_owned(),
            Target::X0M => "initial.x0_m".to_owned(),
            Target::CouplingOffset => "coupling.offset".to_owned(),
            Target::CouplingAmplitude { sine } => format!("coupling.sines[{sine}].amplitude"),
            Target::DisturbanceOffset { component } => {
                format!("disturbance.components[{component}].offset")
            }
            Target::DisturbanceAmplitude { component, sine } => {
                format!("disturbance.components[{component}].sines[{sine}].amplitude")
            }
            Target::DisturbancePhase { component, sine } => {
                format!("disturbance.components[{component}].sines[{sine}].phase_rad")
            }
        }
    }

    /// The value in `p` (the nominal value in a file, the drawn one in a realisation; the
    /// indices were checked against the same scenario, so a realisation of it has them too).
    pub fn value(&self, p: &ScenarioParams) -> f64 {
        match *self {
            Target::DelayS => p.plant.delay_s,
            Target::MassKg => p.plant.mass_kg,
            Target::DragCoefficient => p.plant.drag_coefficient,
            Target::X0M => p.initial.x0_m,
            Target::CouplingOffset => p.coupling.offset,
            Target::CouplingAmplitude { sine } => p.coupling.sines[sine].amplitude,
            Target::DisturbanceOffset { component } => p.disturbance.components[component].offset,
            Target::DisturbanceAmplitude { component, sine } => {
                p.disturbance.components[component].sines[sine].amplitude
            }
            Target::DisturbancePhase { component, sine } => {
                p.disturbance.components[component].sines[sine].phase_rad
            }
        }
    }

    /// Writes `v` into `p` (the indices were checked against the same scenario).
    fn set(&self, p: &mut ScenarioParams, v: f64) {
        match *self {
            Target::DelayS => p.plant.delay_s = v,
            Target::MassKg => p.plant.mass_kg = v,
            Target::DragCoefficient => p.plant.drag_coefficient = v,
            Target::X0M => p.initial.x0_m = v,
            Target::CouplingOffset => p.coupling.offset = v,
            Target::CouplingAmplitude { sine } => p.coupling.sines[sine].amplitude = v,
            Target::DisturbanceOffset { component } => {
                p.disturbance.components[component].offset = v
            }
            Target::DisturbanceAmplitude { component, sine } => {
                p.disturbance.components[component].sines[sine].amplitude = v
            }
            Target::DisturbancePhase { component, sine } => {
                p.disturbance.components[component].sines[sine].phase_rad = v
            }
        }
    }
}

/// The paths `uncertainty.quantities` accepts, as error messages list them.
const SUPPORTED: &str = "plant.delay_s, plant.mass_kg, plant.drag_coefficient, initial.x0_m, \
coupling.offset, coupling.sines[J].amplitude, disturbance.components[I].offset, \
disturbance.components[I].sines[J].amplitude, disturbance.components[I].sines[J].phase_rad \
(J a sine index or * for every sine, each drawn on its own)";

/// A sine selector of a path: one index or every sine (`[*]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sel {
    One(usize),
    All,
}

/// What a key names before its sine selector is expanded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pattern {
    Fixed(Target),
    CouplingAmplitude(Sel),
    DisturbanceAmplitude(usize, Sel),
    DisturbancePhase(usize, Sel),
}

/// The pattern a key names ([`crate::field_path::FieldPath`]: `disturbance.components[0].offset`
/// and `disturbance.components.0.offset` are one key), `None` for a field no quantity may draw.
fn parse_key(key: &str) -> Option<Pattern> {
    use crate::field_path::{FieldPath, Segment};
    let path = FieldPath::parse(key).ok()?;
    let sel = |s: &Segment| match s {
        Segment::Index(i) => Some(Sel::One(*i)),
        Segment::All => Some(Sel::All),
        Segment::Key(_) => None,
    };
    let keys: Vec<Option<&str>> = path
        .segments()
        .iter()
        .map(|s| match s {
            Segment::Key(k) => Some(k.as_str()),
            _ => None,
        })
        .collect();
    let seg = path.segments();
    match keys.as_slice() {
        [Some("plant"), Some("delay_s")] => Some(Pattern::Fixed(Target::DelayS)),
        [Some("plant"), Some("mass_kg")] => Some(Pattern::Fixed(Target::MassKg)),
        [Some("plant"), Some("drag_coefficient")] => Some(Pattern::Fixed(Target::DragCoefficient)),
        [Some("initial"), Some("x0_m")] => Some(Pattern::Fixed(Target::X0M)),
        [Some("coupling"), Some("offset")] => Some(Pattern::Fixed(Target::CouplingOffset)),
        [Some("coupling"), Some("sines"), None, Some("amplitude")] => {
            Some(Pattern::CouplingAmplitude(sel(&seg[2])?))
        }
        [Some("disturbance"), Some("components"), None, rest @ ..] => {
            let Some(Sel::One(i)) = sel(&seg[2]) else {
                return None;
            };
            match rest {
                [Some("offset")] => {
                    Some(Pattern::Fixed(Target::DisturbanceOffset { component: i }))
                }
                [Some("sines"), None, Some("amplitude")] => {
                    Some(Pattern::DisturbanceAmplitude(i, sel(&seg[4])?))
                }
                [Some("sines"), None, Some("phase_rad")] => {
                    Some(Pattern::DisturbancePhase(i, sel(&seg[4])?))
                }
                _ => None,
            }
        }
        _ => None,
    }
}

/// The 64-bit FNV-1a hash of `name`: the ChaCha20 stream number of a quantity (its canonical
/// path, [`Target::path`]) or of the gust ([`GUST_STREAM`]). Stable across platforms and
/// releases, so a stream never depends on which other quantities the file lists.
pub fn stream_id(name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The random stream of quantity `stream` in sample `index` of seed `seed`: ChaCha20 keyed by
/// `seed` (8 bytes, little endian), `index` (8 bytes, little endian) and a fixed 16-byte tag, on
/// stream (nonce) `stream`. ChaCha20 is counter based: the stream is a pure function of
/// `(seed, index, stream)`, whatever was drawn before, by whom, in which thread.
pub fn stream(seed: u64, index: u64, stream: u64) -> ChaCha20Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&index.to_le_bytes());
    key[16..].copy_from_slice(KEY_TAG);
    let mut rng = ChaCha20Rng::from_seed(key);
    rng.set_stream(stream);
    rng
}

/// Standard normal CDF `Phi(x) = erfc(-x / sqrt 2) / 2`.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Inverse standard normal CDF for `p` in `(0, 1)`: Acklam's rational approximation (relative
/// error < 1.2e-9) refined by one Halley step on `Phi(x) - p` (then within a few ulp of the
/// exact quantile where `Phi` is computed to full precision). `-inf` for `p <= 0`, `+inf` for
/// `p >= 1`, NaN for NaN.
pub fn normal_quantile(p: f64) -> f64 {
    if p.is_nan() {
        return f64::NAN;
    }
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let x = if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    };
    // Halley: e = Phi(x) - p, u = e sqrt(2 pi) exp(x^2 / 2), x -= u / (1 + x u / 2).
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    let refined = x - u / (1.0 + 0.5 * x * u);
    if refined.is_finite() { refined } else { x }
}

impl Distribution {
    /// The smallest and largest value it can draw.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Distribution::Uniform([lo, hi]) => (*lo, *hi),
            Distribution::Normal(n) => (n.lo, n.hi),
            Distribution::List(v) => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }

    /// Checks the distribution's own numbers; `field` names it in errors.
    fn check(&self, c: &Checker, field: &str) -> Result<(), ValidationError> {
        let ordered = |lo: f64, hi: f64, what: &str| -> Result<(), ValidationError> {
            let f = format!("{field}.{what}");
            let text = format!("[{}, {}]", shown(lo), shown(hi));
            if !lo.is_finite() || !hi.is_finite() {
                return Err(c.fail(&f, text, "must have finite bounds"));
            }
            if hi < lo {
                return Err(c.fail(&f, text, "must satisfy lo <= hi"));
            }
            if !(hi - lo).is_finite() {
                return Err(c.fail(&f, text, "must have a finite width hi - lo"));
            }
            Ok(())
        };
        match self {
            Distribution::Uniform([lo, hi]) => ordered(*lo, *hi, "uniform"),
            Distribution::Normal(n) => {
                c.finite(&format!("{field}.normal.mean"), n.mean)?;
                c.non_negative(&format!("{field}.normal.sd"), n.sd)?;
                ordered(n.lo, n.hi, "normal.[lo, hi]")?;
                if n.mean < n.lo || n.mean > n.hi {
                    return Err(c.fail(
                        &format!("{field}.normal.mean"),
                        shown(n.mean),
                        format!("must lie in [lo, hi] = [{}, {}]", shown(n.lo), shown(n.hi)),
                    ));
                }
                Ok(())
            }
            Distribution::List(v) => {
                if v.is_empty() {
                    return Err(c.fail(&format!("{field}.list"), "[]", "must not be empty"));
                }
                if v.len() > MAX_LIST_VALUES {
                    return Err(c.fail(
                        &format!("{field}.list"),
                        format!("{} values", v.len()),
                        format!("must have at most {MAX_LIST_VALUES} values"),
                    ));
                }
                for (i, &x) in v.iter().enumerate() {
                    c.finite(&format!("{field}.list[{i}]"), x)?;
                }
                let (lo, hi) = self.support();
                ordered(lo, hi, "list")
            }
        }
    }

    /// One draw from `rng` (a checked distribution). Uniform: `lo + (hi - lo) r` with `r` in
    /// `[0, 1)` (53 bits); normal: the inverse CDF at a uniform point of `[Phi(a), Phi(b)]`,
    /// `a = (lo - mean) / sd`, `b = (hi - mean) / sd`, clamped to `[lo, hi]` against rounding
    /// (one uniform per draw, monotone in it); list: an index uniform on `0..len` (unbiased).
    /// Point distributions (`lo == hi`, `sd == 0`, one value) return their point exactly. An
    /// unchecked distribution never panics (an empty list draws NaN, which `check` refuses).
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Distribution::Uniform([lo, hi]) => {
                let r: f64 = rng.random();
                // max/min, not clamp: no panic even on an unchecked `lo > hi`.
                (lo + (hi - lo) * r).max(*lo).min(*hi)
            }
            Distribution::Normal(n) => {
                let r: f64 = rng.random();
                if n.sd == 0.0 {
                    return n.mean;
                }
                let pa = normal_cdf((n.lo - n.mean) / n.sd);
                let pb = normal_cdf((n.hi - n.mean) / n.sd);
                let p = pa + (pb - pa) * r;
                let x = n.mean + n.sd * normal_quantile(p);
                if x.is_nan() {
                    n.mean
                } else {
                    x.clamp(n.lo, n.hi)
                }
            }
            Distribution::List(v) if v.is_empty() => f64::NAN,
            Distribution::List(v) => v[rng.random_range(0..v.len())],
        }
    }
}

/// One uncertain scenario number, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The number it sets.
    pub target: Target,
    /// The key it was given under in the file (`[*]` keys give one quantity per sine).
    pub key: String,
    /// How it is drawn.
    pub distribution: Distribution,
    /// Its random stream, [`stream_id`] of [`Target::path`].
    pub stream: u64,
}

/// The `uncertainty` section, validated against its scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertainty {
    samples: Option<u64>,
    quantities: Vec<Quantity>,
    gust: Option<Gust>,
}

impl Uncertainty {
    /// The number of samples `M` the file asks for (`None` when it does not say).
    pub fn samples(&self) -> Option<u64> {
        self.samples
    }

    /// The uncertain numbers, in file order (a `[*]` key expanded in sine order).
    pub fn quantities(&self) -> &[Quantity] {
        &self.quantities
    }

    /// The Dryden gust's spectrum, if any.
    pub fn gust(&self) -> Option<&DrydenParams> {
        self.gust.as_ref().map(|g| &g.dryden)
    }

    /// The gust with its mapping and intensity, if any.
    pub fn gust_model(&self) -> Option<&Gust> {
        self.gust.as_ref()
    }

    /// The quantity that sets `target`, if it is uncertain.
    pub fn quantity(&self, target: Target) -> Option<&Quantity> {
        self.quantities.iter().find(|q| q.target == target)
    }

    /// `p` with every quantity drawn for sample `index` of `seed` (uncertainty removed), and the
    /// gust's acceleration on the stage grid of `p` (points `h / 2` apart, `2 N + 1` of them),
    /// if there is a gust. The gust's gain uses the drawn mass and drag coefficient.
    pub(crate) fn realise(
        &self,
        p: &ScenarioParams,
        n_steps: usize,
        index: u64,
        seed: u64,
    ) -> (ScenarioParams, Option<Vec<f64>>) {
        let mut out = p.clone();
        out.uncertainty = None;
        for q in &self.quantities {
            let mut v = q.distribution.draw(&mut stream(seed, index, q.stream));
            if q.target == Target::DelayS {
                v = snap_delay(&q.distribution, v, out.time.step_s);
            }
            q.target.set(&mut out, v);
        }
        let gust = self.gust.map(|g| {
            let (form, c) = (out.plant.drag_form, out.plant.c_per_m());
            let mut rng = stream(seed, index, stream_id(GUST_STREAM));
            let mut u = g.dryden.interpolated_series(
                0.5 * out.time.step_s,
                g.knot_stride,
                2 * n_steps + 1,
                &mut rng,
            );
            match g.mapping {
                // The linearised push: `k u_g` with the one gain.
                GustMapping::Linear => {
                    let k = g.dryden.accel_gain(form, c);
                    for x in &mut u {
                        *x *= k;
                    }
                }
                GustMapping::Quadratic => {
                    // Gust::accel with the mean wind's drag computed once (the same value).
                    let w = g.dryden.airspeed_m_s;
                    let base = form.accel(c, -w);
                    match form {
                        DragForm::Signed => {
                            for x in &mut u {
                                *x = DragForm::Signed.accel(c, -(w + *x)) - base;
                            }
                        }
                        DragForm::Literal => {
                            for x in &mut u {
                                *x = DragForm::Literal.accel(c, -(w + *x)) - base;
                            }
                        }
                    }
                }
            }
            u
        });
        (out, gust)
    }
}

/// A drawn plant delay moved to the step grid (the lane kernel simulates whole-step delays): the
/// nearest multiple `k h` of the step inside the distribution's support, or the draw itself when it
/// is on the grid already (within the grid tolerance of `dynamics`, 1e-9 steps), when the
/// distribution is a list (explicit values are kept) or when its support is one point (nothing is
/// drawn). Validation ensures a continuous support holds a multiple of the step. The draw `r`
/// stays uniform, so a uniform delay on `[lo, hi]` becomes the uniform law on the grid points
/// of `(lo - h/2, hi + h/2)` clipped to `[lo, hi]` (the end points carry half weight when they
/// are multiples of `h`).
pub fn snap_delay(dist: &Distribution, v: f64, step_s: f64) -> f64 {
    let (lo, hi) = dist.support();
    if matches!(dist, Distribution::List(_)) || lo == hi || !v.is_finite() {
        return v;
    }
    let r = v / step_s;
    let k = r.round();
    if (r - k).abs() <= 1e-9 * k.abs().max(1.0) {
        return v;
    }
    let mut t = k * step_s;
    if t > hi {
        t = (k - 1.0) * step_s;
    }
    if t < lo {
        t = (k + 1.0) * step_s;
    }
    // A support narrower than a step whose ends passed validation by the grid tolerance: the end
    // on the grid (the draw itself if neither is).
    if t < lo || t > hi {
        let on = |x: f64| {
            let r = x / step_s;
            (r - r.round()).abs() <= 1e-9 * r.round().abs().max(1.0)
        };
        return if on(lo) {
            lo
        } else if on(hi) {
            hi
        } else {
            v
        };
    }
    t
}

/// The spectrum of a `dryden` section: the given `sigma_m_s` and `length_m`, or the low-altitude
/// model's at `altitude_m` for the intensity's `W20`; every field checked and named under `f`.
fn resolve_dryden(
    c: &Checker,
    f: &str,
    spec: &DrydenSpec,
) -> Result<DrydenParams, ValidationError> {
    c.positive(&format!("{f}.airspeed_m_s"), spec.airspeed_m_s)?;
    if spec.airspeed_m_s > MAX_AIRSPEED_M_S {
        return Err(c.fail(
            &format!("{f}.airspeed_m_s"),
            shown(spec.airspeed_m_s),
            format!(
                "must be at most {} (a physical bound of the gust model)",
                shown(MAX_AIRSPEED_M_S)
            ),
        ));
    }
    if spec.sigma_m_s.is_some()
        && let Some(i) = spec.intensity
    {
        return Err(c.fail(
            &format!("{f}.intensity"),
            format!("{:?}", i.name()),
            "is given with sigma_m_s; give one of them",
        ));
    }
    let altitude = match spec.altitude_m {
        Some(h) => {
            c.positive(&format!("{f}.altitude_m"), h)?;
            let [lo, hi] = LOW_ALTITUDE_RANGE_M;
            if !(lo..=hi).contains(&h) {
                return Err(c.fail(
                    &format!("{f}.altitude_m"),
                    shown(h),
                    format!(
                        "must be in [{}, {}] m (10 ft to 1000 ft, the low-altitude model's range)",
                        shown(lo),
                        shown(hi)
                    ),
                ));
            }
            Some(h)
        }
        None => None,
    };
    let derived = match altitude {
        Some(h) => {
            let i = spec.intensity.unwrap_or_default();
            Some(low_altitude_dryden(i.w20_m_s(spec.airspeed_m_s, h), h))
        }
        None if spec.sigma_m_s.is_none() || spec.length_m.is_none() => {
            let missing = if spec.sigma_m_s.is_none() {
                "sigma_m_s"
            } else {
                "length_m"
            };
            return Err(c.fail(
                &format!("{f}.altitude_m"),
                "absent",
                format!(
                    "is needed when {missing} is absent (the low-altitude model derives it at that altitude)"
                ),
            ));
        }
        None => None,
    };
    let sigma = match spec.sigma_m_s {
        Some(s) => c.non_negative(&format!("{f}.sigma_m_s"), s)?,
        None => derived.map_or(f64::NAN, |d| d.0),
    };
    let length = match spec.length_m {
        Some(l) => c.positive(&format!("{f}.length_m"), l)?,
        None => derived.map_or(f64::NAN, |d| d.1),
    };
    if sigma > MAX_GUST_SIGMA_M_S {
        return Err(c.fail(
            &format!("{f}.sigma_m_s"),
            shown(sigma),
            format!(
                "must be at most {} (a physical bound of the gust model)",
                shown(MAX_GUST_SIGMA_M_S)
            ),
        ));
    }
    Ok(DrydenParams {
        sigma_m_s: sigma,
        length_m: length,
        airspeed_m_s: spec.airspeed_m_s,
    })
}

/// `knot_step_s` as a whole number of stage points (half-steps) of `p`'s grid, within the horizon.
fn knot_stride(
    c: &Checker,
    f: &str,
    spec: &DrydenSpec,
    p: &ScenarioParams,
) -> Result<usize, ValidationError> {
    let field = format!("{f}.knot_step_s");
    let half = 0.5 * p.time.step_s;
    let Some(d) = spec.knot_step_s else {
        // Absent: the most whole half-steps within the default spacing and the horizon, at
        // least one (a grid whose half-step exceeds 10 ms draws on the stage grid itself).
        let within = DEFAULT_GUST_KNOT_STEP_S.min(p.time.horizon_s);
        return Ok(((within / half * (1.0 + 1e-9)).floor() as usize).max(1));
    };
    c.positive(&field, d)?;
    let k = (d / half).round();
    if (d / half - k).abs() > 1e-9 * k.max(1.0) || k < 1.0 {
        return Err(c.fail(
            &field,
            shown(d),
            format!(
                "must be a whole number of half-steps time.step_s / 2 = {} s",
                shown(half)
            ),
        ));
    }
    if d > p.time.horizon_s {
        return Err(c.fail(
            &field,
            shown(d),
            format!(
                "must be at most time.horizon_s = {}",
                shown(p.time.horizon_s)
            ),
        ));
    }
    Ok(k as usize)
}

/// The `gust` field validated against the nominal scenario `p` of `n_steps` steps: the spectrum
/// resolved ([`resolve_dryden`]), its correlation time finite, room for its table and its
/// disturbance component; fields named `uncertainty.gust...`.
fn check_gust(
    c: &Checker,
    gust: Option<GustParams>,
    p: &ScenarioParams,
    n_steps: usize,
) -> Result<Option<Gust>, ValidationError> {
    Ok(match gust {
        None => None,
        Some(GustParams::Dryden(spec)) => {
            let f = "uncertainty.gust.dryden";
            let g = resolve_dryden(c, f, &spec)?;
            let tc = g.correlation_time_s();
            if !tc.is_finite() || tc <= 0.0 {
                return Err(c.fail(
                    &format!("{f}.length_m"),
                    shown(g.length_m),
                    format!(
                        "gives a correlation time length_m / airspeed_m_s = {} s; it must be finite and > 0",
                        shown(tc)
                    ),
                ));
            }
            if n_steps > MAX_GUST_STEPS {
                return Err(c.fail(
                    "uncertainty.gust",
                    format!("{n_steps} steps"),
                    format!(
                        "needs a table of 2 N + 1 points; time.horizon_s / time.step_s must be at most {MAX_GUST_STEPS} steps with a gust"
                    ),
                ));
            }
            if p.disturbance.components.len() >= MAX_DISTURBANCE_COMPONENTS {
                return Err(c.fail(
                    "uncertainty.gust",
                    format!("{} components", p.disturbance.components.len()),
                    format!(
                        "needs room for its own component: disturbance.components must have at most {} with a gust",
                        MAX_DISTURBANCE_COMPONENTS - 1
                    ),
                ));
            }
            if p.disturbance.component(GUST_COMPONENT).is_some() {
                return Err(c.fail(
                    "uncertainty.gust",
                    format!("{GUST_COMPONENT:?}"),
                    format!(
                        "is added as the component {GUST_COMPONENT:?}; no other component may have that name"
                    ),
                ));
            }
            let knot_stride = knot_stride(c, f, &spec, p)?;
            Some(Gust {
                dryden: g,
                knot_stride,
                mapping: spec.mapping.unwrap_or_default(),
                intensity: (spec.sigma_m_s.is_none()).then(|| {
                    let i = spec.intensity.unwrap_or_default();
                    (
                        i,
                        i.w20_m_s(g.airspeed_m_s, spec.altitude_m.unwrap_or(f64::NAN)),
                    )
                }),
            })
        }
    })
}

/// The nominal scenario the section is checked against: `p` itself already checked, `step` its
/// `time.step_s`, `tau_max` its `controller_knowledge.tau_max_s`.
#[derive(Clone, Copy)]
struct Nominal<'a> {
    p: &'a ScenarioParams,
    step: f64,
    tau_max: f64,
}

/// `uncertainty.samples`, when given, is in `[1, MAX_SAMPLES]`.
fn check_samples(c: &Checker, samples: Option<u64>) -> Result<(), ValidationError> {
    if let Some(m) = samples
        && !(1..=MAX_SAMPLES).contains(&m)
    {
        return Err(c.fail(
            "uncertainty.samples",
            m,
            format!("must be in [1, {MAX_SAMPLES}]"),
        ));
    }
    Ok(())
}

/// The targets the key `key` (field `field`) names on the scenario `p`, a `[*]` selector
/// expanded in sine order; an error for a component or a sine the scenario does not have.
fn targets_of(
    c: &Checker,
    p: &ScenarioParams,
    field: &str,
    key: &str,
    pattern: Pattern,
) -> Result<Vec<Target>, ValidationError> {
    let n_comp = p.disturbance.components.len();
    let component = |i: usize| {
        if i < n_comp {
            Ok(&p.disturbance.components[i])
        } else {
            Err(c.fail(
                field,
                format!("{key:?}"),
                format!("names component {i}; the scenario has {n_comp}"),
            ))
        }
    };
    let sines = |n: usize, sel: Sel| -> Result<Vec<usize>, ValidationError> {
        match sel {
            Sel::All if n == 0 => Err(c.fail(
                field,
                format!("{key:?}"),
                "names every sine of a signal that has none",
            )),
            Sel::All => Ok((0..n).collect()),
            Sel::One(j) if j < n => Ok(vec![j]),
            Sel::One(j) => Err(c.fail(
                field,
                format!("{key:?}"),
                format!("names sine {j}; the signal has {n}"),
            )),
        }
    };
    Ok(match pattern {
        Pattern::Fixed(t @ Target::DisturbanceOffset { component: i }) => {
            component(i)?;
            vec![t]
        }
        Pattern::Fixed(t) => vec![t],
        Pattern::CouplingAmplitude(sel) => sines(p.coupling.sines.len(), sel)?
            .into_iter()
            .map(|sine| Target::CouplingAmplitude { sine })
            .collect(),
        Pattern::DisturbanceAmplitude(i, sel) => sines(component(i)?.sines.len(), sel)?
            .into_iter()
            .map(|sine| Target::DisturbanceAmplitude { component: i, sine })
            .collect(),
        Pattern::DisturbancePhase(i, sel) => sines(component(i)?.sines.len(), sel)?
            .into_iter()
            .map(|sine| Target::DisturbancePhase { component: i, sine })
            .collect(),
    })
}

/// The range of a drawn delay `plant.delay_s` (field `field`): at least one step, holding a
/// multiple of the step (a list is drawn as is), within the bound the controller knows and
/// within `guub.tau_hat_s` when set.
fn check_delay_range(
    c: &Checker,
    field: &str,
    dist: &Distribution,
    nominal: Nominal<'_>,
) -> Result<(), ValidationError> {
    let Nominal { p, step, tau_max } = nominal;
    let (lo, hi) = dist.support();
    if lo < step * (1.0 - 1e-9) {
        return Err(c.fail(
            field,
            format!("lo = {}", shown(lo)),
            format!(
                "must be at least one step, time.step_s = {step} s (a longer step cannot resolve the delay)"
            ),
        ));
    }
    let on_grid = |t: f64| {
        let r = t / step;
        (r - r.round()).abs() <= 1e-9 * r.round().abs().max(1.0)
    };
    let first = (lo / step).ceil() * step;
    if !matches!(dist, Distribution::List(_))
        && lo < hi
        && !(on_grid(lo) || on_grid(hi) || first <= hi)
    {
        return Err(c.fail(
            field,
            format!("[{}, {}]", shown(lo), shown(hi)),
            format!(
                "must contain a multiple of time.step_s = {step} s (drawn delays are moved to the step grid)"
            ),
        ));
    }
    if hi > tau_max {
        return Err(c.fail(
            field,
            format!("hi = {}", shown(hi)),
            format!(
                "must be <= controller_knowledge.tau_max_s = {} (Assumption 4: the bound the controller knows)",
                shown(tau_max)
            ),
        ));
    }
    if let Some(th) = p.guub.tau_hat_s
        && hi > th
    {
        return Err(c.fail(
            field,
            format!("hi = {}", shown(hi)),
            format!("must be <= guub.tau_hat_s = {}", shown(th)),
        ));
    }
    Ok(())
}

/// The range of `dist` for `target` (field `field`): it contains the nominal value, and a
/// delay, a mass, a drag coefficient or an initial position stays where the model holds.
fn check_target_range(
    c: &Checker,
    field: &str,
    dist: &Distribution,
    target: Target,
    nominal: Nominal<'_>,
) -> Result<(), ValidationError> {
    let (lo, hi) = dist.support();
    let path = target.path();
    let value = target.value(nominal.p);
    if value < lo || value > hi {
        return Err(c.fail(
            field,
            format!("[{}, {}]", shown(lo), shown(hi)),
            format!(
                "must contain the nominal value {path} = {} (the nominal scenario is one of its realisations)",
                shown(value)
            ),
        ));
    }
    match target {
        Target::DelayS => check_delay_range(c, field, dist, nominal)?,
        Target::MassKg | Target::DragCoefficient if lo <= 0.0 => {
            return Err(c.fail(field, format!("lo = {}", shown(lo)), "must be > 0"));
        }
        Target::X0M if lo < -INITIAL_STATE_BOUND || hi > INITIAL_STATE_BOUND => {
            return Err(c.fail(
                field,
                format!("[{}, {}]", shown(lo), shown(hi)),
                format!(
                    "must be within +-{} (the simulation's divergence bound: a draw past it has diverged at t = 0)",
                    shown(INITIAL_STATE_BOUND)
                ),
            ));
        }
        _ => {}
    }
    Ok(())
}

/// One entry `key = dist` of `uncertainty.quantities`: the key names uncertain quantities, the
/// distribution is valid, and each target is set once with a valid range; appends one
/// [`Quantity`] per target to `quantities`.
fn check_quantity(
    c: &Checker,
    key: &str,
    dist: &Distribution,
    nominal: Nominal<'_>,
    quantities: &mut Vec<Quantity>,
) -> Result<(), ValidationError> {
    let field = format!("uncertainty.quantities.{key}");
    let pattern = parse_key(key).ok_or_else(|| {
        c.fail(
            &field,
            format!("{key:?}"),
            format!("is not an uncertain quantity; the paths supported are {SUPPORTED}"),
        )
    })?;
    dist.check(c, &field)?;
    for target in targets_of(c, nominal.p, &field, key, pattern)? {
        let path = target.path();
        if let Some(other) = quantities.iter().find(|q| q.target == target) {
            return Err(c.fail(
                &field,
                format!("{key:?}"),
                format!("sets {path}, which {:?} sets already", other.key),
            ));
        }
        check_target_range(c, &field, dist, target, nominal)?;
        quantities.push(Quantity {
            target,
            key: key.to_owned(),
            distribution: dist.clone(),
            stream: stream_id(&path),
        });
    }
    Ok(())
}

/// Assumption 5 over the whole range: the least offset less the largest |amplitudes|.
fn check_coupling_bound(
    c: &Checker,
    p: &ScenarioParams,
    quantities: &[Quantity],
) -> Result<(), ValidationError> {
    let range_of = |t: Target, nominal: f64| {
        quantities
            .iter()
            .find(|q| q.target == t)
            .map_or((nominal, nominal), |q| q.distribution.support())
    };
    let g_offset_lo = range_of(Target::CouplingOffset, p.coupling.offset).0;
    let g_amp: f64 = p
        .coupling
        .sines
        .iter()
        .enumerate()
        .map(|(sine, s)| {
            let (lo, hi) = range_of(Target::CouplingAmplitude { sine }, s.amplitude);
            lo.abs().max(hi.abs())
        })
        .sum();
    let g_lo = g_offset_lo - g_amp;
    if g_lo.is_nan() || g_lo <= 0.0 {
        let key = quantities
            .iter()
            .find(|q| {
                matches!(
                    q.target,
                    Target::CouplingOffset | Target::CouplingAmplitude { .. }
                )
            })
            .map_or("coupling", |q| q.key.as_str());
        return Err(c.fail(
            &format!("uncertainty.quantities.{key}"),
            format!("least g_lo = {}", shown(g_lo)),
            "makes the coupling's lower bound offset - sum|amplitude| <= 0 over the ranges; it must be > 0 (Assumption 5)",
        ));
    }
    Ok(())
}

/// Distinct streams (a 64-bit hash collision between two paths would correlate them).
fn check_streams(c: &Checker, quantities: &[Quantity]) -> Result<(), ValidationError> {
    let mut ids: Vec<u64> = quantities.iter().map(|q| q.stream).collect();
    ids.push(stream_id(GUST_STREAM));
    ids.sort_unstable();
    if ids.windows(2).any(|w| w[0] == w[1]) {
        return Err(c.fail(
            "uncertainty.quantities",
            "two paths",
            "hash to the same random stream; rename one",
        ));
    }
    Ok(())
}

impl UncertaintyParams {
    /// Validates the section against the nominal scenario `p` (itself already checked: `step` is
    /// `time.step_s`, `tau_max` is `controller_knowledge.tau_max_s`). Fields are named
    /// `uncertainty.quantities.<key>...`, `uncertainty.gust.dryden.<field>`,
    /// `uncertainty.samples`.
    pub(crate) fn check(
        &self,
        c: &Checker,
        p: &ScenarioParams,
        step: f64,
        n_steps: usize,
        tau_max: f64,
    ) -> Result<Uncertainty, ValidationError> {
        check_samples(c, self.samples)?;
        let nominal = Nominal { p, step, tau_max };
        let mut quantities: Vec<Quantity> = Vec::new();
        for (key, dist) in &self.quantities.0 {
            check_quantity(c, key, dist, nominal, &mut quantities)?;
        }
        check_coupling_bound(c, p, &quantities)?;
        let gust = check_gust(c, self.gust, p, n_steps)?;
        check_streams(c, &quantities)?;
        Ok(Uncertainty {
            samples: self.samples,
            quantities,
            gust,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_to_their_targets_and_odd_keys_do_not() {
        assert_eq!(
            parse_key("plant.delay_s"),
            Some(Pattern::Fixed(Target::DelayS))
        );
        assert_eq!(
            parse_key("disturbance.components[3].sines[*].phase_rad"),
            Some(Pattern::DisturbancePhase(3, Sel::All))
        );
        assert_eq!(
            parse_key("disturbance.components[0].sines[12].amplitude"),
            Some(Pattern::DisturbanceAmplitude(0, Sel::One(12)))
        );
        assert_eq!(
            parse_key("coupling.sines[0].amplitude"),
            Some(Pattern::CouplingAmplitude(Sel::One(0)))
        );
        assert_eq!(
            parse_key("disturbance.components[1].offset"),
            Some(Pattern::Fixed(Target::DisturbanceOffset { component: 1 }))
        );
        // The sweep axes' spelling names the same quantities (one field-path grammar).
        for (dots, brackets) in [
            (
                "disturbance.components.3.sines.*.phase_rad",
                "disturbance.components[3].sines[*].phase_rad",
            ),
            ("coupling.sines.0.amplitude", "coupling.sines[0].amplitude"),
            (
                "disturbance.components.1.offset",
                "disturbance.components[1].offset",
            ),
        ] {
            assert_eq!(parse_key(dots), parse_key(brackets), "{dots}");
            assert!(parse_key(dots).is_some(), "{dots}");
        }
        for bad in [
            "plant.area_m2",
            "coupling.sines[0].omega_rad_s",
            "coupling.sines[].amplitude",
            "coupling.sines[-1].amplitude",
            "disturbance.components[*].offset",
            "disturbance.components[0].sines[0].phase",
            "disturbance.components[0].sines[0].phase_rad.x",
            "disturbance.components[99999999999].offset",
            "",
        ] {
            assert_eq!(parse_key(bad), None, "{bad}");
        }
        // Every target's path parses back to it.
        for t in [
            Target::DelayS,
            Target::MassKg,
            Target::DragCoefficient,
            Target::X0M,
            Target::CouplingOffset,
            Target::DisturbanceOffset { component: 2 },
        ] {
            assert_eq!(parse_key(&t.path()), Some(Pattern::Fixed(t)));
        }
    }

    #[test]
    fn drawn_delays_move_to_the_nearest_step_inside_the_support() {
        let h = 0.001;
        let u = Distribution::Uniform([0.05, 0.2]);
        // Nearest multiple; values on the grid are kept bit for bit.
        assert_eq!(snap_delay(&u, 0.1234, h), 123.0 * h);
        assert_eq!(snap_delay(&u, 0.1236, h), 124.0 * h);
        assert_eq!(snap_delay(&u, 0.1, h), 0.1);
        // The nearest multiple outside the support is replaced by the next one inside.
        let narrow = Distribution::Uniform([0.1002, 0.1018]);
        assert_eq!(snap_delay(&narrow, 0.1003, h), 101.0 * h);
        assert_eq!(snap_delay(&narrow, 0.1017, h), 101.0 * h);
        // Lists and points are not drawn from a continuum: kept.
        assert_eq!(
            snap_delay(&Distribution::List(vec![0.1004]), 0.1004, h),
            0.1004
        );
        let point = Distribution::Uniform([0.1004, 0.1004]);
        assert_eq!(snap_delay(&point, 0.1004, h), 0.1004);
    }

    #[test]
    fn stream_ids_are_fnv1a() {
        // FNV-1a 64 test vectors (Fowler, Noll, Vo): "" and "a".
        assert_eq!(stream_id(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(stream_id("a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn the_quantile_inverts_the_cdf() {
        // Phi(x) is computed by libm's erfc to a few ulp; after the Halley step the round trip
        // Phi(Q(p)) matches p to 1e-15 relative on the lower half and 1e-15 absolute above it
        // (where 1 - p carries the information).
        for i in 1..1000 {
            let p = i as f64 / 1000.0;
            let back = normal_cdf(normal_quantile(p));
            assert!(
                (back - p).abs() <= 1e-15 * p.max(1e-300) + 2e-16,
                "p={p}: {back}"
            );
        }
        for p in [1e-300, 1e-100, 1e-20, 1e-10, 1e-5] {
            let back = normal_cdf(normal_quantile(p));
            assert!(((back - p) / p).abs() < 1e-13, "p={p}: {back}");
        }
        // Known quantiles: Q(0.975) = 1.959963984540054, Q(0.5) = 0.
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-14);
        assert_eq!(normal_quantile(0.5), 0.0);
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(normal_quantile(1.0), f64::INFINITY);
    }

    #[test]
    fn point_distributions_return_their_point_exactly() {
        let mut rng = stream(1, 2, 3);
        for _ in 0..100 {
            assert_eq!(Distribution::Uniform([0.3, 0.3]).draw(&mut rng), 0.3);
            let n = TruncatedNormal {
                mean: 1.7,
                sd: 0.0,
                lo: 1.0,
                hi: 2.0,
            };
            assert_eq!(Distribution::Normal(n).draw(&mut rng), 1.7);
            assert_eq!(Distribution::List(vec![-4.5]).draw(&mut rng), -4.5);
        }
    }

    /// Kolmogorov distance between the draws' empirical CDF and `cdf`, at the draws.
    fn ks(mut x: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
        x.sort_by(f64::total_cmp);
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, &v)| {
                let f = cdf(v);
                (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn draws_follow_their_distributions() {
        // Kolmogorov-Smirnov with n = 20000 draws: sqrt(n) D exceeds 1.95 with probability
        // 0.001 under the null, so the bound is D < 1.95 / sqrt(n) = 0.0138; a wrong scale or
        // truncation (e.g. the untruncated normal) gives D of order 0.05 or more.
        let n = 20_000;
        let bound = 1.95 / (n as f64).sqrt();
        let mut rng = stream(617, 0, stream_id("test.uniform"));
        let d = Distribution::Uniform([-1.0, 3.0]);
        let x: Vec<f64> = (0..n).map(|_| d.draw(&mut rng)).collect();
        let dist = ks(x, |v| ((v + 1.0) / 4.0).clamp(0.0, 1.0));
        assert!(dist < bound, "uniform: D = {dist}");

        let tn = TruncatedNormal {
            mean: 1.0,
            sd: 0.5,
            lo: 0.6,
            hi: 2.5,
        };
        let mut rng = stream(617, 0, stream_id("test.normal"));
        let d = Distribution::Normal(tn);
        let x: Vec<f64> = (0..n).map(|_| d.draw(&mut rng)).collect();
        assert!(x.iter().all(|v| (0.6..=2.5).contains(v)));
        let (a, b) = (normal_cdf(-0.8), normal_cdf(3.0));
        let dist = ks(x, |v| (normal_cdf((v - 1.0) / 0.5) - a) / (b - a));
        assert!(dist < bound, "truncated normal: D = {dist}");

        // A list: every value drawn, each count within 5 binomial sd of n/4 (sd = 61).
        let d = Distribution::List(vec![1.0, 2.0, 3.0, 4.0]);
        let mut rng = stream(617, 0, stream_id("test.list"));
        let mut counts = [0usize; 4];
        for _ in 0..n {
            counts[d.draw(&mut rng) as usize - 1] += 1;
        }
        let sd = (n as f64 * 0.25 * 0.75).sqrt();
        for c in counts {
            assert!((c as f64 - n as f64 / 4.0).abs() < 5.0 * sd, "{counts:?}");
        }
    }

    fn dryden() -> DrydenParams {
        // A correlation time of 0.1 s against dt = 0.01 s: phi = exp(-0.1) = 0.905, short enough
        // for a long realisation to pin the statistics down.
        DrydenParams {
            sigma_m_s: 1.5,
            length_m: 10.0,
            airspeed_m_s: 100.0,
        }
    }

    #[test]
    fn dryden_variance_matches_sigma_squared() {
        let g = dryden();
        let dt = 0.01;
        let n = 2_000_000;
        let x = g.velocity_series(dt, n, &mut stream(617, 0, stream_id("test.dryden")));
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        // The sample variance of an AR(1) series with factor phi has variance
        // 2 sigma^4 (1 + phi^2) / (n (1 - phi^2)) (Bartlett): here relative sd 0.32 %, so
        // 5 sd is 1.6 %.
        let phi = g.phi(dt);
        let rel_sd = (2.0 * (1.0 + phi * phi) / (n as f64 * (1.0 - phi * phi))).sqrt();
        let s2 = g.sigma_m_s.powi(2);
        eprintln!(
            "variance / sigma^2 - 1 = {:.5} (bound {:.5}); mean {mean:.5} m/s",
            var / s2 - 1.0,
            5.0 * rel_sd
        );
        assert!(
            ((var - s2) / s2).abs() < 5.0 * rel_sd,
            "var {var} vs {s2} (5 sd = {})",
            5.0 * rel_sd
        );
        // The mean: sd sigma sqrt((1 + phi) / (n (1 - phi))) = 0.0046 m/s.
        let mean_sd = g.sigma_m_s * ((1.0 + phi) / (n as f64 * (1.0 - phi))).sqrt();
        assert!(mean.abs() < 5.0 * mean_sd, "mean {mean}");
    }

    #[test]
    fn dryden_autocorrelation_matches_the_spectrum_pair() {
        // R(lag) = sigma^2 exp(-V lag / L) is the Fourier pair of the one-sided PSD
        // sigma^2 (2L/(pi V)) / (1 + (L w / V)^2): matching the autocorrelation at lags across
        // the correlation time checks the spectrum's shape and corner frequency V / L.
        let g = dryden();
        let dt = 0.01;
        let n = 2_000_000;
        let x = g.velocity_series(dt, n, &mut stream(617, 1, stream_id("test.dryden")));
        let c0 = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
        let phi = g.phi(dt);
        for lag in [1usize, 5, 10, 20, 40] {
            let ck = x[..n - lag]
                .iter()
                .zip(&x[lag..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / n as f64;
            let r = ck / c0;
            let want = g.autocovariance(lag as f64 * dt) / g.sigma_m_s.powi(2);
            // Bartlett's variance of the sample autocorrelation of an AR(1) at lag k:
            // [(1 + phi^2)(1 - phi^2k) / (1 - phi^2) - 2 k phi^2k] / n.
            let p2k = phi.powi(2 * lag as i32);
            let var = ((1.0 + phi * phi) * (1.0 - p2k) / (1.0 - phi * phi)
                - 2.0 * lag as f64 * p2k)
                / n as f64;
            eprintln!(
                "lag {lag}: r = {r:.5}, exp(-V lag / L) = {want:.5}, 5 sd = {:.5}",
                5.0 * var.sqrt()
            );
            assert!(
                (r - want).abs() < 5.0 * var.sqrt(),
                "lag {lag}: r = {r}, want {want}, 5 sd = {}",
                5.0 * var.sqrt()
            );
        }
    }

    /// The Welch estimate (Hann window, segments of `seg` points of `x` sampled `dt` apart, no
    /// overlap) of the one-sided density in rad/s at `w`: `|X|^2 dt / (pi U)` averaged over the
    /// segments, `U` the sum of the window squared.
    fn welch_density(x: &[f64], dt: f64, seg: usize, w: f64) -> f64 {
        let window: Vec<f64> = (0..seg)
            .map(|i| {
                let s = (std::f64::consts::PI * i as f64 / seg as f64).sin();
                s * s
            })
            .collect();
        let u: f64 = window.iter().map(|w| w * w).sum::<f64>();
        let (cos, sin): (Vec<f64>, Vec<f64>) = (0..seg)
            .map(|i| {
                let a = w * i as f64 * dt;
                (a.cos() * window[i], a.sin() * window[i])
            })
            .unzip();
        let mut acc = 0.0;
        let mut k_segs = 0usize;
        for s in x.chunks_exact(seg) {
            let re: f64 = s.iter().zip(&cos).map(|(a, b)| a * b).sum();
            let im: f64 = s.iter().zip(&sin).map(|(a, b)| a * b).sum();
            acc += re * re + im * im;
            k_segs += 1;
        }
        acc / k_segs as f64 * dt / (std::f64::consts::PI * u)
    }

    /// The DFT bins `centre + {-6, ..., 6 by 2}` at or above 2 (Hann's neighbours overlap, every
    /// second one barely).
    fn welch_bins(centre: i64) -> Vec<i64> {
        [-6, -4, -2, 0, 2, 4, 6]
            .iter()
            .map(|o| centre + o)
            .filter(|&b| b >= 2)
            .collect()
    }

    #[test]
    fn dryden_periodogram_matches_the_psd() {
        // Welch: 7812 segments of 1024 points (8 million samples, Hann window, no overlap); at
        // each of w0 = V/L x {0.25, 1, 4} the ratio periodogram / PSD is averaged over the
        // segments and over the seven DFT bins w0 + {-6, ..., 6 by 2} bins (every other bin:
        // Hann's neighbours overlap, every second one barely). One segment's ratio at one bin is
        // ~ exponential (relative sd 1), so the average has relative sd 1/sqrt(7 x 7812) = 0.43 %
        // (0.5 % at the lowest frequency, where bins below 2 are left out); the bound is
        // 5 sd plus the known bias of comparing the sampled process with the continuous PSD
        // (aliasing: the sampled AR(1) has the spectrum (dt/pi) sigma^2 (1 - phi^2) /
        // (1 - 2 phi cos(w dt) + phi^2), 0.09 %, 0.17 % and 1.4 % above the MIL-F-8785C form at
        // the three frequencies; Hann leakage on this smooth spectrum is below 0.1 %).
        let g = dryden();
        let dt = 0.01;
        let seg = 1024usize;
        let k_segs = 7812usize;
        let x = g.velocity_series(
            dt,
            seg * k_segs,
            &mut stream(617, 2, stream_id("test.dryden")),
        );
        let corner = 1.0 / g.correlation_time_s();
        let bin_w = 2.0 * std::f64::consts::PI / (dt * seg as f64);
        let phi = g.phi(dt);
        for factor in [0.25, 1.0, 4.0] {
            let centre = (factor * corner / bin_w).round() as i64;
            let bins = welch_bins(centre);
            let mut ratio = 0.0;
            let mut worst_alias: f64 = 0.0;
            for &bin in &bins {
                let w = bin as f64 * bin_w;
                let est = welch_density(&x, dt, seg, w);
                ratio += est / g.psd(w);
                let sampled = dt / std::f64::consts::PI * g.sigma_m_s.powi(2) * (1.0 - phi * phi)
                    / (1.0 - 2.0 * phi * (w * dt).cos() + phi * phi);
                worst_alias = worst_alias.max((sampled / g.psd(w) - 1.0).abs());
            }
            let n = bins.len() as f64;
            let rel = ratio / n - 1.0;
            let bound = 5.0 / (n * k_segs as f64).sqrt() + worst_alias;
            eprintln!(
                "w0 = {} rad/s: periodogram / PSD - 1 = {rel:.5} (bound {bound:.5})",
                factor * corner
            );
            assert!(
                rel.abs() < bound,
                "w0 = {} rad/s: periodogram / PSD - 1 = {rel} (bound {bound})",
                factor * corner
            );
        }
    }

    #[test]
    fn psd_integrates_to_sigma_squared() {
        // Substituting w = (V/L) tan(t) turns the integral over [0, inf) into
        // sigma^2 (2/pi) * integral of dt over [0, pi/2]; the midpoint rule on 10^4 panels of
        // the PSD in the original variable (Jacobian (V/L) sec^2 t) is exact to rounding.
        let g = dryden();
        let m = 10_000;
        let corner = 1.0 / g.correlation_time_s();
        let mut sum = 0.0;
        for i in 0..m {
            let t = (i as f64 + 0.5) / m as f64 * std::f64::consts::FRAC_PI_2;
            let w = corner * t.tan();
            sum += g.psd(w) * corner / t.cos().powi(2);
        }
        let integral = sum * std::f64::consts::FRAC_PI_2 / m as f64;
        assert!((integral - g.sigma_m_s.powi(2)).abs() < 1e-12, "{integral}");
    }

    #[test]
    fn gust_gain_is_the_drag_slope_at_the_mean_wind() {
        let g = DrydenParams {
            sigma_m_s: 1.0,
            length_m: 100.0,
            airspeed_m_s: 6.0,
        };
        let c = 0.174929;
        assert!((g.accel_gain(DragForm::Signed, c) - 2.0 * c * 6.0).abs() < 1e-15);
        assert!((g.accel_gain(DragForm::Literal, c) + 2.0 * c * 6.0).abs() < 1e-15);
        // Against a central difference of the drag on the relative velocity -W at W = V.
        let f = |w: f64| DragForm::Signed.accel(c, -w);
        let fd = (f(6.0 + 1e-6) - f(6.0 - 1e-6)) / 2e-6;
        assert!(
            (fd - g.accel_gain(DragForm::Signed, c)).abs() < 1e-7,
            "{fd}"
        );
    }

    #[test]
    fn streams_depend_only_on_their_key() {
        let draw = |seed, index, s| stream(seed, index, s).random::<u64>();
        assert_eq!(draw(1, 7, 3), draw(1, 7, 3));
        assert_ne!(draw(1, 7, 3), draw(1, 8, 3));
        assert_ne!(draw(1, 7, 3), draw(2, 7, 3));
        assert_ne!(draw(1, 7, 3), draw(1, 7, 4));
    }

    /// The interpolated gust (`interpolated_series`): stride 1 is the exact series bit for bit,
    /// and the knots of a larger stride are the exact series at the knot spacing.
    #[test]
    fn interpolated_knots_are_the_exact_draws() {
        let g = dryden();
        let rng = || stream(617, 5, stream_id("test.knots"));
        let exact = g.velocity_series(0.001, 1001, &mut rng());
        let one = g.interpolated_series(0.001, 1, 1001, &mut rng());
        assert!(
            exact
                .iter()
                .zip(&one)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let knots = g.velocity_series(0.02, 51, &mut rng());
        let lin = g.interpolated_series(0.001, 20, 1001, &mut rng());
        assert_eq!(lin.len(), 1001);
        for (j, k) in knots.iter().enumerate() {
            assert_eq!(lin[20 * j].to_bits(), k.to_bits(), "knot {j}");
        }
        // Between knots: on the chord.
        let (a, b) = (knots[3], knots[4]);
        assert!((lin[65] - (a + 0.25 * (b - a))).abs() <= 1e-15 * (a.abs() + b.abs()));
        // A length that ends between knots draws the knot past it.
        assert_eq!(
            g.interpolated_series(0.001, 20, 1010, &mut rng()).len(),
            1010
        );
    }

    /// The interpolation's error against the exact process: the exact series at 1 ms (a
    /// correlation time of 0.1 s), its every 10th value taken as the knots (10 ms apart,
    /// `phi = exp(-0.1)`), and the chord between them. At mid-interval the error is the Ornstein-
    /// Uhlenbeck bridge's spread, `sigma^2 (1 - phi) / (1 + phi)` (the knots' own values are
    /// exact), plus the chord's offset from the bridge's mean, `a = 1 / (2 cosh(Delta / 2T))`
    /// instead of 1/2 on each knot: `2 (1 + phi) (a - 1/2)^2 sigma^2`. Measured over 200,000
    /// intervals (independent given the knots): relative sd `sqrt(2 / N)` = 0.32 %, bound 5 sd.
    #[test]
    fn interpolation_error_is_the_bridge_spread() {
        let g = dryden();
        let (dt, k, intervals) = (0.001, 10usize, 200_000usize);
        let x = g.velocity_series(
            dt,
            k * intervals + 1,
            &mut stream(617, 6, stream_id("test.bridge")),
        );
        let mut sq = 0.0;
        for j in 0..intervals {
            let (a, b) = (x[j * k], x[(j + 1) * k]);
            let mid = a + 0.5 * (b - a);
            sq += (x[j * k + k / 2] - mid).powi(2);
        }
        let mse = sq / intervals as f64;
        let big_delta = k as f64 * dt;
        let t = g.correlation_time_s();
        let phi = (-big_delta / t).exp();
        let a = 0.5 / (big_delta / (2.0 * t)).cosh();
        let s2 = g.sigma_m_s.powi(2);
        let want = s2 * ((1.0 - phi) / (1.0 + phi) + 2.0 * (1.0 + phi) * (a - 0.5).powi(2));
        let rel = mse / want - 1.0;
        let bound = 5.0 * (2.0 / intervals as f64).sqrt();
        eprintln!("mid-interval error: mse / bridge - 1 = {rel:.5} (bound {bound:.5})");
        assert!(
            rel.abs() < bound,
            "mse / bridge - 1 = {rel} (bound {bound})"
        );
        // The small-Delta form quoted in the docs: sigma^2 Delta / (2 T), within 5 % here.
        assert!((want / (s2 * big_delta / (2.0 * t)) - 1.0).abs() < 0.05);
    }

    /// The interpolated process's variance and autocorrelation, averaged over the position
    /// within an interval (`s = r / k`): the chord `(1 - s) x_0 + s x_1` has variance
    /// `sigma^2 ((1 - s)^2 + s^2 + 2 s (1 - s) phi)` and, at a lag of `m` knots,
    /// `cov = sigma^2 ((1 - s)^2 phi^m + s^2 phi^m + s (1 - s) (phi^(m-1) + phi^(m+1)))`. A
    /// coarse spacing (50 ms against a 0.1 s correlation time, `phi = 0.61`) makes the variance's
    /// loss 13 %, so the test tells the model from noise: 200,000 knots give the AR(1) sample
    /// variance a relative sd of 0.46 % (Bartlett), the bound 5 sd; the autocorrelations within
    /// 0.02 (5 sd of a sample autocorrelation of this length).
    #[test]
    fn interpolated_variance_and_autocorrelation_follow_the_chord() {
        let g = dryden();
        let (dt, k, knots) = (0.0025, 20usize, 200_000usize);
        let n = k * knots;
        let x = g.interpolated_series(dt, k, n, &mut stream(617, 7, stream_id("test.chord")));
        let phi = g.phi(k as f64 * dt);
        let s2 = g.sigma_m_s.powi(2);
        let avg =
            |f: &dyn Fn(f64) -> f64| (0..k).map(|r| f(r as f64 / k as f64)).sum::<f64>() / k as f64;
        let var_want = s2 * avg(&|s| (1.0 - s).powi(2) + s * s + 2.0 * s * (1.0 - s) * phi);
        let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
        let rel_sd = (2.0 * (1.0 + phi * phi) / (knots as f64 * (1.0 - phi * phi))).sqrt();
        let rel = var / var_want - 1.0;
        eprintln!(
            "variance: {:.5} of sigma^2 (chord model {:.5}); measured / model - 1 = {rel:.5}",
            var / s2,
            var_want / s2
        );
        assert!(rel.abs() < 5.0 * rel_sd, "{rel} vs {}", 5.0 * rel_sd);
        assert!(var_want / s2 < 0.9, "the loss is large enough to be seen");
        for m in [1usize, 2, 4] {
            let lag = m * k;
            let cov = x[..n - lag]
                .iter()
                .zip(&x[lag..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / (n - lag) as f64;
            let pm = phi.powi(m as i32);
            let want = s2
                * avg(&|s| {
                    ((1.0 - s).powi(2) + s * s) * pm
                        + s * (1.0 - s) * (phi.powi(m as i32 - 1) + phi.powi(m as i32 + 1))
                });
            let (r, r_want) = (cov / var, want / var_want);
            eprintln!("lag {m} knots: autocorrelation {r:.4} (chord model {r_want:.4})");
            assert!((r - r_want).abs() < 0.02, "lag {m}: {r} vs {r_want}");
        }
    }

    /// The interpolated process's spectrum: the knots' AR(1) spectrum at their spacing `Delta`
    /// times the chord's transfer `(sin(k psi / 2) / (k sin(psi / 2)))^4` (`psi = omega dt`; the
    /// fine sequence is the knots upsampled by `k` through a triangle of half-width `k`), against
    /// a Welch periodogram (Hann, 1024-point segments, 3906 of them) at the corner and twice and
    /// four times it, where the transfer is 0.96, 0.85 and 0.50: the same 5-sd bound as the exact
    /// process's test (up to 7 bins, bins below 2 left out: relative sd 0.6-0.8 %), plus 0.5 % for
    /// leakage.
    #[test]
    fn interpolated_periodogram_matches_the_chord_spectrum() {
        let g = dryden();
        let (dt, k) = (0.0025, 20usize);
        let seg = 1024usize;
        let k_segs = 3906usize;
        let x = g.interpolated_series(
            dt,
            k,
            seg * k_segs,
            &mut stream(617, 8, stream_id("test.chord")),
        );
        let big_delta = k as f64 * dt;
        let phi = g.phi(big_delta);
        let corner = 1.0 / g.correlation_time_s();
        let bin_w = 2.0 * std::f64::consts::PI / (dt * seg as f64);
        for factor in [1.0, 2.0, 4.0] {
            let centre = (factor * corner / bin_w).round() as i64;
            let mut ratio = 0.0;
            let bins = welch_bins(centre);
            for &b in &bins {
                let w = b as f64 * bin_w;
                let est = welch_density(&x, dt, seg, w);
                let knots =
                    big_delta / std::f64::consts::PI * g.sigma_m_s.powi(2) * (1.0 - phi * phi)
                        / (1.0 - 2.0 * phi * (w * big_delta).cos() + phi * phi);
                let psi = w * dt;
                let transfer =
                    ((k as f64 * psi / 2.0).sin() / (k as f64 * (psi / 2.0).sin())).powi(4);
                ratio += est / (knots * transfer);
            }
            let rel = ratio / bins.len() as f64 - 1.0;
            let bound = 5.0 / (bins.len() as f64 * k_segs as f64).sqrt() + 0.005;
            eprintln!(
                "w0 = {} rad/s: periodogram / chord spectrum - 1 = {rel:.5} (bound {bound:.5})",
                factor * corner
            );
            assert!(
                rel.abs() < bound,
                "w0 = {}: {rel} (bound {bound})",
                factor * corner
            );
        }
    }
}
