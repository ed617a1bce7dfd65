//! Controllers for a quadrotor UAV carrying an off-center slung load.
//!
//! This crate knows nothing of the plant that it drives (rapier or the analytic model), of files
//! or of logging: it maps an [`Estimate`] and a [`Reference`] to a [`Command`]. It depends on
//! nalgebra only and is `no_std` when its `std` feature is off.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod baselines;
pub mod cascade;
pub mod gains;
pub mod kinematics;
pub mod mixer;
pub mod position;
pub mod team;

pub use cascade::{CascadeController, CascadeGains, CascadeOptions};
pub use gains::{GainError, GainInfo, Tunable};
pub use mixer::{Mixer, MixerInverse, Wrench, ROTOR_YAW_SIGN};

use nalgebra::{Vector2, Vector3};

/// What the controller knows of the vehicle (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    /// Gravity [m/s²], along +z (NED).
    pub gravity: f64,
    /// UAV mass `m_q` [kg].
    pub uav_mass: f64,
    /// UAV principal inertia [kg·m²], FRD.
    pub uav_inertia: Vector3<f64>,
    /// Load mass `m_p` [kg].
    pub load_mass: f64,
    /// Cable length `l` [m].
    pub cable_length: f64,
    /// Hook offset `L` [m], body FRD.
    pub suspension_point: Vector3<f64>,
    /// Rotor arm `l_r` [m].
    pub arm_length: f64,
    /// Rotor torque/thrust ratio `c_q` [m].
    pub torque_ratio: f64,
    /// Per-rotor thrust limit [N].
    pub max_rotor_thrust: f64,
}

impl VehicleModel {
    /// The vehicle's mixer.
    pub fn mixer(&self) -> Mixer {
        Mixer::new(self.arm_length, self.torque_ratio)
    }
}

/// The state as the controller sees it (measured or estimated, not the truth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// UAV CoM velocity `ξ̇_q` [m/s], NED.
    pub uav_velocity: Vector3<f64>,
    /// UAV CoM position `ξ_q` [m], NED (used by position-holding baselines only).
    pub uav_position: Vector3<f64>,
    /// Euler angles `η` [rad].
    pub attitude: Vector3<f64>,
    /// Euler rates `η̇` [rad/s].
    pub attitude_rates: Vector3<f64>,
    /// Swing angles `σ = [α, β]` [rad] (inertial, docs/conventions.md 1.2).
    pub swing_angles: Vector2<f64>,
    /// Swing rates `σ̇` [rad/s].
    pub swing_rates: Vector2<f64>,
    /// Measured hook-load distance [m], when a sensor gives it (a cable that can go slack);
    /// `None`: the cable is taken as taut at its length.
    pub cable_distance: Option<f64>,
}

/// What the controller is asked to do.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// Desired load velocity `ξ̇_pd` [m/s], NED.
    pub load_velocity: Vector3<f64>,
    /// Desired load acceleration `ξ̈_pd` [m/s²] (the paper uses 0).
    pub load_acceleration: Vector3<f64>,
    /// Desired load position `ξ_pd` [m], NED, when the reference is a position or a trajectory:
    /// a [`position::LoadPositionLoop`] then adds its feedback to `load_velocity` (which holds
    /// the trajectory's velocity as feedforward). `None`: a velocity reference (the paper's).
    pub load_position: Option<Vector3<f64>>,
    /// Desired yaw `ψ_d` [rad].
    pub yaw: f64,
    /// Desired attitude `η_d` [rad], used when the outer and middle loops are off (E1).
    pub attitude: Vector3<f64>,
    /// `η̇_d` [rad/s] of a shaped attitude reference (outer loops off).
    pub attitude_rates: Vector3<f64>,
    /// `η̈_d` [rad/s²] of a shaped attitude reference (outer loops off).
    pub attitude_accel: Vector3<f64>,
    /// Collective thrust `F_l` [N] (negative up), used when the outer loops are off.
    pub collective: f64,
}

/// Every loop internal of one tick, so it can be logged, plus the rotor thrusts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Rotor thrusts `F_1..F_4` [N] after saturation.
    pub rotor_thrusts: [f64; 4],
    /// Collective thrust `F_l` [N] (negative up) before saturation.
    pub collective: f64,
    /// Body torque `τ_b` [N·m] before saturation.
    pub body_torque: Vector3<f64>,
    /// Desired tension vector `F_td` [N] (cable on load, inertial).
    pub tension_desired: Vector3<f64>,
    /// Desired swing angles `σ_d` [rad].
    pub swing_desired: Vector2<f64>,
    /// Commanded swing acceleration `σ̈_cmd` [rad/s²].
    pub swing_accel_cmd: Vector2<f64>,
    /// Virtual swing input `σ̈_v` [rad/s²].
    pub swing_accel_virtual: Vector2<f64>,
    /// Desired hook acceleration `ξ̈_d` [m/s²].
    pub hook_accel_desired: Vector3<f64>,
    /// Thrust vector after the constraint `F_ld^r` [N].
    pub thrust_vector: Vector3<f64>,
    /// Desired attitude `η_d` [rad].
    pub attitude_desired: Vector3<f64>,
    /// Tracking part of the attitude acceleration `η̈_tr` [rad/s²].
    pub attitude_accel_tr: Vector3<f64>,
    /// Estimated cable force on the load `F_t` [N], inertial (`None`: the controller has none).
    pub tension_estimate: Option<Vector3<f64>>,
    /// Cable torque in Euler coordinates `τ_Ft` [N·m].
    pub cable_torque: Vector3<f64>,
    /// True when a guard or a limit engaged this tick (P1-P3, P6).
    pub saturated: bool,
}

impl Command {
    /// Signed scalar tension estimate `n·F_t` [N] (negative when taut), if there is one.
    pub fn tension_scalar(&self, swing: &Vector2<f64>) -> Option<f64> {
        self.tension_estimate
            .map(|f| kinematics::cable_direction(swing).dot(&f))
    }
}

/// A controller: estimate and reference in, command out. `dt` is the time since the last call [s].
pub trait Controller: Send {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// One tick.
    fn update(&mut self, estimate: &Estimate, reference: &Reference, dt: f64) -> Command;
    /// Forget any internal state (filters, integrators).
    fn reset(&mut self) {}
    /// The mass [kg] by which this law turns `Reference::load_acceleration` into the force it
    /// asks for: a decentralised team feeds each member its share of the internal force
    /// through it (docs/team.md 4.1). `None`: the law's feedforward is not one mass's force.
    fn feedforward_mass(&self) -> Option<f64> {
        None
    }
}
