//! Controller parameters, validated once: `RtdcParams -> check() -> ValidRtdc`,
//! `RcParams -> check() -> ValidRc`, and the `--params a,b,c,...` lists of the CLI.

use serde::Serialize;

use crate::error::ControlError;

/// Largest accepted value of any gain. Far above every search box (`K <= 1000`), low enough that
/// no product in the filter arithmetic overflows (`(gamma + K) * |u|` with `|u| <= 1e9`).
pub const MAX_PARAM: f64 = 1e12;

/// RC filter constants `K2` (s) below this are treated as zero: the law becomes algebraic
/// (`u = K1 (Kd e' + Kp e + Ki int e)`, no filter state). At `K2 = 1e-12 s` the filter pole is
/// `1e12 1/s`, nine orders of magnitude beyond a 1 ms step, so the two readings agree to
/// rounding (the exponential integrator already returns the algebraic value there).
pub const K2_ALGEBRAIC_S: f64 = 1e-12;

fn check_one(
    controller: &'static str,
    name: &'static str,
    value: f64,
) -> Result<f64, ControlError> {
    if value.is_finite() && (0.0..=MAX_PARAM).contains(&value) {
        Ok(value)
    } else {
        Err(ControlError::BadParam {
            controller,
            name,
            value,
            max: MAX_PARAM,
        })
    }
}

/// RTDC gains of eqs. (8) and (12), as given (unvalidated).
///
/// Zero is allowed for each: `alpha = 0` drops the proportional term of `lambda`, `beta = 0` the
/// integral term, `gamma = 0` both the input window `W` and the filter's own pole (then
/// `u' = -K u + K (e' + alpha e + beta int e)`), and `K = 0` switches the controller off (`u = 0`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RtdcParams {
    /// `alpha` (1/s), weight of `e` in `lambda`.
    pub alpha: f64,
    /// `beta` (1/s^2), weight of `int e` in `lambda`.
    pub beta: f64,
    /// `gamma` (1/s), weight of the window `W` in `lambda` and pole of the filter (12).
    pub gamma: f64,
    /// `K` (1/s), gain of the filter (12).
    pub k: f64,
}

/// Validated RTDC gains: every value finite and in `[0, MAX_PARAM]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValidRtdc(RtdcParams);

impl RtdcParams {
    /// Parameter names in `--params` order.
    pub const NAMES: [&'static str; 4] = ["alpha", "beta", "gamma", "k"];

    /// Validates every gain.
    pub fn check(self) -> Result<ValidRtdc, ControlError> {
        let c = "rtdc";
        check_one(c, "alpha", self.alpha)?;
        check_one(c, "beta", self.beta)?;
        check_one(c, "gamma", self.gamma)?;
        check_one(c, "k", self.k)?;
        Ok(ValidRtdc(self))
    }
}

impl ValidRtdc {
    /// The gains.
    pub fn params(&self) -> &RtdcParams {
        &self.0
    }
    /// `alpha`.
    pub fn alpha(&self) -> f64 {
        self.0.alpha
    }
    /// `beta`.
    pub fn beta(&self) -> f64 {
        self.0.beta
    }
    /// `gamma`.
    pub fn gamma(&self) -> f64 {
        self.0.gamma
    }
    /// `K`.
    pub fn k(&self) -> f64 {
        self.0.k
    }
}

/// Gains of the comparison controller RC (Section 4), as given:
/// `K2 u' = -u + K1 (Kd e' + Kp e + Ki int e)`.
///
/// Zero is allowed for each: `K1 = 0` switches the controller off; `K2 = 0` (below
/// [`K2_ALGEBRAIC_S`]) makes the law algebraic (no filter).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RcParams {
    /// `Kp`: weight of `e` (`K1 Kp` in 1/s^2).
    pub kp: f64,
    /// `Ki`: weight of `int e` (`K1 Ki` in 1/s^3).
    pub ki: f64,
    /// `Kd`: weight of `e'` (`K1 Kd` in 1/s).
    pub kd: f64,
    /// `K1`: common gain of the three terms.
    pub k1: f64,
    /// `K2` (s): filter time constant.
    pub k2: f64,
}

/// Validated RC gains: every value finite and in `[0, MAX_PARAM]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValidRc(RcParams);

