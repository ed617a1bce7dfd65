//! Controllers for a quadrotor UAV carrying an off-center slung load.
//!
//! This crate knows nothing of the plant that it drives (rapier or the analytic model), of files
//! or of logging: it maps an estimate and a reference to rotor thrusts. It depends on nalgebra only
//! and is `no_std` when its `std` feature is off.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod mixer;

pub use mixer::{Mixer, Wrench, ROTOR_YAW_SIGN};
