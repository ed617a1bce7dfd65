//! Open-loop input schedules: piecewise-constant rotor thrusts or wrenches.

use nalgebra::Vector3;

use crate::model::Params;
use uosl_controllers::Wrench;

/// What one open-loop segment applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentInput {
    /// Rotor thrusts [N].
    RotorThrusts([f64; 4]),
    /// Collective thrust [N, positive up] and body torque [N·m], mixed into rotor thrusts by
    /// the exact inverse mixer (docs/controller.md 3 step 15).
    Wrench {
        /// Collective thrust [N], positive up.
        collective_up: f64,
        /// Body torque [N·m], FRD.
        body_torque: Vector3<f64>,
    },
}

/// One segment of an open-loop schedule, active for `t < t_end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSegment {
    /// End time [s].
    pub t_end: f64,
    /// What it applies.
    pub input: SegmentInput,
}

/// Piecewise-constant open-loop inputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputSchedule {
    /// Segments in time order; the last one covers the scenario's end.
    pub segments: Vec<InputSegment>,
}

impl InputSchedule {
    /// Rotor thrusts for the step that starts at `t` (sampled at the step's start: a zero-order
    /// hold, so both plants see the same sequence at equal dt).
    pub fn rotor_thrusts(&self, params: &Params, t: f64, dt: f64) -> [f64; 4] {
        let seg = self
            .segments
            .iter()
            .find(|s| t < s.t_end - 1e-6 * dt)
            .or(self.segments.last());
        match seg.map(|s| s.input) {
            None => [0.0; 4],
            Some(SegmentInput::RotorThrusts(f)) => f,
            Some(SegmentInput::Wrench {
                collective_up,
                body_torque,
            }) => params.mixer().thrusts(&Wrench {
                collective: -collective_up,
                torque: body_torque,
            }),
        }
    }
}
