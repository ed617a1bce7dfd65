//! uosl: a co-simulator for a quadrotor UAV carrying an off-center slung load.
//!
//! The paper's analytic Euler-Lagrange model ([`model`], [`plant::AnalyticPlant`]) and an
//! independent rapier3d rigid-body world ([`plant::RapierPlant`]) sit behind one
//! [`plant::Plant`] trait. A scenario file is read and checked by [`config`], turned into a
//! runnable [`sim::Run`] by the composition root [`assemble`], and driven by the one loop in
//! [`sim`]; [`experiment`], [`validate`], [`sweep`] and [`bench`] are the commands' library side.
//! `docs/architecture.md` has the layers; `tests/layers.rs` keeps the imports pointing down.
#![warn(missing_docs)]

pub mod assemble;
pub mod bench;
pub mod config;
pub mod contact;
pub mod drive;
pub mod environment;
pub mod episode;
pub mod experiment;
pub mod metrics;
pub mod model;
pub mod model_form_study;
pub mod plant;
pub mod record;
pub mod sim;
pub mod sweep;
pub mod validate;
pub mod variants;
pub mod wake_study;
