//! # tautline-planar
//!
//! Beyond the reduced model (4) of Liang, Bai & Meng (Drones 2025, 9(9), 617): the planar
//! tethered UAV of eq. (3) as physics, and the same UAV on a lumped-mass elastic cable with its own
//! dynamics, both driven by the paper's controllers (RTDC, RC) from `tautline-control`, unchanged.
//!
//! * [`planar`]: eq. (3) with a straight massless cable ([`PlanarPlant`], a `Plant<5>` of the
//!   workspace's driver), the altitude loop ([`AltitudeLoop`]), the x-channel adapter
//!   [`Channel`] that runs a `Controller<2, NC>` on a larger plant.
//! * [`cable`]: segment tension (Kelvin-Voigt, never pushing), node gravity and normal drag,
//!   generic over the dimension.
//! * [`system`]: the planar-cable system (winch, nodes, UAV), its state and integrators.
//! * [`catenary`]: the elastic catenary in closed form (Irvine) and the lumped cable's statics.
//! * [`run`]: set-up, closed-loop runs and the tension-transmission bench.
//! * [`response`]: readings of a step response (crossings, overshoot, ringing, a fit's error).
//! * [`tether`]: the cable parameters Table 1 does not print (`fixtures/planar/tether.json`).
//! * [`figures`]: cable shapes and the winch vs UAV-end tension (SVG + CSV).
//!
//! Conventions are the workspace's (docs/math.md chapter 0): `x` downwind, `y` up, the winch at
//! the origin, `u = -T/m`, tension `T >= 0`.

pub mod cable;
pub mod catenary;
pub mod error;
pub mod figures;
pub mod planar;
pub mod response;
pub mod run;
pub mod system;
pub mod tether;

pub use error::PlanarError;
pub use planar::{AltitudeLoop, Channel, Hover, PlanarPlant};
pub use run::{
    CABLE_DIVERGENCE_BOUND_M, CableShape, CableTable, Fopdt, MeshLimit, MeshReport, Model,
    PlanarMetrics, PlanarPoint, PlanarRun, PlanarSetup, TransmissionRun, transmission,
};
pub use system::{CableSystem, Integrator, MeshBooks, MeshChange, State};
pub use tether::{Tether, TetherParams, default_tether_path, load_tether};
