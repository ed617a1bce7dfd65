//! Plants: the system being controlled, behind one trait (docs/architecture.md 3).
//!
//! Both plants report the same [`State`], so a comparison is one subtraction.

pub mod analytic;
pub mod hybrid;
pub mod rapier;
pub mod team;

use nalgebra::Vector3;
use thiserror::Error;

use serde::{Deserialize, Serialize};

use crate::model::{hover_trim, Energy, ExternalWrench, Params, State, Vector8};
use uosl_controllers::Wrench;

pub use analytic::AnalyticPlant;
pub use hybrid::{Free, HybridPlant, Jerk};
pub use rapier::{step_together, CableKind, RapierOptions, RapierPlant, RapierTeamPlant};
pub use team::{OneVehicle, TeamAnalyticPlant, TeamInput, TeamPlant};

/// What drives the plant for one step: rotor thrusts plus external wrenches.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantInput {
    /// Rotor thrusts `F_1..F_4` [N] along body −z, quad-X numbering (docs/conventions.md 1.5).
    pub rotor_thrusts: [f64; 4],
    /// External forces on the UAV and the load (disturbances, pushes).
    pub external: ExternalWrench,
}

impl PlantInput {
    /// Whether every thrust and wrench component is finite. Plants refuse a non-finite input
    /// (`PlantError::InputNotFinite`) rather than step on it: rapier would quarantine a NaN
    /// force to zero and carry on, which is a silent wrong answer.
    pub fn is_finite(&self) -> bool {
        let e = &self.external;
        self.rotor_thrusts.iter().all(|f| f.is_finite())
            && e.uav_force.iter().all(|f| f.is_finite())
            && e.uav_torque.iter().all(|f| f.is_finite())
            && e.load_force.iter().all(|f| f.is_finite())
    }
}

/// A plant failure: the simulation cannot go on.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlantError {
    /// The state became NaN or infinite.
    #[error("{plant} plant diverged at t = {time:.4} s: the state is not finite")]
    Diverged {
        /// Which plant.
        plant: &'static str,
        /// Simulated time [s].
        time: f64,
    },
    /// The input (rotor thrusts or an external wrench) was NaN or infinite.
    #[error("{plant} plant was given a non-finite input at t = {time:.4} s (rotor thrusts or an external force)")]
    InputNotFinite {
        /// Which plant.
        plant: &'static str,
        /// Simulated time [s].
        time: f64,
    },
    /// The state left the domain where the model's coordinates are defined.
    #[error("{plant} plant left the model's domain at t = {time:.4} s: {reason}")]
    OutOfDomain {
        /// Which plant.
        plant: &'static str,
        /// Simulated time [s].
        time: f64,
        /// What went out of range.
        reason: String,
    },
}

/// Smallest cos θ and cos α the model's coordinates accept (docs/model.md 2.9): at ±90° the
/// Euler-rate matrix and the swing block of the mass matrix are singular.
pub const MIN_COS: f64 = 1e-3;
/// Farthest the UAV may be from the origin [m]: beyond it the run has left any flight.
pub const MAX_DISTANCE_M: f64 = 1e6;
/// Fastest the UAV or the load may move [m/s].
pub const MAX_SPEED_M_S: f64 = 1e4;
/// Fastest the attitude or the swing may turn [rad/s].
pub const MAX_RATE_RAD_S: f64 = 1e4;