impl RcParams {
    /// Parameter names in `--params` order.
    pub const NAMES: [&'static str; 5] = ["kp", "ki", "kd", "k1", "k2"];

    /// Validates every gain.
    pub fn check(self) -> Result<ValidRc, ControlError> {
        let c = "rc";
        check_one(c, "kp", self.kp)?;
        check_one(c, "ki", self.ki)?;
        check_one(c, "kd", self.kd)?;
        check_one(c, "k1", self.k1)?;
        check_one(c, "k2", self.k2)?;
        Ok(ValidRc(self))
    }
}

impl ValidRc {
    /// The gains.
    pub fn params(&self) -> &RcParams {
        &self.0
    }
    /// True when `K2 < K2_ALGEBRAIC_S`: the law is algebraic.
    pub fn is_algebraic(&self) -> bool {
        self.0.k2 < K2_ALGEBRAIC_S
    }
}

/// Which controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The paper's robust time-delay compensator, eqs. (8), (12).
    Rtdc,
    /// The comparison robust controller of Section 4.
    Rc,
}

impl ControllerKind {
    /// Every controller, in CLI order.
    pub const ALL: [ControllerKind; 2] = [ControllerKind::Rtdc, ControllerKind::Rc];

    /// `"rtdc"` or `"rc"`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Rtdc => "rtdc",
            ControllerKind::Rc => "rc",
        }
    }

    /// The parameter names in `--params` order.
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            ControllerKind::Rtdc => &RtdcParams::NAMES,
            ControllerKind::Rc => &RcParams::NAMES,
        }
    }

    /// Parses `"rtdc"` / `"rc"` (case-insensitive).
    pub fn parse(name: &str) -> Result<Self, ControlError> {
        match name.trim().to_ascii_lowercase().as_str() {
            "rtdc" => Ok(ControllerKind::Rtdc),
            "rc" => Ok(ControllerKind::Rc),
            _ => Err(ControlError::UnknownController {
                name: name.to_owned(),
            }),
        }
    }

    /// Validates a parameter vector (in [`ControllerKind::param_names`] order).
    pub fn spec(self, params: &[f64]) -> Result<ControllerSpec, ControlError> {
        let names = self.param_names();
        if params.len() != names.len() {
            return Err(ControlError::WrongParamCount {
                controller: self.name(),
                expected: names.len(),
                names: match self {
                    ControllerKind::Rtdc => "alpha,beta,gamma,k",
                    ControllerKind::Rc => "kp,ki,kd,k1,k2",
                },
                got: params.len(),
            });
        }
        Ok(match self {
            ControllerKind::Rtdc => ControllerSpec::Rtdc(
                RtdcParams {
                    alpha: params[0],
                    beta: params[1],
                    gamma: params[2],
                    k: params[3],
                }
                .check()?,
            ),
            ControllerKind::Rc => ControllerSpec::Rc(
                RcParams {
                    kp: params[0],
                    ki: params[1],
                    kd: params[2],
                    k1: params[3],
                    k2: params[4],
                }
                .check()?,
            ),
        })
    }

    /// Parses a comma-separated list such as `"1.5,0.2,3,40"` and validates it.
    pub fn parse_params(self, text: &str) -> Result<ControllerSpec, ControlError> {
        let mut values = Vec::new();
        for (i, part) in text.split(',').enumerate() {
            let part = part.trim();
            let v: f64 = part.parse().map_err(|_| ControlError::NotANumber {
                controller: self.name(),
                index: i + 1,
                name: self
                    .param_names()
                    .get(i)
                    .copied()
                    .unwrap_or("beyond the list"),
                text: part.to_owned(),
            })?;
            values.push(v);
        }
        self.spec(&values)
    }
}

/// A validated controller choice with its gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "controller", rename_all = "lowercase")]
pub enum ControllerSpec {
    /// RTDC.
    Rtdc(ValidRtdc),
    /// RC.
    Rc(ValidRc),
}

impl ControllerSpec {
    /// Which controller.
    pub fn kind(&self) -> ControllerKind {
        match self {
            ControllerSpec::Rtdc(_) => ControllerKind::Rtdc,
            ControllerSpec::Rc(_) => ControllerKind::Rc,
        }
    }

    /// The gains in `--params` order.
    pub fn values(&self) -> Vec<f64> {
        match self {
            ControllerSpec::Rtdc(p) => {
                let p = p.params();
                vec![p.alpha, p.beta, p.gamma, p.k]
            }
            ControllerSpec::Rc(p) => {
                let p = p.params();
                vec![p.kp, p.ki, p.kd, p.k1, p.k2]
            }
        }
    }

