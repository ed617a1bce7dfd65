//! A team's recording (docs/team.md 7): its samples, and its trajectory as CSV with the load's
//! columns first and then each vehicle's under a `v{i}_` prefix, in the one-vehicle names.

use std::path::Path;

use nalgebra::Vector3;

use crate::model::State;
use uosl_controllers::{Command, Reference};

/// What a team's recorders get at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamSample {
    /// Step index.
    pub step: u64,
    /// Time [s].
    pub time: f64,
    /// Each vehicle's true state.
    pub states: Vec<State>,
    /// Load position [m], NED.
    pub load_position: Vector3<f64>,
    /// Load velocity [m/s], NED.
    pub load_velocity: Vector3<f64>,
    /// Each cable's force on the load [N], averaged over the last step.
    pub tensions: Vec<Vector3<f64>>,
    /// Where each cable ends on the load [m], NED (the load's centre, or a rigid load's
    /// attachment).
    pub cable_ends: Vec<Vector3<f64>>,
    /// A rigid load's attitude, ZYX Euler angles [rad]; `None` for a point load.
    pub load_attitude: Option<Vector3<f64>>,
    /// Each vehicle's rotor thrusts as the plant gets them over the step that starts here [N].
    pub rotor_thrusts: Vec<[f64; 4]>,
    /// Each vehicle's controller command.
    pub commands: Vec<Command>,
    /// The load's reference.
    pub reference: Reference,
    /// The wind at the team [m/s].
    pub wind: Vector3<f64>,
    /// Kinetic plus potential energy [J] and the inputs' work so far [J].
    pub energy: (f64, f64),
}

impl TeamSample {
    /// Vehicle `i` as a one-vehicle sample (its state, its cable's force on the shared load,
    /// its rotors and command), for the recorders of one vehicle (the `.rrd`'s scene).
    pub fn vehicle(&self, i: usize) -> super::Sample {
        super::Sample {
            step: self.step,
            time: self.time,
            on_grid: true,
            state: self.states[i],
            load_position: self.load_position,
            load_velocity: self.load_velocity,
            cable_force: self.tensions[i],
            energy: crate::model::Energy::default(),
            input_work: 0.0,
            rotor_thrusts: self.rotor_thrusts[i],
            external: crate::model::ExternalWrench::default(),
            pushing: false,
            air: crate::environment::Air {
                wind: self.wind,
                ..Default::default()
            },
            command: self.commands.get(i).copied(),
            reference: Some(self.reference),
            cable: None,
            contact: None,
            // A rigid load: its attitude, and the cable drawn to its attachment.
            form: self
                .load_attitude
                .map(|a| crate::plant::FormReport::new(Some(a), None, 0.0, self.cable_ends[i])),
        }
    }
}

/// The one-vehicle state columns, in the order of `State::q` then `State::qdot`.
const STATE: [&str; 16] = [
    "x_q",
    "y_q",
    "z_q",
    "phi",
    "theta",
    "psi",
    "alpha",
    "beta",
    "x_q_dot",
    "y_q_dot",
    "z_q_dot",
    "phi_dot",
    "theta_dot",
    "psi_dot",
    "alpha_dot",
    "beta_dot",
];
/// Each vehicle's columns after its state.
const VEHICLE: [&str; 14] = [
    "tension_x",
    "tension_y",
    "tension_z",
    "tension",
    "f1",
    "f2",
    "f3",
    "f4",
    "collective",
    "tension_d_x",
    "tension_d_y",
    "tension_d_z",
    "phi_d",
    "theta_d",
];
/// The load's and the team's columns, after `t`.
const LOAD: [&str; 17] = [
    "xp_x",
    "xp_y",
    "xp_z",
    "xp_x_dot",
    "xp_y_dot",
    "xp_z_dot",
    "xp_x_d",
    "xp_y_d",
    "xp_z_d",
    "xp_x_dot_d",
    "xp_y_dot_d",
    "xp_z_dot_d",
    "wind_x",
    "wind_y",
    "wind_z",
    "energy_total",
    "input_work",
];

/// The header of a team of `n` vehicles.
pub fn team_columns(n: usize) -> Vec<String> {
    let mut h = vec!["t".to_string()];
    h.extend(LOAD.iter().map(|c| c.to_string()));
    for i in 0..n {
        h.extend(
            STATE
                .iter()
                .chain(VEHICLE.iter())
                .map(|c| format!("v{i}_{c}")),
        );
    }
    h
}

/// One sample's row, in the order of [`team_columns`].
pub fn team_row(s: &TeamSample) -> Vec<f64> {
    let r = &s.reference;
    let p_d = r.load_position.unwrap_or(Vector3::repeat(f64::NAN));
    let mut v = vec![s.time];
    v.extend(s.load_position.iter());
    v.extend(s.load_velocity.iter());
    v.extend(p_d.iter());
    v.extend(r.load_velocity.iter());
    v.extend(s.wind.iter());
    v.push(s.energy.0);
    v.push(s.energy.1);
    for (i, st) in s.states.iter().enumerate() {
        v.extend(st.q.iter());
        v.extend(st.qdot.iter());
        let t = s.tensions[i];
        v.extend(t.iter());
        v.push(t.norm());
        v.extend(s.rotor_thrusts[i]);
        let c = s.commands.get(i).copied().unwrap_or_default();
        v.push(c.collective);
        v.extend(c.tension_desired.iter());
        v.push(c.attitude_desired.x);
        v.push(c.attitude_desired.y);
    }
    v
}

/// Writes `samples` to `file` (whole, or not at all: written to a temporary name first), each
/// number in the one-vehicle CSV's shortest exact form; a reference position that the run
/// does not have is `NaN`.
pub fn write_team_csv(file: &Path, samples: &[TeamSample]) -> anyhow::Result<()> {
    let n = samples.first().map_or(0, |s| s.states.len());
    let mut text = team_columns(n).join(",");
    text.push('\n');
    for s in samples {
        for (j, x) in team_row(s).iter().enumerate() {
            if j > 0 {
                text.push(',');
            }
            super::csv::push_number(&mut text, *x);
        }
        text.push('\n');
    }
    super::write_atomic(file, text.as_bytes())?;
    Ok(())
}
