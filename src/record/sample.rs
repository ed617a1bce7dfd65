//! What recorders see: one [`Sample`] per recorded step, handed to a [`Recorder`].

use nalgebra::Vector3;

use crate::contact::ContactReport;
use crate::environment::Air;
use crate::model::{Energy, ExternalWrench, State};
use crate::plant::{CableReport, FormReport};
use uosl_controllers::{Command, Reference};

/// What recorders see at each sample time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Step index.
    pub step: u64,
    /// Simulated time [s] (`step_index · dt`).
    pub time: f64,
    /// On the run's sample grid (every `sample_every` steps). Samples off the grid exist only
    /// because a recorder asked for them ([`Recorder::wants`]).
    pub on_grid: bool,
    /// True state.
    pub state: State,
    /// Load position as the plant holds it [m].
    pub load_position: Vector3<f64>,
    /// Load velocity as the plant holds it [m/s].
    pub load_velocity: Vector3<f64>,
    /// Force of the cable on the load [N], inertial, mean over the last step.
    pub cable_force: Vector3<f64>,
    /// Energy now.
    pub energy: Energy,
    /// Work done by the inputs since t = 0 [J].
    pub input_work: f64,
    /// Rotor thrusts applied from this time on [N].
    pub rotor_thrusts: [f64; 4],
    /// Disturbance wrench applied from this time on (pushes, drag, downwash).
    pub external: ExternalWrench,
    /// A push acts during the step from this time.
    pub pushing: bool,
    /// Wind at the UAV and rotor wake at the load [m/s].
    pub air: Air,
    /// The controller's last command with its loop internals (closed loop only).
    pub command: Option<Command>,
    /// The reference at this time (closed loop only).
    pub reference: Option<Reference>,
    /// The cable's mode and hook-load distance, for a cable that can go slack.
    pub cable: Option<CableReport>,
    /// The load's contact with the surfaces, for a plant with contact.
    pub contact: Option<ContactReport>,
    /// The rigid load and the cable beyond the paper's model, for a plant that has them.
    pub form: Option<FormReport>,
}

impl Sample {
    /// Scalar tension `n·F_t` [N]; negative when taut (docs/conventions.md 1.3).
    pub fn tension(&self) -> f64 {
        let n = crate::model::kinematics::cable_direction(&self.state.swing_angles());
        n.dot(&self.cable_force)
    }

    /// Distance of the load from its desired position `‖ξ_p − ξ_pd‖` [m], when the reference
    /// is a position.
    pub fn load_position_error(&self) -> Option<f64> {
        self.reference
            .and_then(|r| r.load_position)
            .map(|p| (self.load_position - p).norm())
    }
}

/// Something that listens to samples (csv writer, in-memory trajectory, ...).
pub trait Recorder {
    /// Called with every sample built, in order: those on the run's grid, and those off it that
    /// some recorder asked for (check [`Sample::on_grid`]).
    fn record(&mut self, sample: &Sample) -> anyhow::Result<()>;
    /// Whether this recorder wants a sample at step `step` (time `time`) off the grid, e.g. a
    /// 60 Hz scene (default: no).
    fn wants(&self, _step: u64, _time: f64) -> bool {
        false
    }
}

/// Keeps every sample in memory.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    /// Samples in time order.
    pub samples: Vec<Sample>,
}

impl Recorder for Trajectory {
    fn record(&mut self, sample: &Sample) -> anyhow::Result<()> {
        if sample.on_grid {
            self.samples.push(*sample);
        }
        Ok(())
    }
}

/// Sends each sample to several recorders.
pub struct Tee<'a>(pub Vec<&'a mut dyn Recorder>);

impl Recorder for Tee<'_> {
    fn record(&mut self, s: &Sample) -> anyhow::Result<()> {
        for r in self.0.iter_mut() {
            r.record(s)?;
        }
        Ok(())
    }

    fn wants(&self, step: u64, time: f64) -> bool {
        self.0.iter().any(|r| r.wants(step, time))
    }
}

/// The pairs of samples of `a` and `b` at the times they share (to 1e-9 s): what a comparison
/// of two runs compares.
pub fn shared<'a>(a: &'a Trajectory, b: &'a Trajectory) -> Vec<(&'a Sample, &'a Sample)> {
    let mut out = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.samples.len() && j < b.samples.len() {
        let (sa, sb) = (&a.samples[i], &b.samples[j]);
        if (sa.time - sb.time).abs() < 1e-9 {
            out.push((sa, sb));
            i += 1;
            j += 1;
        } else if sa.time < sb.time {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}
