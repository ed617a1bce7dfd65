//! Drivers: what decides the rotor thrusts of each step. The open-loop schedule, or the
//! controllers (by time, with the paper's switch) behind the sensors, following a reference.
//! The controller registry (name → constructor) is here too.

mod agent;
mod ground_phase;
mod position;
mod reference;
mod registry;
mod schedule;
mod team;
mod trajectory;

pub use agent::{wrap_angle, ActionKind, AgentDriver};
pub use ground_phase::{GroundPhaseSettings, GroundPhases, Phase};
pub use position::PositionTracking;
pub use reference::{ReferenceProfile, ReferenceSegment};
pub use registry::{ControllerKind, ControllerSetup, NamedGains};
pub use schedule::{InputSchedule, InputSegment, SegmentInput};
pub use team::{Cooperative, Decentralised, Member, TeamActions, TeamAgent, TeamClock, TeamDriver};
pub use trajectory::{LoadPathSettings, LoadTrajectory, PathKind, PathPoint, PathRow};

use crate::environment::{perfect_estimate, Sensors};
use crate::model::{Params, State};
use crate::plant::CableReport;
use nalgebra::Vector3;
use uosl_controllers::{Command, Controller, Estimate, Reference};

/// What decides the rotor thrusts: an input schedule or a controller.
pub trait Driver: Send {
    /// Rotor thrusts for the step that starts at step `k` (time `t`), and the controller's
    /// command when one was computed. `cable` is the cable's mode and distance when it can go
    /// slack (the controller's sensors see the distance).
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        state: &State,
        cable: Option<CableReport>,
    ) -> ([f64; 4], Option<Command>);
    /// The reference at `t`, when there is one.
    fn reference(&self, _t: f64) -> Option<Reference> {
        None
    }
}

/// Open-loop driver: the schedule's thrusts at each step's start.
pub struct OpenLoop {
    /// Vehicle (for the mixer).
    pub params: Params,
    /// The schedule.
    pub inputs: InputSchedule,
    /// Step [s].
    pub dt: f64,
}

impl Driver for OpenLoop {
    fn drive(
        &mut self,
        _k: u64,
        t: f64,
        _state: &State,
        _cable: Option<CableReport>,
    ) -> ([f64; 4], Option<Command>) {
        (self.inputs.rotor_thrusts(&self.params, t, self.dt), None)
    }
}

/// Controllers by time: each stage runs from its start time on (the paper's E2 switches from
/// BS to the proposed controller mid-run).
pub struct ControllerSchedule {
    /// `(t_start [s], controller)` in time order; the first runs from t = 0.
    pub stages: Vec<(f64, Box<dyn Controller>)>,
}

impl ControllerSchedule {
    /// One controller for the whole run.
    pub fn single(c: Box<dyn Controller>) -> Self {
        Self {
            stages: vec![(0.0, c)],
        }
    }

    /// The controller active at `t`.
    pub fn active(&mut self, t: f64) -> &mut dyn Controller {
        let i = self
            .stages
            .iter()
            .rposition(|(t0, _)| *t0 <= t + 1e-12)
            .unwrap_or(0);
        self.stages[i].1.as_mut()
    }
}

/// What the controller sees at `t`: the sensors' estimate of `state` (perfect without sensors),
/// with the hook-load distance of a cable that can go slack, measured exactly (the swing
/// sensor's camera sees the load; its rate and delay are the swing channel's only for the
/// direction). Called once per plant step: the sensors keep their own rates and delays.
pub fn measure(
    sensors: Option<&mut Sensors>,
    t: f64,
    state: &State,
    cable: Option<CableReport>,
) -> Estimate {
    let mut estimate = match sensors {
        Some(s) => s.measure(t, state),
        None => perfect_estimate(state),
    };
    estimate.cable_distance = cable.map(|c| c.distance);
    estimate
}

