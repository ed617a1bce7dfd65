//! What surrounds a team (docs/team.md 5): each vehicle's motors, a rotor that weakens in
//! flight, the wind through drag on every UAV and the load, and pushes on the load.

use nalgebra::Vector3;

use super::{Actuators, DragModel, Push, TimeSeries, Wind};
use crate::model::{ExternalWrench, State};
use crate::plant::TeamInput;

/// One rotor that loses thrust in flight: from `start_s` its thrust falls linearly over
/// `ramp_s` to `efficiency` of what the motor is commanded, and stays there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorFault {
    /// The rotor, 0 to 3 (quad-X numbering, docs/conventions.md 1.5).
    pub rotor: usize,
    /// When it starts to weaken [s].
    pub start_s: f64,
    /// How long it takes to reach `efficiency` [s] (0: at once).
    pub ramp_s: f64,
    /// The fraction of the commanded thrust it keeps, in [0, 1].
    pub efficiency: f64,
}

impl RotorFault {
    /// The fraction of its thrust the rotor delivers at `t`.
    pub fn factor(&self, t: f64) -> f64 {
        if t < self.start_s {
            1.0
        } else if self.ramp_s > 0.0 && t < self.start_s + self.ramp_s {
            1.0 - (1.0 - self.efficiency) * (t - self.start_s) / self.ramp_s
        } else {
            self.efficiency
        }
    }
}

/// Every disturbance and motor of a team's run.
#[derive(Clone, Debug, Default)]
pub struct TeamEnvironment {
    /// Each vehicle's motors.
    pub actuators: Vec<Actuators>,
    /// Each vehicle's weakening rotor, if it has one.
    pub faults: Vec<Option<RotorFault>>,
    /// Wind (mean and Dryden turbulence), one field over the whole team.
    pub wind: Option<Wind>,
    /// A recorded wind [m/s], NED, instead of `wind`.
    pub recorded_wind: Option<TimeSeries<3>>,
    /// Drag on every UAV and on the load, relative to the air.
    pub drag: Option<DragModel>,
    /// Pushes on the load.
    pub pushes: Vec<Push>,
    /// The wind of the last step [m/s].
    pub last_wind: Vector3<f64>,
}

impl TeamEnvironment {
    /// The input of the step `[t, t + dt)`: each vehicle's commanded thrusts through its
    /// motors and fault, and the external forces, into `input`.
    ///
    /// The wind is one field, frozen across the team: the turbulence's scale lengths (tens of
    /// metres and more) are far longer than the team, so every body sees the same air; it is
    /// advanced with the load's height and the team's mean velocity.
    #[allow(clippy::too_many_arguments)] // one stage, every fact it reads
    pub fn apply(
        &mut self,
        t: f64,
        dt: f64,
        states: &[State],
        load_position: &Vector3<f64>,
        load_velocity: &Vector3<f64>,
        commanded: &[[f64; 4]],
        input: &mut TeamInput,
    ) {
        for (i, cmd) in commanded.iter().enumerate() {
            let mut f = self.actuators[i].apply(cmd, dt);
            if let Some(fault) = &self.faults[i] {
                f[fault.rotor] *= fault.factor(t);
            }
            input.rotor_thrusts[i] = f;
        }
        let n = states.len().max(1) as f64;
        let mean_velocity = states.iter().map(State::uav_velocity).sum::<Vector3<f64>>() / n;
        let wind = match (&self.recorded_wind, self.wind.as_mut()) {
            (Some(series), _) => series.at(t),
            (None, Some(w)) => {
                w.step(dt, -load_position.z, &mean_velocity);
                w.velocity()
            }
            (None, None) => Vector3::zeros(),
        };
        self.last_wind = wind;
        let mut load = ExternalWrench::default();
        for p in &self.pushes {
            p.add_to(&mut load, t, dt);
        }
        input.load_force = load.load_force;
        for (i, s) in states.iter().enumerate() {
            input.uav_force[i] = self
                .drag
                .map_or(Vector3::zeros(), |d| d.uav_force(&s.uav_velocity(), &wind));
            input.uav_torque[i] = Vector3::zeros();
        }
        if let Some(d) = &self.drag {
            input.load_force += d.load_force(load_velocity, &wind);
        }
    }
}