    /// `name(a,b,c,...)` with every gain in full (it parses back to the same gains), for names
    /// and logs.
    pub fn label(&self) -> String {
        let vals: Vec<String> = self.values().iter().map(|v| format!("{v}")).collect();
        format!("{}({})", self.kind().name(), vals.join(","))
    }

    /// `name(a, b, c, ...)` with every gain to 4 significant digits, for figure legends
    /// (`rtdc(52.37, 16.58, 25.66, 523.6)`; a gain below 1e-4 or from 1e4 up in scientific
    /// notation, `1.235e-7`); [`ControllerSpec::label`] has them in full.
    pub fn short_label(&self) -> String {
        let vals: Vec<String> = self
            .values()
            .iter()
            .map(|&v| tautline_model::format::significant(v, 4))
            .collect();
        format!("{}({})", self.kind().name(), vals.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_validate() {
        let s = ControllerKind::Rtdc.parse_params("1,2,3,40").unwrap();
        assert_eq!(s.values(), vec![1.0, 2.0, 3.0, 40.0]);
        assert_eq!(s.label(), "rtdc(1,2,3,40)");
        assert_eq!(s.short_label(), "rtdc(1, 2, 3, 40)");
        let t = ControllerKind::Rtdc
            .parse_params("52.36561234,16.58244,0.000213456,523.58771")
            .unwrap();
        assert_eq!(t.short_label(), "rtdc(52.37, 16.58, 0.0002135, 523.6)");
        let big = ControllerKind::Rc
            .parse_params("123456.7,0,1.23456e-9,9.99996,1")
            .unwrap();
        assert_eq!(big.short_label(), "rc(1.235e5, 0, 1.235e-9, 10, 1)");
        let edges = ControllerKind::Rc
            .parse_params("99999,0.0001,1e12,1e-300,100")
            .unwrap();
        assert_eq!(edges.short_label(), "rc(1e5, 0.0001, 1e12, 1e-300, 100)");
        let e = ControllerKind::Rtdc.parse_params("5,1,1,abc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "controller rtdc: parameter 4 (k) = \"abc\" is not a number"
        );
        let e = ControllerKind::Rc.parse_params("1,2,3,4,5,x").unwrap_err();
        assert!(
            e.to_string().contains("parameter 6 (beyond the list)"),
            "{e}"
        );
        let e = ControllerKind::Rtdc.parse_params("1,2,3").unwrap_err();
        assert!(e.to_string().contains("takes 4 parameters"), "{e}");
        assert!(e.to_string().contains("got 3"), "{e}");
        let e = ControllerKind::Rc.parse_params("1,2,-3,4,5").unwrap_err();
        assert_eq!(
            e,
            ControlError::BadParam {
                controller: "rc",
                name: "kd",
                value: -3.0,
                max: MAX_PARAM
            }
        );
        assert!(e.to_string().contains("kd = -3"), "{e}");
        let e = ControllerKind::Rc.parse_params("1,2,NaN,4,5").unwrap_err();
        assert!(e.to_string().contains("kd = NaN"), "{e}");
        let e = ControllerKind::Rc.parse_params("1,2,inf,4,5").unwrap_err();
        assert!(e.to_string().contains("kd = inf"), "{e}");
        let e = ControllerKind::Rc.parse_params("1,x,3,4,5").unwrap_err();
        assert!(e.to_string().contains("parameter 2 (ki) = \"x\""), "{e}");
        let e = ControllerKind::parse("pid").unwrap_err();
        assert!(e.to_string().contains("\"pid\""), "{e}");
        assert_eq!(ControllerKind::parse("RC").unwrap(), ControllerKind::Rc);
        assert!(
            RtdcParams {
                alpha: 0.0,
                beta: 0.0,
                gamma: 0.0,
                k: 2e12
            }
            .check()
            .is_err()
        );
    }

    #[test]
    fn algebraic_threshold() {
        let rc = |k2| {
            RcParams {
                kp: 1.0,
                ki: 1.0,
                kd: 1.0,
                k1: 1.0,
                k2,
            }
            .check()
            .unwrap()
        };
        assert!(rc(0.0).is_algebraic());
        assert!(rc(0.5 * K2_ALGEBRAIC_S).is_algebraic());
        assert!(!rc(K2_ALGEBRAIC_S).is_algebraic());
    }
}
