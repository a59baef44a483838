//! The planar-cable system: the lumped-mass cable of [`crate::cable`] between a winch and a far
//! end (the UAV, or a fixed point for the tests and the transmission bench), its state, its
//! right-hand side, and the fixed-step integrators compared in `docs/math.md` (classic RK4 and
//! velocity Verlet, both sub-stepped below the axial stability limit).
//!
//! Generic over the dimension `D` (axis 0 along the wind, axis `D - 1` vertical), so a 3-D
//! crosswind case is a new scenario, not a rewrite.

#![allow(
    clippy::needless_range_loop,
    reason = "the node arithmetic indexes several same-length arrays over the D axes in lockstep"
)]

use tautline_model::constants::GRAVITY_M_S2;
use tautline_model::drag::DragForm;
use tautline_model::signal::Signal;

use crate::cable::{CableConsts, node_load, segment, segment_energy};
use crate::planar::AltitudeLoop;

/// How the winch end (node 0, at the origin) behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WinchEnd {
    /// The drum does not turn: segment 0 keeps its rest length.
    Locked,
    /// The drum (reflected mass `mass_kg`, plus half a segment) pays out `s` against the winch
    /// force `F_w`: `m_w s'' = T_0 - F_w`; `F_w` follows the commanded tension through a
    /// first-order actuator, `tau_w F_w' = max(T_cmd, 0) - F_w` (a winch cannot push).
    Driven {
        /// Reflected drum mass (kg).
        mass_kg: f64,
        /// Actuator time constant (s).
        time_constant_s: f64,
    },
    /// As `Driven`, with the winch force equal to the command at once (the transmission bench
    /// steps the winch force itself).
    Direct {
        /// Reflected drum mass (kg).
        mass_kg: f64,
    },
}

/// The UAV at the far end.
#[derive(Debug, Clone, PartialEq)]
pub struct UavBody {
    /// UAV mass (kg) on which the drag `f` and disturbance `d` of eq. (4) act as accelerations.
    pub mass_kg: f64,
    /// Half the last segment's mass, carried by the UAV node (kg).
    pub extra_mass_kg: f64,
    /// Drag constant `c` (1/m) and form of eq. (4), used on every axis.
    pub drag_c_per_m: f64,
    /// Drag form.
    pub drag_form: DragForm,
    /// The disturbance `d(t)` (m/s^2) on axis 0.
    pub disturbance: Signal,
    /// The altitude loop.
    pub altitude: AltitudeLoop,
    /// Hover altitude (m): the altitude loop's set-point.
    pub hover_altitude_m: f64,
}

/// The far end (node `N`).
#[derive(Debug, Clone, PartialEq)]
pub enum FarEnd<const D: usize> {
    /// Held at this point.
    Fixed([f64; D]),
    /// The UAV.
    Uav(UavBody),
}

/// The wind along axis 0 that the cable nodes see.
#[derive(Debug, Clone, PartialEq)]
pub enum Wind {
    /// Still air.
    Calm,
    /// The wind whose drag on the UAV is the disturbance: `V = sign(d) sqrt(2 m |d| / (C rho S))`,
    /// `scale = 2 m / (C rho S)` (m).
    FromDisturbance {
        /// `d(t)` (m/s^2).
        disturbance: Signal,
        /// `2 m / (C_Dx rho S)` (m).
        scale_m: f64,
    },
}

impl Wind {
    /// Wind speed (m/s) at `t`.
    #[inline(always)]
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Wind::Calm => 0.0,
            Wind::FromDisturbance {
                disturbance,
                scale_m,
            } => {
                let d = disturbance.value(t);
                d.signum() * (scale_m * d.abs()).sqrt()
            }
        }
    }
}

/// The state: nodes `1..=N` (the far end last), the payout `s` (m) and its rate, the winch force
/// `F_w` (N) and the altitude integral (m s). Node 0 is the winch at the origin. The winch pays
/// out into segment 0 (rest length `L / N + s`), so a change at the winch travels along the cable
/// as a wave; the paid-out cable's own mass is neglected (the node masses stay `mu L / N`).
#[derive(Debug, Clone, PartialEq)]
pub struct State<const D: usize> {
    /// Positions of nodes `1..=N` (m).
    pub pos: Vec<[f64; D]>,
    /// Velocities of nodes `1..=N` (m/s).
    pub vel: Vec<[f64; D]>,
    /// Payout (m): segment 0's rest length is `L / N + s`.
    pub payout_m: f64,
    /// Payout rate (m/s).
    pub payout_rate_m_s: f64,
    /// Winch force (N).
    pub winch_force_n: f64,
    /// Altitude error integral (m s).
    pub altitude_integral_m_s: f64,
}

impl<const D: usize> State<D> {
    /// A state of `n` nodes at rest at the origin.
    pub fn zeros(n: usize) -> Self {
        Self::with_capacity(n, n)
    }

    /// [`Self::zeros`] with room for `cap` nodes, so that re-meshing at the winch
    /// ([`CableSystem::remesh`]) up to `cap` segments allocates nothing.
    pub fn with_capacity(n: usize, cap: usize) -> Self {
        let v = || {
            let mut v = Vec::with_capacity(cap.max(n));
            v.resize(n, [0.0; D]);
            v
        };
        Self {
            pos: v(),
            vel: v(),
            payout_m: 0.0,
            payout_rate_m_s: 0.0,
            winch_force_n: 0.0,
            altitude_integral_m_s: 0.0,
        }
    }

