//! Plants: the system being controlled, behind one trait (DESIGN.md 3).
//!
//! Both plants report the same [`State`], so a comparison is one subtraction.

pub mod analytic;
pub mod rapier;

use nalgebra::Vector3;
use thiserror::Error;

use crate::model::{Energy, ExternalWrench, State};

pub use analytic::AnalyticPlant;
pub use rapier::{CableKind, RapierOptions, RapierPlant};

/// What drives the plant for one step: rotor thrusts plus external wrenches.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantInput {
    /// Rotor thrusts `F_1..F_4` [N] along body −z, quad-X numbering (EQUATIONS.md 1.5).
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

/// Work done on the system by the inputs, for energy balance checks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyBalance {
    /// Kinetic and potential energy now.
    pub energy: Energy,
    /// Work done by rotor forces and external wrenches since the start [J].
    pub input_work: f64,
}

/// The system being simulated: the analytic model or the rapier rigid-body world.
pub trait Plant {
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
}

/// Builds the plant of `kind` at `initial`.
pub fn build(
    kind: crate::scenario::PlantKind,
    params: &crate::model::Params,
    initial: State,
    rapier: &RapierOptions,
) -> Box<dyn Plant> {
    match kind {
        crate::scenario::PlantKind::Analytic => {
            Box::new(AnalyticPlant::new(params.clone(), initial))
        }
        crate::scenario::PlantKind::Rapier => {
            Box::new(RapierPlant::new(params.clone(), initial, *rapier))
        }
    }
}
