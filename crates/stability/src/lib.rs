//! Stability of the tethered-UAV tension loop (Liang, Bai, Meng, Drones 2025, 9(9), 617).
//!
//! Two answers side by side:
//! - [`guub`]: the paper's sufficient conditions (14)-(17) of Theorem 1, with `theta1`, `theta2`,
//!   the ultimate bound, a fitness penalty (Remark 5) and a feasibility search with an analytic
//!   certificate.
//! - [`dde`] + [`loops`] + [`report`]: the exact answer for the loop linearised about hover: its
//!   rightmost characteristic roots (Chebyshev collocation of the infinitesimal generator, faer
//!   eigenvalues, Newton refinement), spectral abscissa and delay margin.
//!
//! - [`certificate`]: a proof that the loop decays at least at a given rate for every plant delay
//!   and frozen coupling of a box (or the reason it cannot be proven).
//!
//! [`dde`] is generic (any linear DDE with discrete delays); [`loops`] alone knows the controllers.

pub mod certificate;
pub mod cheb;
pub mod complex;
pub mod count;
pub mod dde;
pub mod error;
pub mod guub;
pub mod loops;
pub mod plot;
pub mod report;
pub mod scan;

pub use certificate::{
    Certificate, CertificateBox, CertificateOptions, CertificateReport, Undecided, certify,
    proven_roots_right_of,
};
pub use complex::C64;
pub use count::{abscissa_by_count, roots_right_of};
pub use dde::{Crossing, LinearDde, Root, RootOptions, Spectrum};
pub use error::StabilityError;
pub use guub::{
    ConditionMargin, FeasibilityReport, GainBox, GuubReport, GuubSettings, ValidGuubSettings,
};
pub use loops::{
    EquivalentPid, LinearLoop, LoopDelays, LoopGains, Poly, QuasiPolynomial, RcGains, RtdcGains,
};
pub use plot::{StabilityMap, plot_roots, plot_stability_map, stability_map};
pub use report::{StabilityReport, analyse, spectral_abscissa};
pub use scan::{FrozenGScan, frozen_g_scan};
