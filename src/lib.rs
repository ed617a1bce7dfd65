//! uosl: a co-simulator for a quadrotor UAV carrying an off-center slung load.
//!
//! The paper's analytic Euler-Lagrange model ([`model`]) and an independent rapier3d rigid-body
//! world ([`plant::rapier`]) sit behind one [`plant::Plant`] trait; [`sim`] is the one loop that
//! drives them; [`validate`] compares them.
#![warn(missing_docs)]

pub mod actuators;
pub mod disturbance;
pub mod experiment;
pub mod metrics;
pub mod model;
pub mod plant;
pub mod record;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod sweep;
pub mod validate;
