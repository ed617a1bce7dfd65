//! What surrounds the plant (docs/disturbances.md): disturbances, external wrenches on the UAV
//! and the load added to the rotor forces before each plant step (pushes, wind with its Dryden
//! gusts acting through drag, the rotors' downwash on the load, the ground's effect on the
//! rotors); the sensors between the true state and the controller; and the motors between the
//! mixer and the plant.

mod actuators;
mod downwash;
mod drag;
mod ground;
mod push;
mod recorded;
mod sensors;
mod team;
mod wind;

pub use actuators::{ActuatorSettings, Actuators};
pub use downwash::{
    stagnation_factor, wall_jet_momentum_integral, wall_jet_profile, wall_jet_speed, Downwash,
    DownwashSettings, MeanWake, MergedJet, RotorGeometry, RotorState, RotorWakeShape, TopHatWake,
    WakeAtLoad, WakeColumn, WakeModel, WakeTurbulence, MIN_CONVECTION_SPEED, WALL_JET_GROWTH,
};
pub use drag::DragModel;
pub use ground::Ground;
pub use push::{Push, PushTarget};
pub use recorded::{ForceFrame, RecordedForce, TimeSeries};
pub use sensors::{perfect_estimate, SensorChannel, SensorSettings, Sensors};
pub use team::{RotorFault, TeamEnvironment};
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
    /// Rotor wake at the load [m/s] (mean + turbulence).
    pub wake: Vector3<f64>,
    /// Its mean part [m/s].
    pub wake_mean: Vector3<f64>,
    /// Its turbulent part [m/s].
    pub wake_turbulence: Vector3<f64>,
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
    pub downwash: Option<Downwash>,
    /// The ground (ground effect; the wake's wall jet is the downwash's).
    pub ground: Option<Ground>,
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
        let ground_effect = self.ground.filter(|g| g.ground_effect);
        // The rotors' pose, only for the models that need it (the rotation costs sines).
        let rotors = (ground_effect.is_some() || self.downwash.is_some()).then(|| {
            (
                body_to_inertial(&s.attitude()),
                c.params.mixer().rotor_positions(),
            )
        });
        if let (Some(g), Some((r, offsets))) = (ground_effect, &rotors) {
            add_ground_effect(&mut w, &g, c, r, offsets);
        }
        let wake = match (&mut self.downwash, &rotors) {
            (Some(d), Some((r, rotor_offsets))) => {
                let rotors = rotor_offsets.map(|p| s.uav_position() + r * p);
                let rotor_state = RotorState {
                    rotation: r,
                    rotors: &rotors,
                    thrusts: c.rotor_thrusts,
                    drift: wind - s.uav_velocity(),
                };
                d.step(dt, &c.load_position, &c.load_velocity, &wind, &rotor_state)
            }
            _ => WakeAtLoad::default(),
        };
        let total = wake.mean + wake.turbulence;
        self.air = Air {
            wind,
            wake: total,
            wake_mean: wake.mean,
            wake_turbulence: wake.turbulence,
        };
        if let Some(drag) = &self.drag {
            w.uav_force += drag.uav_force(&s.uav_velocity(), &wind);
            w.load_force += drag.load_force(&c.load_velocity, &(wind + total));
        }
        w
    }

    /// Why the run cannot go on, if the UAV or the load is below the ground: nothing stops
    /// them there (docs/disturbances.md 4.4), so flying on would be a wrong answer.
    pub fn below_ground(&self, c: &Context) -> Option<String> {
        let g = self.ground?;
        let uav = c.state.uav_position();
        for (what, z) in [("UAV", uav.z), ("load", c.load_position.z)] {
            if g.clearance(z) < 0.0 {
                return Some(format!(
                    "the {what} is {:.3} m below the ground ([ground] height = {} m, NED): \
                     contact with the ground is not modelled",
                    -g.clearance(z),
                    g.height
                ));
            }
        }
        None
    }
}

/// The rotors' ground effect as a wrench on the UAV: each rotor's thrust raised by
/// [`Ground::thrust_gain`] at its height, along −body z at the rotor, so its moment about the
/// CoM comes with it (the rotors' drag torques are left as they are).
fn add_ground_effect(
    w: &mut ExternalWrench,
    g: &Ground,
    c: &Context,
    r: &nalgebra::Matrix3<f64>,
    rotor_offsets: &[Vector3<f64>; 4],
) {
    let radius = c.params.aero.rotor_radius;
    let uav = c.state.uav_position();
    for (offset, &t) in rotor_offsets.iter().zip(c.rotor_thrusts) {
        let height = g.clearance(uav.z + (r * offset).z);
        if t <= 0.0 || height <= 0.0 {
            continue;
        }
        let extra = Vector3::new(0.0, 0.0, -(Ground::thrust_gain(radius, height) - 1.0) * t);
        w.uav_force += r * extra;
        w.uav_torque += offset.cross(&extra);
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
