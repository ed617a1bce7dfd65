//! The paper's Euler-Lagrange model of a UAV with an off-center slung load (docs/model.md).
//!
//! Generalized coordinates `q = [x_q, y_q, z_q, φ, θ, ψ, α, β]` (UAV CoM in NED, ZYX Euler
//! angles, swing angles of the cable relative to NED). Everything is SI, angles in radians.

pub mod dynamics;
mod fast;
pub mod form;
pub mod kinematics;
pub mod lanes;
pub mod params;
pub mod state;
pub mod team;
mod trim;

pub use dynamics::{
    coriolis, energy, forward_dynamics, generalized_force, gravity, mass_matrix, tension, Energy,
    ExternalWrench, ModelError,
};
pub(crate) use fast::pack;
pub use fast::{accelerations, Forces, LoadMotion, ModelAt};
pub use form::{CableProperties, ModelForm, RigidLoad};
pub use kinematics::Kinematics;
pub use params::{Aero, Params};
pub use state::{State, Vector8};
pub use trim::hover_trim;