    /// `self = z + a k` (no allocation).
    #[inline(always)]
    fn set_axpy(&mut self, z: &Self, a: f64, k: &Self) {
        for (o, (p, q)) in self.pos.iter_mut().zip(z.pos.iter().zip(&k.pos)) {
            for j in 0..D {
                o[j] = p[j] + a * q[j];
            }
        }
        for (o, (p, q)) in self.vel.iter_mut().zip(z.vel.iter().zip(&k.vel)) {
            for j in 0..D {
                o[j] = p[j] + a * q[j];
            }
        }
        self.payout_m = z.payout_m + a * k.payout_m;
        self.payout_rate_m_s = z.payout_rate_m_s + a * k.payout_rate_m_s;
        self.winch_force_n = z.winch_force_n + a * k.winch_force_n;
        self.altitude_integral_m_s = z.altitude_integral_m_s + a * k.altitude_integral_m_s;
    }

    /// Room for `cap` nodes in total (allocates now, not when re-meshing).
    pub fn reserve_nodes(&mut self, cap: usize) {
        let extra = cap.saturating_sub(self.pos.len());
        self.pos.reserve_exact(extra);
        self.vel.reserve_exact(extra);
    }

    /// Drops node 1 (the first after the winch; no allocation).
    fn remove_first(&mut self) {
        self.pos.remove(0);
        self.vel.remove(0);
    }

    /// Inserts a node after the winch (no allocation within the capacity).
    fn insert_first(&mut self, p: [f64; D], v: [f64; D]) {
        self.pos.insert(0, p);
        self.vel.insert(0, v);
    }

    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.pos
            .iter()
            .chain(&self.vel)
            .all(|p| p.iter().all(|v| v.is_finite()))
            && self.payout_m.is_finite()
            && self.payout_rate_m_s.is_finite()
            && self.winch_force_n.is_finite()
            && self.altitude_integral_m_s.is_finite()
    }
}

/// The integrator of the planar-cable system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Classic RK4 (order 4), sub-stepped below its stability limit (default: see docs/math.md).
    #[default]
    Rk4,
    /// Velocity Verlet (order 2, symplectic without drag and damping); the other states by the
    /// explicit midpoint rule.
    Verlet,
    /// Linearly implicit (semi-implicit) backward Euler in the segment forces, Baraff and Witkin
    /// ("Large steps in cloth simulation", SIGGRAPH 1998): one Newton step of backward Euler with
    /// the segments' stiffness and damping linearised at the step's start, solved by a
    /// block-tridiagonal (Thomas) sweep in `O(N)`; gravity, drag and the UAV's forces explicit;
    /// the winch actuator exact. Order 1, stable for any step (see [`CableSystem::step`]).
    ImexEuler,
    /// The same with the trapezoidal weight `theta = 1/2` (A-stable, no damping of the stiff
    /// modes): order 2 for the linearised segment forces, order 1 in the explicit forces.
    ImexTrapezoid,
}

impl Integrator {
    /// True for the explicit integrators, whose sub-step is held below
    /// [`CableSystem::stable_step_s`].
    pub fn is_explicit(self) -> bool {
        matches!(self, Self::Rk4 | Self::Verlet)
    }
}

/// The cable, its two ends and the wind: everything the right-hand side reads.
#[derive(Debug, Clone, PartialEq)]
pub struct CableSystem<const D: usize> {
    /// Cable constants.
    pub consts: CableConsts,
    /// Winch end.
    pub winch: WinchEnd,
    /// Far end.
    pub far: FarEnd<D>,
    /// Wind on the nodes.
    pub wind: Wind,
}

/// Per-evaluation scratch: segment tensions and unit vectors (allocated once).
#[derive(Debug, Clone)]
pub struct Scratch<const D: usize> {
    /// Tension of each segment (N), from the last right-hand side evaluation.
    pub tension_n: Vec<f64>,
    unit: Vec<[f64; D]>,
    k: [State<D>; 4],
    tmp: State<D>,
    imex: Tridiagonal<D>,
}

/// The block-tridiagonal system of the semi-implicit step (one `D x D` block row per node,
/// preallocated; the winch's scalar row is eliminated first).
#[derive(Debug, Clone)]
struct Tridiagonal<const D: usize> {
    /// Diagonal blocks, then their inverses after the forward sweep.
    diag: Vec<[[f64; D]; D]>,
    /// Block `(i, i + 1)`.
    upper: Vec<[[f64; D]; D]>,
    /// Block `(i + 1, i)`.
    lower: Vec<[[f64; D]; D]>,
    /// Right-hand side, then the velocity increments.
    rhs: Vec<[f64; D]>,
}

/// The drum's scalar row of the semi-implicit step: the drum's mass (`None` for a locked
/// winch), the row's diagonal `a_s` and right-hand side `r_s`, and its coupling to node 1.
#[derive(Debug, Clone, Copy)]
struct DrumRow<const D: usize> {
    winch_m: Option<f64>,
    a_s: f64,
    r_s: f64,
    coupling: [f64; D],
}

impl<const D: usize> Tridiagonal<D> {
    fn with_capacity(n: usize, cap: usize) -> Self {
        let blocks = || {
            let mut v = Vec::with_capacity(cap.max(n));
            v.resize(n, [[0.0; D]; D]);
            v
        };
        let mut rhs = Vec::with_capacity(cap.max(n));
        rhs.resize(n, [0.0; D]);
        Self {
            diag: blocks(),
            upper: blocks(),
            lower: blocks(),
            rhs,
        }
    }

    fn remove_first(&mut self) {
        self.diag.remove(0);
        self.upper.remove(0);
        self.lower.remove(0);
        self.rhs.remove(0);
    }

    fn insert_first(&mut self) {
        self.diag.insert(0, [[0.0; D]; D]);
        self.upper.insert(0, [[0.0; D]; D]);
        self.lower.insert(0, [[0.0; D]; D]);
        self.rhs.insert(0, [0.0; D]);
    }
}