/// The one domain check of both plants, after every step from `previous` to `state` over `dt`:
/// the state (and the load velocity and the input work) finite, θ and α away from ±90°, no
/// jump through ±90° within the step, and positions, speeds and rates within physical bounds.
/// Both plants fail the same way, with the time and the cause.
///
/// The jump test is what catches a rigid-body plant: its angles are read back from a rotation
/// (θ = asin(−R₃₁)) and a direction (α = −asin(n_y), β = atan2(n_x, n_z)), which never reach
/// ±90° but flip φ and ψ, or β, by π as the body or the cable passes through it. A change of φ,
/// ψ or β that the rates do not explain by more than π/2 is that flip.
///
/// `cosines` are `(cos θ, cos α)` of `state` when the caller has them already (the analytic
/// plant's end-of-step terms do); `None` computes them.
#[allow(clippy::too_many_arguments)] // one check, every fact it reads
pub fn check_domain(
    plant: &'static str,
    time: f64,
    state: &State,
    previous: &State,
    dt: f64,
    load_velocity: &Vector3<f64>,
    input_work: f64,
    cosines: Option<(f64, f64)>,
) -> Result<(), PlantError> {
    if !state.is_finite() || !load_velocity.iter().all(|v| v.is_finite()) || !input_work.is_finite()
    {
        return Err(PlantError::Diverged { plant, time });
    }
    let out = |reason: String| PlantError::OutOfDomain {
        plant,
        time,
        reason,
    };
    let (theta, alpha) = (state.q[4], state.q[6]);
    let (cos_theta, cos_alpha) = cosines.unwrap_or_else(|| (theta.cos(), alpha.cos()));
    if cos_theta < MIN_COS || cos_alpha < MIN_COS {
        return Err(out(format!(
            "θ = {:.2}°, α = {:.2}° (the ZYX Euler and swing coordinates are singular at ±90°)",
            theta.to_degrees(),
            alpha.to_degrees()
        )));
    }
    let unexplained = |i: usize| {
        let change = uosl_controllers::kinematics::wrap_angle(state.q[i] - previous.q[i]);
        let by_rate = 0.5 * (state.qdot[i] + previous.qdot[i]) * dt;
        uosl_controllers::kinematics::wrap_angle(change - by_rate).abs()
            > std::f64::consts::FRAC_PI_2
    };
    if unexplained(3) && unexplained(5) {
        return Err(out(format!(
            "θ = {:.2}°: the attitude passed through θ = ±90°, where the ZYX Euler angles are singular",
            theta.to_degrees()
        )));
    }
    if unexplained(7) {
        return Err(out(format!(
            "α = {:.2}°: the cable passed through α = ±90°, where the swing angles are singular",
            alpha.to_degrees()
        )));
    }
    let distance = state.uav_position().norm();
    if distance > MAX_DISTANCE_M {
        return Err(out(format!(
            "the UAV is {distance:.3e} m from the origin, beyond {MAX_DISTANCE_M:e} m"
        )));
    }
    let speed = state.uav_velocity().norm().max(load_velocity.norm());
    if speed > MAX_SPEED_M_S {
        return Err(out(format!(
            "a body moves at {speed:.3e} m/s, beyond the physical bound {MAX_SPEED_M_S:e} m/s"
        )));
    }
    let rate = state.qdot.fixed_rows::<5>(3).amax();
    if rate > MAX_RATE_RAD_S {
        return Err(out(format!(
            "an angle turns at {rate:.3e} rad/s, beyond the physical bound {MAX_RATE_RAD_S:e} rad/s"
        )));
    }
    Ok(())
}

/// Work done on the system by the inputs, for energy balance checks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBalance {
    /// Kinetic and potential energy now.
    pub energy: Energy,
    /// Work done by rotor forces and external wrenches since the start [J].
    pub input_work: f64,
}

/// The system being simulated: the analytic model or the rapier rigid-body world.
pub trait Plant: Send {
    /// A short name (`"analytic"` or `"rapier"`).
    fn name(&self) -> &'static str;
    /// The true state now.
    fn state(&self) -> State;
    /// Advances by `dt` seconds with `input` held constant (zero-order hold).
    fn step(&mut self, input: &PlantInput, dt: f64) -> Result<(), PlantError>;
    /// Force of the cable on the load [N], inertial, averaged over the last step
    /// (`m_p Δξ̇_p/Δt − m_p g e3 − f_p`); at t = 0, the model's instantaneous value at zero input.
    fn cable_tension(&self) -> Vector3<f64>;
    /// Load (CoM) position [m], NED, as the plant holds it.
    fn load_position(&self) -> Vector3<f64>;
    /// Load velocity [m/s], NED, as the plant holds it.
    fn load_velocity(&self) -> Vector3<f64>;
    /// Energy and the work done by the inputs so far.
    fn energy_balance(&self) -> EnergyBalance;
    /// The cable's mode and length as the bodies have it, for a cable that can go slack
    /// (the hybrid analytic plant, rapier's rope); `None` for a rigid link.
    fn cable(&self) -> Option<CableReport> {
        None
    }
    /// The load's contact with the surfaces (docs/contact.md), for a plant that has contact;
    /// `None` for one in free air.
    fn contact(&self) -> Option<crate::contact::ContactReport> {
        None
    }
    /// The rigid load's attitude, the cable's stretch and segments (docs/model_form.md 6), for
    /// a plant whose load or cable is beyond the paper's; `None` for the paper's.
    fn form(&self) -> Option<FormReport> {
        None
    }
    /// The plant as a rapier plant, for a batch that steps many rapier plants' engines
    /// together (`crate::episode`); `None` for any other plant.
    fn rapier_mut(&mut self) -> Option<&mut RapierPlant> {
        None
    }
    /// The plant as an analytic plant, for a batch that steps many analytic plants together
    /// (`crate::episode`); `None` for any other plant.
    fn analytic_mut(&mut self) -> Option<&mut AnalyticPlant> {
        None
    }
}

