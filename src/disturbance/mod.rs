//! Disturbances: external wrenches on the UAV and the load, added to the rotor forces before
//! each plant step (DESIGN.md 1).

pub mod push;

pub use push::{Push, PushTarget};

use crate::model::ExternalWrench;

/// Every disturbance of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Disturbances {
    /// Pushes: impulses or force pulses at given times.
    pub pushes: Vec<Push>,
}

impl Disturbances {
    /// The external wrench over the step `[t, t + dt)`.
    pub fn wrench(&self, t: f64, dt: f64) -> ExternalWrench {
        let mut w = ExternalWrench::default();
        for p in &self.pushes {
            p.add_to(&mut w, t, dt);
        }
        w
    }
}