/// `a^-1` of a small non-singular matrix (Gauss-Jordan with partial pivoting).
#[inline(always)]
fn inverse<const D: usize>(mut a: [[f64; D]; D]) -> [[f64; D]; D] {
    let mut inv = [[0.0; D]; D];
    for i in 0..D {
        inv[i][i] = 1.0;
    }
    for col in 0..D {
        let mut piv = col;
        for r in col + 1..D {
            if a[r][col].abs() > a[piv][col].abs() {
                piv = r;
            }
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / a[col][col];
        for k in 0..D {
            a[col][k] *= d;
            inv[col][k] *= d;
        }
        for r in 0..D {
            if r != col {
                let f = a[r][col];
                if f != 0.0 {
                    for k in 0..D {
                        a[r][k] -= f * a[col][k];
                        inv[r][k] -= f * inv[col][k];
                    }
                }
            }
        }
    }
    inv
}

#[inline(always)]
fn mat_mul<const D: usize>(a: &[[f64; D]; D], b: &[[f64; D]; D]) -> [[f64; D]; D] {
    let mut c = [[0.0; D]; D];
    for i in 0..D {
        for k in 0..D {
            let aik = a[i][k];
            for j in 0..D {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

#[inline(always)]
fn mat_vec<const D: usize>(a: &[[f64; D]; D], x: &[f64; D]) -> [f64; D] {
    let mut y = [0.0; D];
    for i in 0..D {
        for j in 0..D {
            y[i] += a[i][j] * x[j];
        }
    }
    y
}

impl<const D: usize> Scratch<D> {
    /// Scratch for `segments` segments.
    pub fn new(segments: usize) -> Self {
        Self::with_capacity(segments, segments)
    }

    /// Scratch for `segments` segments with room for `cap` (re-meshing allocates nothing).
    pub fn with_capacity(segments: usize, cap: usize) -> Self {
        let z = || State::with_capacity(segments, cap);
        let cap = cap.max(segments);
        let mut tension_n = Vec::with_capacity(cap);
        tension_n.resize(segments, 0.0);
        let mut unit = Vec::with_capacity(cap);
        unit.resize(segments, [0.0; D]);
        Self {
            tension_n,
            unit,
            k: [z(), z(), z(), z()],
            tmp: z(),
            imex: Tridiagonal::with_capacity(segments, cap),
        }
    }

    fn remove_first(&mut self) {
        self.tension_n.remove(0);
        self.unit.remove(0);
        for k in self.k.iter_mut().chain(std::iter::once(&mut self.tmp)) {
            k.remove_first();
        }
        self.imex.remove_first();
    }

    fn insert_first(&mut self) {
        self.tension_n.insert(0, 0.0);
        self.unit.insert(0, [0.0; D]);
        for k in self.k.iter_mut().chain(std::iter::once(&mut self.tmp)) {
            k.insert_first([0.0; D], [0.0; D]);
        }
        self.imex.insert_first();
    }
}

/// What [`CableSystem::remesh`] did at the winch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshChange {
    /// Segment 0's rest length is within its window: nothing.
    None,
    /// Reel-in: node 1 was wound onto the drum, segments 0 and 1 merged.
    Removed,
    /// Pay-out: a node left the drum, segment 0 split.
    Inserted,
    /// Reel-in with one segment left: the whole cable is on the drum (the run cannot go on).
    ReeledIn,
    /// Pay-out beyond the segment cap: the cable would be longer than the run allows.
    PaidOut,
}

/// The books of the re-meshing at the winch: what crossed the drum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshBooks<const D: usize> {
    /// Nodes wound onto the drum.
    pub removed: usize,
    /// Nodes paid out from the drum.
    pub inserted: usize,
    /// Net cable mass wound onto the drum (kg): airborne node masses plus this is constant.
    pub wound_mass_kg: f64,
    /// Net momentum (kg m/s) the winch mount took from the airborne cable: the removed nodes'
    /// momenta less the inserted nodes'; airborne momentum plus this is unchanged by a re-mesh.
    pub mount_momentum: [f64; D],
}

impl<const D: usize> Default for MeshBooks<D> {
    fn default() -> Self {
        Self {
            removed: 0,
            inserted: 0,
            wound_mass_kg: 0.0,
            mount_momentum: [0.0; D],
        }
    }
}

/// What the far-end UAV's lift was at the last evaluation (N), for the records.
#[derive(Debug, Clone, Copy, Default)]
pub struct Lift(pub f64);

impl<const D: usize> CableSystem<D> {
    /// Segments `N`.
    pub fn segments(&self) -> usize {
        self.consts.segments
    }

    fn winch_mass(&self) -> Option<f64> {
        match self.winch {
            WinchEnd::Locked => None,
            WinchEnd::Driven { mass_kg, .. } | WinchEnd::Direct { mass_kg } => {
                Some(mass_kg + 0.5 * self.consts.node_mass_kg)
            }
        }
    }

    /// The shortest rest length of segment 0 (as a fraction of `L / N`) the sub-step of
    /// [`Self::stable_step_s`] stays stable for; a closed-loop run re-meshes there
    /// ([`Self::remesh`]) rather than reel in further.
    pub const MIN_REST_FRACTION: f64 = 0.5;

    /// Re-meshing at the winch: node 1 is wound onto the drum once segment 0's rest length
    /// falls below this fraction of `L / N` (the same as [`Self::MIN_REST_FRACTION`], so the
    /// sub-step of [`Self::stable_step_s`] stays stable for every mesh).
    pub const REMOVE_BELOW: f64 = Self::MIN_REST_FRACTION;

    /// Re-meshing at the winch: a node is paid out once segment 0's rest length exceeds this
    /// fraction of `L / N`. Above 1.5 by a quarter segment so that, with [`Self::REMOVE_BELOW`],
    /// the merged (< 1.5) and split (> 0.75) winch segments land a quarter segment inside the
    /// window: a winch oscillating about a threshold does not add and remove a node every step.
    pub const INSERT_ABOVE: f64 = 1.75;

    /// Node removal on reel-in and insertion on pay-out at the winch (the variable-length cable
    /// of Kamman and Huston, "Modeling of variable length towed and tethered cable systems",
    /// J. Guidance, Control, and Dynamics 22(4), 1999: the winch element's length varies, whole
    /// elements enter and leave at the winch). Interior nodes keep the mass `mu l`.
    ///
    /// * Reel-in, segment 0's rest `l + s < REMOVE_BELOW l` (and at least two segments): node 1
    ///   (within half a segment of the drum) is wound on; segments 0 and 1 become segment 0 of
    ///   rest `l + s + l` (the payout `s` grows by `l`, the unstretched airborne length does not
    ///   jump). Its mass goes to the drum's books and its momentum to the winch mount's.
    /// * Pay-out, `l + s > INSERT_ABOVE l`: a node leaves the drum on segment 0's chord where the
    ///   new segment 1 has rest `l` and the same strain as segment 0 (tension and elastic energy
    ///   unchanged), with the velocity interpolated between the cable leaving the drum (`s'`
    ///   along the chord) and node 1; its mass and momentum come from the drum and the mount.
    ///
    /// Exact by construction: airborne mass plus `books.wound_mass_kg`, and airborne momentum
    /// plus `books.mount_momentum`, are unchanged by a re-mesh; the unstretched airborne length
    /// `N l + s` is continuous. Not conserved: the removed node's kinetic energy (the drum's
    /// reflected mass `m_w` is held constant, the wound cable's inertia neglected, as is the
    /// paid-out cable's mass between re-meshes). `max_segments` caps the pay-out.
    pub fn remesh(
        &mut self,
        z: &mut State<D>,
        sc: &mut Scratch<D>,
        max_segments: usize,
        books: &mut MeshBooks<D>,
    ) -> MeshChange {
        if matches!(self.winch, WinchEnd::Locked) {
            return MeshChange::None;
        }
        let l = self.consts.segment_m;
        let rest0 = l + z.payout_m;
        let n = self.consts.segments;
        if rest0 < Self::REMOVE_BELOW * l {
            if n < 2 {
                return MeshChange::ReeledIn;
            }
            let m = self.consts.node_mass_kg;
            books.removed += 1;
            books.wound_mass_kg += m;
            for k in 0..D {
                books.mount_momentum[k] += m * z.vel[0][k];
            }
            z.remove_first();
            sc.remove_first();
            z.payout_m += l;
            self.consts.segments -= 1;
            MeshChange::Removed
        } else if rest0 > Self::INSERT_ABOVE * l {
            if n + 1 > max_segments {
                return MeshChange::PaidOut;
            }
            let p1 = z.pos[0];
            let v1 = z.vel[0];
            let len = p1.iter().map(|x| x * x).sum::<f64>().sqrt();
            // Fraction of the chord from the drum at which the new node sits.
            let a = (rest0 - l) / rest0;
            let mut p = [0.0; D];
            let mut v = [0.0; D];
            for k in 0..D {
                let u = if len > 0.0 { p1[k] / len } else { 0.0 };
                p[k] = a * p1[k];
                v[k] = (1.0 - a) * z.payout_rate_m_s * u + a * v1[k];
            }
            let m = self.consts.node_mass_kg;
            books.inserted += 1;
            books.wound_mass_kg -= m;
            for k in 0..D {
                books.mount_momentum[k] -= m * v[k];
            }
            z.insert_first(p, v);
            sc.insert_first();
            z.payout_m -= l;
            self.consts.segments += 1;
            MeshChange::Inserted
        } else {
            MeshChange::None
        }
    }

    /// Mass (kg) of the airborne system's nodes `1..=N` (the UAV with its half segment).
    pub fn airborne_mass_kg(&self) -> f64 {
        let n = self.consts.segments;
        (n - 1) as f64 * self.consts.node_mass_kg + self.far_mass_kg()
    }

    /// Mass (kg) of the far end's node: the UAV with its half segment; 0 for a fixed end.
    fn far_mass_kg(&self) -> f64 {
        match &self.far {
            FarEnd::Fixed(_) => 0.0,
            FarEnd::Uav(u) => u.mass_kg + u.extra_mass_kg,
        }
    }

    /// Mass (kg) of airborne node `i + 1` (`i` in `0..N`): a cable node's, or the far end's for
    /// the last.
    fn airborne_node_mass_kg(&self, i: usize) -> f64 {
        if i + 1 == self.consts.segments {
            self.far_mass_kg()
        } else {
            self.consts.node_mass_kg
        }
    }

    /// Linear momentum (kg m/s) of nodes `1..=N` at `z`.
    pub fn airborne_momentum(&self, z: &State<D>) -> [f64; D] {
        let n = self.consts.segments;
        let mut p = [0.0; D];
        for i in 0..n {
            let m = self.airborne_node_mass_kg(i);
            for k in 0..D {
                p[k] += m * z.vel[i][k];
            }
        }
        p
    }

    /// The largest stable sub-step (s) of the explicit integrators: `h omega <= 2` and
    /// `h lambda <= 2` combined, with `omega = 2 sqrt(EA / (l m))` the highest axial frequency and
    /// `lambda = 4 C / (l m)` the fastest damping rate of the chain, `m` its lightest mass and `l`
    /// the shortest rest length a driven winch may reach ([`Self::MIN_REST_FRACTION`] of `L / N`).
    pub fn stable_step_s(&self) -> f64 {
        let (omega, lambda) = self.stable_rates();
        2.0 / omega.hypot(lambda)
    }

    /// The two rates (1/s) that bound [`Self::stable_step_s`]: the stiffest segment's axial
    /// frequency `omega = 2 sqrt(k / m)` and its damping rate `lambda = 4 C / (l m)`.
    pub fn stable_rates(&self) -> (f64, f64) {
        let c = &self.consts;
        let mut m = c.node_mass_kg;
        if let Some(mw) = self.winch_mass() {
            m = m.min(mw);
        }
        if c.segments == 1 {
            // One segment: the lighter of its ends.
            m = self.winch_mass().unwrap_or(f64::INFINITY);
            if let FarEnd::Uav(u) = &self.far {
                m = m.min(u.mass_kg + u.extra_mass_kg);
            }
        }
        let l = match self.winch {
            WinchEnd::Locked => c.segment_m,
            _ => Self::MIN_REST_FRACTION * c.segment_m,
        };
        let k = c.axial_stiffness_n / l;
        let omega = 2.0 * (k / m).sqrt();
        let lambda = 4.0 * c.axial_damping_n_s / (l * m);
        (omega, lambda)
    }

    /// `z' = F(t, z)` with the commanded winch tension `cmd_n` (N); fills `out` and the segment
    /// tensions in `sc`; returns the UAV's lift (N; 0 without a UAV).
    pub fn rhs(
        &self,
        t: f64,
        z: &State<D>,
        cmd_n: f64,
        sc: &mut Scratch<D>,
        out: &mut State<D>,
    ) -> f64 {
        self.rhs_parts(t, z, cmd_n, &mut sc.tension_n, &mut sc.unit, out)
    }

    fn rhs_parts(
        &self,
        t: f64,
        z: &State<D>,
        cmd_n: f64,
        tension: &mut [f64],
        unit: &mut [[f64; D]],
        out: &mut State<D>,
    ) -> f64 {
        let c = &self.consts;
        let n = c.segments;
        let origin = [0.0; D];
        // Segments: 0 from the winch (rest l + s), then between the nodes.
        for j in 0..n {
            let (pa, va) = if j == 0 {
                (&origin, &origin)
            } else {
                (&z.pos[j - 1], &z.vel[j - 1])
            };
            // The winch pays out into segment 0: rest length l + s.
            let (rest, rate) = if j == 0 {
                (c.segment_m + z.payout_m, z.payout_rate_m_s)
            } else {
                (c.segment_m, 0.0)
            };
            let (tj, uj) = segment(c, pa, &z.pos[j], va, &z.vel[j], rest, rate);
            tension[j] = tj;
            unit[j] = uj;
        }
        let wind = self.wind.at(t);
        // Interior nodes 1..N-1 (index i - 1).
        let inv_m = 1.0 / c.node_mass_kg;
        for i in 1..n {
            let prev = if i == 1 { &origin } else { &z.pos[i - 2] };
            let mut f = node_load(c, prev, &z.pos[i], &z.vel[i - 1], wind);
            for k in 0..D {
                f[k] += tension[i] * unit[i][k] - tension[i - 1] * unit[i - 1][k];
            }
            out.pos[i - 1] = z.vel[i - 1];
            for k in 0..D {
                out.vel[i - 1][k] = f[k] * inv_m;
            }
        }
        // The far end.
        let mut lift = 0.0;
        let last = n - 1;
        match &self.far {
            FarEnd::Fixed(_) => {
                out.pos[last] = [0.0; D];
                out.vel[last] = [0.0; D];
                out.altitude_integral_m_s = 0.0;
            }
            FarEnd::Uav(u) => {
                let p = &z.pos[last];
                let v = &z.vel[last];
                let mass = u.mass_kg + u.extra_mass_kg;
                let mut f = [0.0; D];
                for k in 0..D {
                    f[k] = u.mass_kg * u.drag_form.accel(u.drag_c_per_m, v[k])
                        - tension[last] * unit[last][k];
                }
                f[0] += u.mass_kg * u.disturbance.value(t);
                let (u1, di) = if u.altitude.held {
                    (mass * GRAVITY_M_S2, 0.0)
                } else {
                    u.altitude.lift(
                        mass,
                        p[D - 1] - u.hover_altitude_m,
                        v[D - 1],
                        z.altitude_integral_m_s,
                    )
                };
                lift = u1;
                f[D - 1] += u1 - mass * GRAVITY_M_S2;
                out.pos[last] = *v;
                for k in 0..D {
                    out.vel[last][k] = f[k] / mass;
                }
                if u.altitude.held {
                    out.pos[last][D - 1] = 0.0;
                    out.vel[last][D - 1] = 0.0;
                }
                out.altitude_integral_m_s = di;
            }
        }
        // The winch.
        match self.winch {
            WinchEnd::Locked => {
                out.payout_m = 0.0;
                out.payout_rate_m_s = 0.0;
                out.winch_force_n = 0.0;
            }
            WinchEnd::Driven {
                time_constant_s, ..
            } => {
                let mw = self.winch_mass().unwrap_or(1.0);
                out.payout_m = z.payout_rate_m_s;
                out.payout_rate_m_s = (tension[0] - z.winch_force_n) / mw;
                out.winch_force_n = (cmd_n.max(0.0) - z.winch_force_n) / time_constant_s;
            }
            WinchEnd::Direct { .. } => {
                let mw = self.winch_mass().unwrap_or(1.0);
                out.payout_m = z.payout_rate_m_s;
                out.payout_rate_m_s = (tension[0] - cmd_n.max(0.0)) / mw;
                out.winch_force_n = 0.0;
            }
        }
        lift
    }

    /// One step of `dt` with the command held; returns the lift at the step's start.
    pub fn step(
        &self,
        integrator: Integrator,
        t: f64,
        dt: f64,
        z: &mut State<D>,
        cmd_n: f64,
        sc: &mut Scratch<D>,
    ) -> f64 {
        let Scratch {
            tension_n,
            unit,
            k,
            tmp,
            imex,
        } = sc;
        let [k1, k2, k3, k4] = k;
        match integrator {
            Integrator::ImexEuler | Integrator::ImexTrapezoid => {
                let theta = if integrator == Integrator::ImexEuler {
                    1.0
                } else {
                    0.5
                };
                let lift = self.rhs_parts(t, z, cmd_n, tension_n, unit, k1);
                self.imex_update(theta, dt, z, k1, tension_n, unit, cmd_n, imex);
                lift
            }
            Integrator::Rk4 => {
                let lift = self.rhs_parts(t, z, cmd_n, tension_n, unit, k1);
                tmp.set_axpy(z, 0.5 * dt, k1);
                self.rhs_parts(t + 0.5 * dt, tmp, cmd_n, tension_n, unit, k2);
                tmp.set_axpy(z, 0.5 * dt, k2);
                self.rhs_parts(t + 0.5 * dt, tmp, cmd_n, tension_n, unit, k3);
                tmp.set_axpy(z, dt, k3);
                self.rhs_parts(t + dt, tmp, cmd_n, tension_n, unit, k4);
                let w = dt / 6.0;
                // z += dt/6 (k1 + 2 k2 + 2 k3 + k4), field by field.
                for i in 0..z.pos.len() {
                    for j in 0..D {
                        z.pos[i][j] +=
                            w * (k1.pos[i][j] + 2.0 * (k2.pos[i][j] + k3.pos[i][j]) + k4.pos[i][j]);
                        z.vel[i][j] +=
                            w * (k1.vel[i][j] + 2.0 * (k2.vel[i][j] + k3.vel[i][j]) + k4.vel[i][j]);
                    }
                }
                let comb = |a: f64, b: f64, c: f64, d: f64| w * (a + 2.0 * (b + c) + d);
                z.payout_m += comb(k1.payout_m, k2.payout_m, k3.payout_m, k4.payout_m);
                z.payout_rate_m_s += comb(
                    k1.payout_rate_m_s,
                    k2.payout_rate_m_s,
                    k3.payout_rate_m_s,
                    k4.payout_rate_m_s,
                );
                z.winch_force_n += comb(
                    k1.winch_force_n,
                    k2.winch_force_n,
                    k3.winch_force_n,
                    k4.winch_force_n,
                );
                z.altitude_integral_m_s += comb(
                    k1.altitude_integral_m_s,
                    k2.altitude_integral_m_s,
                    k3.altitude_integral_m_s,
                    k4.altitude_integral_m_s,
                );
                lift
            }
            Integrator::Verlet => {
                // Kick-drift-kick; the accelerations read the half-step velocities.
                let lift = self.rhs_parts(t, z, cmd_n, tension_n, unit, k1);
                for i in 0..z.pos.len() {
                    for j in 0..D {
                        z.vel[i][j] += 0.5 * dt * k1.vel[i][j];
                        z.pos[i][j] += dt * z.vel[i][j];
                    }
                }
                z.payout_rate_m_s += 0.5 * dt * k1.payout_rate_m_s;
                z.payout_m += dt * z.payout_rate_m_s;
                // Midpoint rule for the first-order states.
                tmp.set_axpy(z, 0.0, k1);
                tmp.winch_force_n = z.winch_force_n + 0.5 * dt * k1.winch_force_n;
                tmp.altitude_integral_m_s =
                    z.altitude_integral_m_s + 0.5 * dt * k1.altitude_integral_m_s;
                self.rhs_parts(t + dt, tmp, cmd_n, tension_n, unit, k2);
                for i in 0..z.pos.len() {
                    for j in 0..D {
                        z.vel[i][j] += 0.5 * dt * k2.vel[i][j];
                    }
                }
                z.payout_rate_m_s += 0.5 * dt * k2.payout_rate_m_s;
                z.winch_force_n += dt * k2.winch_force_n;
                z.altitude_integral_m_s += dt * k2.altitude_integral_m_s;
                lift
            }
        }
    }

    /// The segment tensions (N) at `z` (for records; allocates nothing).
    pub fn tensions(&self, t: f64, z: &State<D>, sc: &mut Scratch<D>) {
        let Scratch {
            tension_n, unit, k, ..
        } = sc;
        self.rhs_parts(t, z, 0.0, tension_n, unit, &mut k[0]);
    }

    /// The semi-implicit update of [`Integrator::ImexEuler`] (`theta = 1`) and
    /// [`Integrator::ImexTrapezoid`] (`theta = 1/2`) from the right-hand side `a` at the step's
    /// start (`tension`, `unit` its segments). With `M` the masses (the drum's on the payout
    /// `s`), `f` every force at the start, and `K`, `B` the segments' stiffness and damping
    /// matrices there (axial `EA / l_j` and `C / l_j` along the segment, plus the geometric
    /// stiffness `T_j / |d_j|` across it; a segment shorter than its rest length adds nothing),
    /// the velocity increment
    /// solves
    ///
    /// ```text
    /// (M + theta h B + theta^2 h^2 K) dv = h (f - theta h K v),
    /// x += h (v + theta dv),   v += dv
    /// ```
    ///
    /// one Newton step of backward Euler (`theta = 1`) or of the trapezoidal rule (`1/2`) on the
    /// linearised segment forces. The payout enters segment 0 as a node moving along its unit
    /// vector (`g = (-1, u_0)` over `(s, x_1)`); its scalar row is eliminated first, then the
    /// `D x D` block rows by the Thomas sweep. The winch force is advanced exactly,
    /// `F_w = T + (F_w - T) exp(-h / tau_w)` with the held target `T = max(T_cmd, 0)`; the
    /// altitude integral by Euler. Nothing allocates.
    #[allow(
        clippy::too_many_arguments,
        reason = "the split borrows of the scratch, passed once per step"
    )]
    fn imex_update(
        &self,
        theta: f64,
        h: f64,
        z: &mut State<D>,
        a: &State<D>,
        tension: &[f64],
        unit: &[[f64; D]],
        cmd_n: f64,
        sys: &mut Tridiagonal<D>,
    ) {
        let mut drum = self.imex_masses(h, a, sys);
        self.imex_segments((theta, h), z, tension, unit, sys, &mut drum);
        self.imex_constraints(sys, &mut drum);
        let sigma = self.imex_solve(sys, &drum);
        self.imex_advance((theta, h), z, a, cmd_n, sys, sigma);
    }

    /// The masses of [`Self::imex_update`]'s system: the diagonal blocks `M`, no off-diagonal
    /// blocks, and the explicit force impulse `h f = h M a'` on the right; the drum's row
    /// (mass and impulse, no coupling yet) when the winch moves.
    fn imex_masses(&self, h: f64, a: &State<D>, sys: &mut Tridiagonal<D>) -> DrumRow<D> {
        let c = &self.consts;
        let n = c.segments;
        let last = n - 1;
        let mass = |i: usize| -> f64 {
            if i == last {
                match &self.far {
                    FarEnd::Fixed(_) => 1.0,
                    FarEnd::Uav(u) => u.mass_kg + u.extra_mass_kg,
                }
            } else {
                c.node_mass_kg
            }
        };
        let winch_m = self.winch_mass();
        // Diagonal masses and the explicit force impulse h f.
        for i in 0..n {
            let m = mass(i);
            let mut d = [[0.0; D]; D];
            for k in 0..D {
                d[k][k] = m;
            }
            sys.diag[i] = d;
            sys.upper[i] = [[0.0; D]; D];
            sys.lower[i] = [[0.0; D]; D];
            for k in 0..D {
                sys.rhs[i][k] = h * m * a.vel[i][k];
            }
        }
        let (a_s, r_s) = match winch_m {
            Some(mw) => (mw, h * mw * a.payout_rate_m_s),
            None => (1.0, 0.0),
        };
        DrumRow {
            winch_m,
            a_s,
            r_s,
            coupling: [0.0; D],
        }
    }

    /// Adds each stretched segment's linearised forces to [`Self::imex_update`]'s system: the
    /// block `W = theta h B + theta^2 h^2 K` on the diagonal of both its nodes and off it, and
    /// `-theta h^2 K v` on the right; segment 0's payout term enters the drum's row.
    fn imex_segments(
        &self,
        (theta, h): (f64, f64),
        z: &State<D>,
        tension: &[f64],
        unit: &[[f64; D]],
        sys: &mut Tridiagonal<D>,
        drum: &mut DrumRow<D>,
    ) {
        let c = &self.consts;
        let n = c.segments;
        let winch_m = drum.winch_m;
        let origin = [0.0; D];
        let th2 = theta * theta * h * h;
        for j in 0..n {
            let rest = if j == 0 {
                c.segment_m + z.payout_m
            } else {
                c.segment_m
            };
            let u = &unit[j];
            let pa = if j == 0 { &origin } else { &z.pos[j - 1] };
            let va = if j == 0 { &origin } else { &z.vel[j - 1] };
            let mut len2 = 0.0;
            let mut dv = [0.0; D];
            for k in 0..D {
                let d = z.pos[j][k] - pa[k];
                len2 += d * d;
                dv[k] = z.vel[j][k] - va[k];
            }
            // A stretched segment is linearised even where its damping clamps the tension to 0
            // (the spring is engaged); a slack one adds nothing.
            if len2 <= rest * rest {
                continue;
            }
            let ka = c.axial_stiffness_n / rest;
            let ca = c.axial_damping_n_s / rest;
            let kg = tension[j] / len2.sqrt();
            // The block W = theta h B + theta^2 h^2 K: axial (wa) along u, geometric (wg) across.
            let wa = theta * h * ca + th2 * ka;
            let wg = th2 * kg;
            let mut w = [[0.0; D]; D];
            for p in 0..D {
                for q in 0..D {
                    let uu = u[p] * u[q];
                    w[p][q] = (wa - wg) * uu + if p == q { wg } else { 0.0 };
                }
            }
            // K v: axial part on the elongation rate (with the payout for segment 0), geometric
            // part on the transverse relative velocity.
            let along: f64 = (0..D).map(|k| u[k] * dv[k]).sum();
            let e = along
                - if j == 0 && winch_m.is_some() {
                    z.payout_rate_m_s
                } else {
                    0.0
                };
            let mut kv = [0.0; D];
            for k in 0..D {
                kv[k] = ka * e * u[k] + kg * (dv[k] - along * u[k]);
            }
            let f = theta * h * h;
            for p in 0..D {
                for q in 0..D {
                    sys.diag[j][p][q] += w[p][q];
                }
                sys.rhs[j][p] -= f * kv[p];
            }
            if j >= 1 {
                for p in 0..D {
                    for q in 0..D {
                        sys.diag[j - 1][p][q] += w[p][q];
                        sys.upper[j - 1][p][q] = -w[p][q];
                        sys.lower[j - 1][p][q] = -w[p][q];
                    }
                    sys.rhs[j - 1][p] += f * kv[p];
                }
            } else if winch_m.is_some() {
                // g = (-1, u0): the drum's row and its coupling to node 1 (axial only).
                drum.a_s += wa;
                drum.r_s += f * ka * e;
                for k in 0..D {
                    drum.coupling[k] = -wa * u[k];
                }
            }
        }
    }

    /// Constraints of [`Self::imex_update`]'s system: a fixed far end does not move; a held
    /// altitude holds the UAV's vertical.
    fn imex_constraints(&self, sys: &mut Tridiagonal<D>, drum: &mut DrumRow<D>) {
        let last = self.consts.segments - 1;
        let (far_fixed, held) = match &self.far {
            FarEnd::Fixed(_) => (true, false),
            FarEnd::Uav(u) => (false, u.altitude.held),
        };
        let pin = |sys: &mut Tridiagonal<D>, coupling: &mut [f64; D], comp: usize| {
            for k in 0..D {
                sys.diag[last][comp][k] = 0.0;
                sys.diag[last][k][comp] = 0.0;
                if last >= 1 {
                    sys.lower[last - 1][comp][k] = 0.0;
                    sys.upper[last - 1][k][comp] = 0.0;
                }
            }
            sys.diag[last][comp][comp] = 1.0;
            sys.rhs[last][comp] = 0.0;
            if last == 0 {
                coupling[comp] = 0.0;
            }
        };
        if far_fixed {
            for comp in 0..D {
                pin(sys, &mut drum.coupling, comp);
            }
        } else if held {
            pin(sys, &mut drum.coupling, D - 1);
        }
    }

    /// Solves [`Self::imex_update`]'s system: eliminates the drum's row into node 1's, then the
    /// Thomas sweep (forward elimination with the diagonal blocks inverted, back substitution),
    /// leaving the velocity increments `dv` in `sys.rhs`. Returns the payout rate's increment.
    fn imex_solve(&self, sys: &mut Tridiagonal<D>, drum: &DrumRow<D>) -> f64 {
        let n = self.consts.segments;
        let last = n - 1;
        let DrumRow {
            winch_m,
            a_s,
            r_s,
            coupling,
        } = *drum;
        for p in 0..D {
            for q in 0..D {
                sys.diag[0][p][q] -= coupling[p] * coupling[q] / a_s;
            }
            sys.rhs[0][p] -= coupling[p] * r_s / a_s;
        }
        sys.diag[0] = inverse(sys.diag[0]);
        for i in 1..n {
            let m = mat_mul(&sys.lower[i - 1], &sys.diag[i - 1]);
            let mu = mat_mul(&m, &sys.upper[i - 1]);
            let mr = mat_vec(&m, &sys.rhs[i - 1]);
            for p in 0..D {
                for q in 0..D {
                    sys.diag[i][p][q] -= mu[p][q];
                }
                sys.rhs[i][p] -= mr[p];
            }
            sys.diag[i] = inverse(sys.diag[i]);
        }
        sys.rhs[last] = mat_vec(&sys.diag[last], &sys.rhs[last]);
        for i in (0..last).rev() {
            let ux = mat_vec(&sys.upper[i], &sys.rhs[i + 1]);
            let mut r = sys.rhs[i];
            for p in 0..D {
                r[p] -= ux[p];
            }
            sys.rhs[i] = mat_vec(&sys.diag[i], &r);
        }
        if winch_m.is_some() {
            let cd: f64 = (0..D).map(|k| coupling[k] * sys.rhs[0][k]).sum();
            (r_s - cd) / a_s
        } else {
            0.0
        }
    }

    /// The update of [`Self::imex_update`] from the increments `dv` in `sys.rhs` and `sigma` of
    /// the payout rate: `x += h (v + theta dv)`, `v += dv`; the winch force advanced exactly
    /// towards its held target, the altitude integral by Euler.
    fn imex_advance(
        &self,
        (theta, h): (f64, f64),
        z: &mut State<D>,
        a: &State<D>,
        cmd_n: f64,
        sys: &Tridiagonal<D>,
        sigma: f64,
    ) {
        let n = self.consts.segments;
        for i in 0..n {
            for k in 0..D {
                let dv = sys.rhs[i][k];
                z.pos[i][k] += h * (z.vel[i][k] + theta * dv);
                z.vel[i][k] += dv;
            }
        }
        z.payout_m += h * (z.payout_rate_m_s + theta * sigma);
        z.payout_rate_m_s += sigma;
        match self.winch {
            WinchEnd::Driven {
                time_constant_s, ..
            } => {
                let target = cmd_n.max(0.0);
                z.winch_force_n =
                    target + (z.winch_force_n - target) * (-h / time_constant_s).exp();
            }
            WinchEnd::Locked | WinchEnd::Direct { .. } => {}
        }
        z.altitude_integral_m_s += h * a.altitude_integral_m_s;
    }

    /// Mechanical energy (J) with the winch locked or held: kinetic energy of the nodes (and the
    /// drum), gravity, and the elastic energy of the stretched segments.
    pub fn energy(&self, z: &State<D>) -> f64 {
        let c = &self.consts;
        let n = c.segments;
        let mut e = 0.0;
        for i in 0..n {
            let m = self.airborne_node_mass_kg(i);
            let v2: f64 = z.vel[i].iter().map(|v| v * v).sum();
            e += 0.5 * m * v2 + m * c.gravity_m_s2 * z.pos[i][D - 1];
        }
        if let Some(mw) = self.winch_mass() {
            e += 0.5 * mw * z.payout_rate_m_s * z.payout_rate_m_s;
        }
        let origin = [0.0; D];
        for j in 0..n {
            let pa = if j == 0 { &origin } else { &z.pos[j - 1] };
            let rest = if j == 0 {
                c.segment_m + z.payout_m
            } else {
                c.segment_m
            };
            e += segment_energy(c, pa, &z.pos[j], rest);
        }
        e
    }
}
