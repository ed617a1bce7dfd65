//! Pushes (the paper excites the swing by hand): a force pulse of given impulse on the load or
//! the UAV, spread over `duration` seconds (one step of the scenario's own step when the file
//! says 0, fixed when it is loaded: docs/disturbances.md 1).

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

/// One push: a rectangular force pulse of `impulse` over `[time, time + duration)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// Start [s].
    pub time: f64,
    /// Length of the pulse [s], > 0 ([`Push::one_step`] makes the scenario file's "0: one
    /// step" into a length once, from the scenario's own step).
    pub duration: f64,
    /// Impulse [N·s], NED.
    pub impulse: Vector3<f64>,
    /// Body.
    pub target: PushTarget,
}

/// Overlaps of a step with a pulse shorter than this fraction of the step are round-off of
/// the step grid (`k·dt + dt` against `(k + 1)·dt`), not a part of the pulse.
const OVERLAP_ROUNDOFF: f64 = 1e-9;

impl Push {
    /// The push a scenario file gives with duration 0 ("one plant step"), made a pulse of one
    /// step `dt` of the scenario's own step grid: it starts at the first step `k·dt` at or
    /// after `time` and lasts `dt`. Fixed when the scenario is loaded, so that a run at another
    /// step (`--dt`, `validate`'s reference at dt/16 and its convergence table) gets the same
    /// pulse, the same impulse over the same interval, rather than one step of its own.
    pub fn one_step(time: f64, impulse: Vector3<f64>, target: PushTarget, dt: f64) -> Self {
        // The first step time at or after `time` (within 1e-9 s, as the loop's steps are
        // `k·dt`); none before the run starts.
        let mut k = ((time - 1e-9) / dt).ceil().max(0.0);
        while k > 0.0 && (k - 1.0) * dt >= time - 1e-9 {
            k -= 1.0;
        }
        while k * dt < time - 1e-9 {
            k += 1.0;
        }
        let start = k * dt;
        if start >= time + dt - 1e-9 {
            // More than a step before the run: it never acts (a pulse wholly before t = 0).
            return Self {
                time,
                duration: dt,
                impulse,
                target,
            };
        }
        Self {
            time: start,
            duration: dt,
            impulse,
            target,
        }
    }

    /// Adds this push's force over the step `[t, t + dt)`: its mean over the step, the part of
    /// the impulse delivered in the step's overlap with the pulse divided by `dt`, so the
    /// delivered impulse is exact for any dt.
    pub fn add_to(&self, w: &mut ExternalWrench, t: f64, dt: f64) {
        let (a, b) = (self.time, self.time + self.duration);
        let overlap = b.min(t + dt) - a.max(t);
        if overlap <= OVERLAP_ROUNDOFF * dt {
            return;
        }
        let force = self.impulse * (overlap / self.duration / dt);
        match self.target {
            PushTarget::Load => w.load_force += force,
            PushTarget::Uav => w.uav_force += force,
        }
    }
}