/// The bodies beyond the paper's model as a plant has them (docs/model_form.md 6): the rigid
/// load's attitude, the cable's stretch and its segments. Plain data (a sample copies it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormReport {
    /// The rigid load's attitude, ZYX Euler angles of its frame [rad]; `None` for a point load.
    pub load_attitude: Option<Vector3<f64>>,
    /// The rigid load's angular velocity in its own frame [rad/s]; `None` for a point load.
    pub load_body_rate: Option<Vector3<f64>>,
    /// The cable's path length through its nodes less its rest length [m] (negative while a
    /// link is slack).
    pub cable_stretch: f64,
    /// Where the cable ends on the load [m], NED: its attachment (the centre of a point load).
    pub cable_end: [f64; 3],
    /// How many of `segment_positions` are the cable's segments (0 for a massless cable).
    pub segments: usize,
    /// Each segment's centre [m], NED, from the hook down (the first `segments`).
    pub segment_positions: [[f64; 3]; rapier::MAX_CABLE_SEGMENTS],
}

impl FormReport {
    /// A report with no segments.
    pub fn new(
        load_attitude: Option<Vector3<f64>>,
        load_body_rate: Option<Vector3<f64>>,
        cable_stretch: f64,
        cable_end: Vector3<f64>,
    ) -> Self {
        Self {
            load_attitude,
            load_body_rate,
            cable_stretch,
            cable_end: cable_end.into(),
            segments: 0,
            segment_positions: [[0.0; 3]; rapier::MAX_CABLE_SEGMENTS],
        }
    }

    /// Segment `i`'s centre [m], NED, if the cable has it.
    pub fn segment(&self, i: usize) -> Option<Vector3<f64>> {
        (i < self.segments).then(|| Vector3::from(self.segment_positions[i]))
    }
}

/// A cable that can go slack, as the bodies have it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableReport {
    /// The hook-load distance is the cable length (within the plant's tolerance).
    pub taut: bool,
    /// Hook-load distance [m].
    pub distance: f64,
}

/// How the analytic plant models the cable (`[plant.analytic] cable`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnalyticCable {
    /// The paper's rigid link, which can push as well as pull (default).
    #[default]
    Rigid,
    /// Taut while it pulls, slack (free bodies) when it would push, with an inelastic jerk
    /// when it comes taut again (`plant::hybrid`).
    Hybrid,
}

/// Settings of the analytic plant (`[plant.analytic]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticOptions {
    /// The cable model.
    pub cable: AnalyticCable,
}

/// Which plant runs a scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The rapier3d rigid-body world (the independent engine).
    #[default]
    Rapier,
    /// RK4 on the paper's Euler-Lagrange model.
    Analytic,
}

impl PlantKind {
    /// Both plants.
    pub const ALL: [PlantKind; 2] = [PlantKind::Rapier, PlantKind::Analytic];

    /// `"rapier"` or `"analytic"`.
    pub fn name(&self) -> &'static str {
        match self {
            PlantKind::Rapier => "rapier",
            PlantKind::Analytic => "analytic",
        }
    }
}

impl std::str::FromStr for PlantKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown plant `{s}`, expected rapier or analytic"))
    }
}

/// A trimmed hover at rest, `height` [m] above the origin (NED z = −height), level, the load
/// hanging straight down, and the rotor thrusts that hold it there ([`hover_trim`] through
/// the mixer): an equilibrium of both plants, so they can step it for ever (benches, tests).
pub fn trimmed_hover(p: &Params, height: f64) -> (State, PlantInput) {
    let mut q = Vector8::zeros();
    q[2] = -height;
    let state = State::new(q, Vector8::zeros());
    let (up, torque) = hover_trim(p, &state);
    let input = PlantInput {
        rotor_thrusts: p.mixer().thrusts(&Wrench {
            collective: -up,
            torque,
        }),
        ..Default::default()
    };
    (state, input)
}
