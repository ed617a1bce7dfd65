//! The driver of a learning agent (`crate::episode`): the agent's action, held over one
//! controller period, behind the scenario's sensors and reference. The action is rotor
//! thrusts, a wrench mixed with the controllers' own saturation, or a desired attitude flown by
//! the scenario's attitude loop (docs/learning.md 2).

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;

use super::{Driver, ReferenceProfile, StepSensors};
use crate::environment::Sensors;
use crate::model::State;
use crate::plant::CableReport;
use uosl_controllers::mixer::saturate;
use uosl_controllers::{Command, Controller, Estimate, Mixer, Reference};

/// What an agent's action is (docs/learning.md 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionKind {
    /// Four rotor thrusts `F_1..F_4` [N] (quad-X numbering).
    RotorThrusts,
    /// Collective thrust `F_up` [N, positive up] and body torque `τ_b` [N·m, FRD], mixed by the
    /// exact allocation with the controllers' saturation priority (docs/controller.md P6).
    Wrench,
    /// Desired roll, pitch, yaw `η_d` [rad] and collective `F_up` [N, positive up], flown by the
    /// scenario controller's attitude loop (its outer loops off, as in the paper's E1).
    Attitude,
}

impl ActionKind {
    /// Every kind, in documentation order.
    pub const ALL: [ActionKind; 3] = [Self::RotorThrusts, Self::Wrench, Self::Attitude];

    /// The name in the Python API (`"rotor_thrusts"`, `"wrench"`, `"attitude"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::RotorThrusts => "rotor_thrusts",
            Self::Wrench => "wrench",
            Self::Attitude => "attitude",
        }
    }
}

impl fmt::Display for ActionKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ActionKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown action space {s:?} (one of rotor_thrusts, wrench, attitude)")
            })
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    // Most angles already are (and need no division).
    if a > -PI && a <= PI {
        return a;
    }
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// Holds the agent's action and turns it into rotor thrusts at each controller tick. The
/// sensors are measured once per plant step, whether the agent (an observation) or the tick
/// asks first, so an agent sees exactly what a built-in controller would.
pub struct AgentDriver {
    kind: ActionKind,
    /// The action in physical units (see [`ActionKind`]), held until the next one.
    action: [f64; 4],
    attitude_loop: Option<Box<dyn Controller>>,
    mixer: Mixer,
    max_rotor_thrust: f64,
    /// The reference (the agent's task).
    pub reference: ReferenceProfile,
    /// What the agent and the tick see, measured once per plant step.
    pub sensors: StepSensors,
    control_every: u64,
    dt: f64,
    held: Option<Command>,
}

impl AgentDriver {
    /// A driver for actions of `kind`, ticking every `control_every` plant steps of `dt`. The
    /// attitude kind needs `attitude_loop` (a controller whose outer loops are off).
    #[allow(clippy::too_many_arguments)] // the parts of one driver, each named
    pub fn new(
        kind: ActionKind,
        attitude_loop: Option<Box<dyn Controller>>,
        mixer: Mixer,
        max_rotor_thrust: f64,
        reference: ReferenceProfile,
        sensors: Option<Sensors>,
        control_every: u64,
        dt: f64,
    ) -> Self {
        Self {
            kind,
            action: [0.0; 4],
            attitude_loop,
            mixer,
            max_rotor_thrust,
            reference,
            sensors: StepSensors::new(sensors),
            control_every: control_every.max(1),
            dt,
            held: None,
        }
    }

    /// The action kind.
    pub fn kind(&self) -> ActionKind {
        self.kind
    }

    /// Plant steps per controller tick.
    pub fn control_every(&self) -> u64 {
        self.control_every
    }

    /// The next action, in physical units; it takes effect at the next tick.
    pub fn set_action(&mut self, action: [f64; 4]) {
        self.action = action;
    }

    /// The command for the held action at a tick at `t` with estimate `e`.
    fn command(&mut self, t: f64, e: &Estimate) -> Command {
        let a = self.action;
        match self.kind {
            ActionKind::RotorThrusts => Command {
                rotor_thrusts: a,
                ..Default::default()
            },
            ActionKind::Wrench => {
                let torque = Vector3::new(a[1], a[2], a[3]);
                let (rotor_thrusts, saturated) =
                    saturate(&self.mixer, -a[0], &torque, self.max_rotor_thrust);
                Command {
                    rotor_thrusts,
                    collective: -a[0],
                    body_torque: torque,
                    saturated,
                    ..Default::default()
                }
            }
            ActionKind::Attitude => {
                // Yaw is asked for as an angle in (−π, π]: fly the nearest equivalent of it.
                let yaw = e.attitude.z + wrap_angle(a[2] - e.attitude.z);
                let attitude = Vector3::new(a[0], a[1], yaw);
                let r = Reference {
                    attitude,
                    yaw,
                    collective: -a[3],
                    ..self.reference.at(t)
                };
                let period = self.dt * self.control_every as f64;
                self.attitude_loop
                    .as_mut()
                    .expect("the attitude action kind is built with its attitude loop")
                    .update(e, &r, period)
            }
        }
    }
}

impl Driver for AgentDriver {
    fn drive(
        &mut self,
        k: u64,
        t: f64,
        state: &State,
        cable: Option<CableReport>,
    ) -> ([f64; 4], Option<Command>) {
        let e = self.sensors.observe(k, t, state, cable);
        if k.is_multiple_of(self.control_every) || self.held.is_none() {
            self.held = Some(self.command(t, &e));
        }
        let cmd = self.held.expect("set above");
        (cmd.rotor_thrusts, Some(cmd))
    }

    fn reference(&self, t: f64) -> Option<Reference> {
        Some(self.reference.at(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_angles_in_the_half_open_circle() {
        use std::f64::consts::PI;
        for (a, w) in [(0.0, 0.0), (PI, PI), (-PI, PI), (3.0 * PI, PI), (0.5, 0.5)] {
            assert!(
                (wrap_angle(a) - w).abs() < 1e-12,
                "{a} -> {}",
                wrap_angle(a)
            );
        }
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn names_round_trip() {
        for k in ActionKind::ALL {
            assert_eq!(k.name().parse::<ActionKind>(), Ok(k));
        }
        assert!("thrust".parse::<ActionKind>().is_err());
    }
}
