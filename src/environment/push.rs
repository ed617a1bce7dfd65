//! Pushes (the paper excites the swing by hand): a force pulse of given impulse on the load or
//! the UAV, spread over `duration` seconds (one step when 0).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::model::ExternalWrench;

/// Which body is pushed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PushTarget {
    /// The load (force at its centre).
    #[default]
    Load,
    /// The UAV (force at its CoM).
    Uav,
}

/// One push.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// Start [s].
    pub time: f64,
    /// Length of the pulse [s]; 0 means one plant step.
    pub duration: f64,
    /// Impulse [N·s], NED.
    pub impulse: Vector3<f64>,
    /// Body.
    pub target: PushTarget,
}

impl Push {
    /// Adds this push's force over the step `[t, t + dt)`: the overlap of the step with the
    /// pulse, so the delivered impulse is exact for any dt.
    pub fn add_to(&self, w: &mut ExternalWrench, t: f64, dt: f64) {
        let len = if self.duration > 0.0 {
            self.duration
        } else {
            dt
        };
        let start = self.time;
        // A one-step pulse starts at the first step that begins at or after `time`.
        let (a, b) = if self.duration > 0.0 {
            (start, start + len)
        } else {
            (t, t + dt)
        };
        if self.duration <= 0.0 && !(t >= start - 1e-9 && t < start + dt - 1e-9) {
            return;
        }
        let overlap = (b.min(t + dt) - a.max(t)).max(0.0);
        if overlap <= 0.0 {
            return;
        }
        let force = self.impulse * (overlap / len / dt);
        match self.target {
            PushTarget::Load => w.load_force += force,
            PushTarget::Uav => w.uav_force += force,
        }
    }
}