/// The sensors with a memo of one step's estimate: step `k`'s estimate is measured the first
/// time anything asks for it (an observer outside the loop, or the driver's tick), and the same
/// estimate is given again, so looking at the estimate moves the sensors no further than the
/// run itself does.
#[derive(Default)]
pub struct StepSensors {
    sensors: Option<Sensors>,
    measured: Option<(u64, Estimate)>,
}

impl StepSensors {
    /// These sensors (`None`: perfect state feedback).
    pub fn new(sensors: Option<Sensors>) -> Self {
        Self {
            sensors,
            measured: None,
        }
    }

    /// The estimate at step `k` (time `t`) of `state` ([`measure`]), measured once per step.
    pub fn observe(
        &mut self,
        k: u64,
        t: f64,
        state: &State,
        cable: Option<CableReport>,
    ) -> Estimate {
        match self.measured {
            Some((at, e)) if at == k => e,
            _ => {
                let e = measure(self.sensors.as_mut(), t, state, cable);
                self.measured = Some((k, e));
                e
            }
        }
    }

    /// [`StepSensors::observe`] of `plant` as it is, at step `k` (time `t`): the estimate a
    /// run's next tick will see, for an observer outside the loop.
    pub fn observe_plant(&mut self, k: u64, t: f64, plant: &dyn crate::plant::Plant) -> Estimate {
        self.observe(k, t, &plant.state(), plant.cable())
    }
}

/// Closed-loop driver: every `control_every` steps the true state goes through the sensors
/// to the active controller, whose rotor thrusts are held until its next tick.
pub struct ClosedLoopDriver {
    /// The controllers.
    pub controllers: ControllerSchedule,
    /// The reference.
    pub reference: ReferenceProfile,
    /// Plant steps per controller tick.
    pub control_every: u64,
    /// Step [s].
    pub dt: f64,
    /// What the controllers see.
    pub sensors: StepSensors,
    /// A load position commanded from outside the scenario (the ROS node's `load_position`
    /// command, docs/ros.md 3), NED [m]. While it is set the reference holds the load there at
    /// rest: it replaces the reference's load position, and its velocity and acceleration
    /// feedforward are zero; yaw and the rest still come from the scenario. Only a run whose
    /// controllers carry the position loop flies it (`crate::assemble::commanded_run`).
    /// `None`: the scenario's reference.
    pub load_position_hold: Option<Vector3<f64>>,
    held: Option<Command>,
}

impl ClosedLoopDriver {
    /// A driver ticking the scheduled controllers every `control_every` steps of `dt`.
    pub fn new(
        controllers: ControllerSchedule,
        reference: ReferenceProfile,
        control_every: u64,
        dt: f64,
    ) -> Self {
        Self {
            controllers,
            reference,
            control_every: control_every.max(1),
            dt,
            sensors: StepSensors::default(),
            load_position_hold: None,
            held: None,
        }
    }

    /// The reference the controllers follow at `t`: the scenario's, or the commanded hold.
    fn reference_at(&self, t: f64) -> Reference {
        let r = self.reference.at(t);
        match self.load_position_hold {
            None => r,
            Some(p) => Reference {
                load_position: Some(p),
                load_velocity: Vector3::zeros(),
                load_acceleration: Vector3::zeros(),
                ..r
            },
        }
    }
}

impl Driver for ClosedLoopDriver {
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        state: &State,
        cable: Option<CableReport>,
    ) -> ([f64; 4], Option<Command>) {
        // The sensors run at every step (their own rates and delays), the controller at its tick.
        let estimate = self.sensors.observe(k, t, state, cable);
        if k.is_multiple_of(self.control_every) || self.held.is_none() {
            let period = self.dt * self.control_every as f64;
            let r = self.reference_at(t);
            let c = self.controllers.active(t);
            self.held = Some(c.update(&estimate, &r, period));
        }
        let cmd = self.held.expect("set above");
        (cmd.rotor_thrusts, Some(cmd))
    }

    fn reference(&self, t: f64) -> Option<Reference> {
        Some(self.reference_at(t))
    }
}
