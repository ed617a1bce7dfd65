//! What surrounds the plant (docs/disturbances.md): disturbances, external wrenches on the UAV
//! and the load added to the rotor forces before each plant step (pushes, wind with its Dryden
//! gusts acting through drag, the rotors' downwash on the load); the sensors between the true
//! state and the controller; and the motors between the mixer and the plant.

mod actuators;
mod downwash;
mod drag;
mod push;
mod recorded;
mod sensors;
mod wind;

pub use actuators::{ActuatorSettings, Actuators};
pub use downwash::DownwashModel;
pub use drag::DragModel;
pub use push::{Push, PushTarget};
pub use recorded::{ForceFrame, RecordedForce, TimeSeries};
pub use sensors::{perfect_estimate, SensorChannel, SensorSettings, Sensors};
pub use wind::{dryden_scales, Wind, WindSettings};

use nalgebra::Vector3;

use crate::model::{kinematics::body_to_inertial, ExternalWrench, Params, State};

/// What the disturbance models see of the plant at the start of a step.
pub struct Context<'a> {
    /// Vehicle.
    pub params: &'a Params,
    /// True state.
    pub state: &'a State,
    /// Load position [m].
    pub load_position: Vector3<f64>,
    /// Load velocity [m/s].
    pub load_velocity: Vector3<f64>,
    /// Rotor thrusts about to be applied [N].
    pub rotor_thrusts: &'a [f64; 4],
}

/// The air the disturbance models computed last (for recording).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Air {
    /// Wind at the UAV [m/s] (mean + gust).
    pub wind: Vector3<f64>,
    /// Rotor wake at the load [m/s].
    pub wake: Vector3<f64>,
}

/// Every disturbance of a run.
#[derive(Clone, Debug, Default)]
pub struct Disturbances {
    /// Pushes: impulses or force pulses at given times.
    pub pushes: Vec<Push>,
    /// Recorded forces and torques.
    pub forces: Vec<RecordedForce>,
    /// Wind (mean + turbulence); with `drag`, it pushes UAV and load.
    pub wind: Option<Wind>,
    /// A recorded wind at the UAV [m/s], NED, instead of `wind`.
    pub recorded_wind: Option<TimeSeries<3>>,
    /// Drag on UAV and load (relative to the air).
    pub drag: Option<DragModel>,
    /// Rotor downwash on the load (through the load's drag).
    pub downwash: Option<DownwashModel>,
    /// The air of the last step.
    pub air: Air,
}

impl Disturbances {
    /// The external wrench over the step `[t, t + dt)`; advances the turbulence.
    pub fn wrench(&mut self, t: f64, dt: f64, c: &Context) -> ExternalWrench {
        let mut w = ExternalWrench::default();
        for p in &self.pushes {
            p.add_to(&mut w, t, dt);
        }
        let s = c.state;
        if !self.forces.is_empty() {
            let r = body_to_inertial(&s.attitude());
            for f in &self.forces {
                f.add_to(&mut w, t, dt, &r);
            }
        }
        let wind = match (&self.recorded_wind, self.wind.as_mut()) {
            (Some(series), _) => series.at(t),
            (None, Some(wind)) => {
                wind.step(dt, -s.q[2], &s.uav_velocity());
                wind.velocity()
            }
            (None, None) => Vector3::zeros(),
        };
        let wake = match &self.downwash {
            Some(d) => {
                let r = body_to_inertial(&s.attitude());
                let rotors = c
                    .params
                    .mixer()
                    .rotor_positions()
                    .map(|p| s.uav_position() + r * p);
                d.velocity_at(&c.load_position, &r, &rotors, c.rotor_thrusts)
            }
            None => Vector3::zeros(),
        };
        self.air = Air { wind, wake };
        if let Some(drag) = &self.drag {
            w.uav_force += drag.uav_force(&s.uav_velocity(), &wind);
            w.load_force += drag.load_force(&c.load_velocity, &(wind + wake));
        }
        w
    }
}

/// What surrounds the plant: the vehicle (for the disturbance models), the disturbances and
/// the actuators.
#[derive(Clone, Debug)]
pub struct Environment {
    /// Vehicle.
    pub params: Params,
    /// Disturbances.
    pub disturbances: Disturbances,
    /// Motors.
    pub actuators: Actuators,
}
