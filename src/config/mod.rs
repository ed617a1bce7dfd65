//! Reading and validating the files a user writes: scenarios, vehicles and sweeps.
//!
//! This module is the only one that knows the file formats. It reads TOML with serde
//! (`deny_unknown_fields`), applies `--set KEY=VALUE` edits, checks every field, and hands the
//! rest of the program typed, validated descriptions in SI units and radians: a [`Scenario`]
//! (one run), a vehicle's [`Params`], a [`Sweep`]. Every error names the file, the field and the
//! reason ([`ConfigError`]). It builds nothing that runs: the composition root
//! (`crate::assemble`) turns a [`Scenario`] into a plant, a driver and an environment.

mod error;
mod form;
mod scenario;
mod schema;
mod set;
mod sweep;
mod table;
mod team;
mod vehicle;

use std::path::PathBuf;

use nalgebra::Vector3;

pub use error::{excerpt, ConfigError, MAX_EXCERPT_CHARS};
pub use set::set_path;
pub use sweep::{Sweep, SweepMode, Vary, VaryKind};
pub use team::{TeamLaw, TeamSettings, MAX_VEHICLES};
pub use vehicle::load_vehicle;

/// Largest `results.csv` read back (by `sweep-merge`) [bytes].
pub const MAX_RESULTS_BYTES: u64 = 1 << 30;

/// Reads a sweep's `results.csv` for merging: a regular file of at most
/// [`MAX_RESULTS_BYTES`], in a complete output directory (one with its manifest), so a shard
/// that was still being written, or was killed, is refused by name.
pub fn read_results(file: &std::path::Path) -> Result<String, ConfigError> {
    let dir = file.parent().unwrap_or(std::path::Path::new("."));
    if !crate::record::output::is_complete(dir) {
        return Err(ConfigError::Read {
            file: file.to_path_buf(),
            reason: format!(
                "its directory has no {}: the sweep that wrote it did not finish",
                crate::record::output::MANIFEST
            ),
        });
    }
    error::read_text_limited(file, MAX_RESULTS_BYTES)
}

use crate::drive::{ControllerKind, LoadPathSettings, NamedGains, ReferenceSegment};
use crate::environment::{
    ActuatorSettings, DownwashSettings, Ground, Push, RecordedForce, SensorSettings, TimeSeries,
    WindSettings,
};
use crate::metrics::MetricDef;
use crate::model::{Params, State};
use crate::plant::{AnalyticOptions, PlantKind, RapierOptions};
use uosl_controllers::{CascadeOptions, VehicleModel};

/// A loaded and validated scenario: everything one run needs, in SI units and radians.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it came from (for messages and relative paths).
    pub file: PathBuf,
    /// A short name for reports and output directories.
    pub name: String,
    /// What the scenario shows.
    pub description: String,
    /// The vehicle, after the scenario's overrides.
    pub params: Params,
    /// Simulated time [s].
    pub duration: f64,
    /// Seed of every random process of the run (wind, sensors).
    pub seed: u64,
    /// Initial state.
    pub initial: State,
    /// Where the load starts when not at the cable's end (`[initial] load_position`, NED [m]):
    /// the cable starts slack (docs/contact.md 2).
    pub initial_load_position: Option<Vector3<f64>>,
    /// The surfaces the bodies can touch (`[ground]`, `[[obstacles]]`; docs/contact.md).
    pub terrain: crate::contact::Terrain,
    /// The plant and its step.
    pub plant: PlantSettings,
    /// Sample period of the recorded trajectory [s], a whole multiple of the step.
    pub sample: f64,
    /// What decides the rotor thrusts.
    pub drive: Drive,
    /// External forces: pushes, wind, drag, downwash.
    pub disturbances: DisturbanceSettings,
    /// What the controller's sensors add (perfect by default).
    pub sensors: SensorSettings,
    /// Motor lag and thrust limits.
    pub actuators: ActuatorSettings,
    /// Metrics computed over the run.
    pub metrics: Vec<MetricDef>,
    /// What a run writes besides its trajectory and metrics.
    pub record: RecordSettings,
    /// Bounds on the work of one run.
    pub limits: Limits,
    /// Several vehicles carrying one load (`[team]`, `[[vehicles]]`; docs/team.md 6); `None`:
    /// one vehicle, the paper's system.
    pub team: Option<TeamSettings>,
}

/// Default of `[limits] max_steps`: 1e8 engine steps, minutes of wall time.
pub const DEFAULT_MAX_STEPS: u64 = 100_000_000;
/// Default of `[limits] max_samples`: 1e7 recorded samples, about 10 GB of CSV.
pub const DEFAULT_MAX_SAMPLES: u64 = 10_000_000;

/// Default of `[limits] max_series_rows`: rows of one recorded time series (a force, the wind,
/// a load path), 1e6 (about 17 minutes at 1 ms; about 60 MB in memory). A step looks its rows
/// up by bisection, so their number costs memory, not time per step.
pub const DEFAULT_MAX_SERIES_ROWS: u64 = 1_000_000;

/// `[limits]`: a run refuses to start when it would do more work than this (so no accepted
/// input can hang the program or fill the disk). Raise them in the scenario when you mean it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Most engine steps (plant steps × rapier's `engine_steps`) of one run.
    pub max_steps: u64,
    /// Most recorded samples of one run.
    pub max_samples: u64,
    /// Most rows of one time-series CSV file the scenario reads.
    pub max_series_rows: u64,
    /// A run whose swing |α| or |β| passes this has failed [deg] (`uosl compare --variants`
    /// reports it; the learning environments terminate an episode there).
    pub failure_swing_deg: f64,
    /// A run whose tilt |φ| or |θ| passes this has failed [deg].
    pub failure_tilt_deg: f64,
}

/// `[plant]`: which plant, its step and its options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSettings {
    /// Plant used unless a command says otherwise.
    pub kind: PlantKind,
    /// Step [s].
    pub dt: f64,
    /// rapier solver settings.
    pub rapier: RapierOptions,
    /// Analytic plant settings (the cable model).
    pub analytic: AnalyticOptions,
    /// Mount the UAV on the roll test bench (rapier only, the paper's E2).
    pub roll_bench: bool,
    /// Hang the load at this time [s] instead of at t = 0 (rapier only, E2).
    pub load_attached_at: f64,
}

/// What decides the rotor thrusts of a run.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per scenario: its size does not matter
pub enum Drive {
    /// An open-loop input schedule.
    OpenLoop(Vec<OpenLoopSegment>),
    /// A controller in closed loop.
    ClosedLoop(ClosedLoop),
}

/// One open-loop segment, active until `t_end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenLoopSegment {
    /// End time [s].
    pub t_end: f64,
    /// What it applies.
    pub input: OpenLoopInput,
}

/// What an open-loop segment applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OpenLoopInput {
    /// Rotor thrusts [N].
    RotorThrusts([f64; 4]),
    /// Collective thrust and body torque, mixed into rotor thrusts.
    Wrench {
        /// Collective thrust [N, positive up]; `None`: the hover trim's.
        collective_up: Option<f64>,
        /// Body torque [N·m], FRD, added to the trim torque when `trim`.
        body_torque: Vector3<f64>,
        /// Start from the hover trim at the initial attitude (docs/model.md 2.5).
        trim: bool,
    },
}

/// A controller switch at a time (the paper's E2: BS, then the proposed controller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSwitch {
    /// Time of the switch [s].
    pub at: f64,
    /// The controller from then on.
    pub to: ControllerKind,
}

/// A validated closed-loop setup.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// The controller from t = 0.
    pub controller: ControllerKind,
    /// An optional switch to another controller.
    pub switch: Option<ControllerSwitch>,
    /// Controller tick rate [Hz]; its period is a whole number of plant steps.
    pub rate_hz: f64,
    /// Options and limits (the proposed controller's options; the baselines take the limits).
    pub options: CascadeOptions,
    /// The reference, as segments in time order.
    pub reference: Vec<ReferenceSegment>,
    /// A load trajectory for the position loop (`[trajectory]`).
    pub trajectory: Option<LoadPathSettings>,
    /// Gains set by name, per controller (`[controller.gains]`); the rest keep their defaults.
    pub gains: Vec<(ControllerKind, NamedGains)>,
    /// What the controllers believe of the vehicle (`[controller.model]`).
    pub model: BelievedModel,
    /// The pick-up and set-down phases around the controller (`[ground_phase]`).
    pub ground_phase: Option<crate::drive::GroundPhaseSettings>,
}

impl ClosedLoop {
    /// The gains set for `kind` (empty: all defaults).
    pub fn gains_of(&self, kind: ControllerKind) -> &[(String, Vec<f64>)] {
        self.gains
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, g)| g.as_slice())
            .unwrap_or(&[])
    }

    /// True when the reference is a load position (segments with `load_position`, or a
    /// trajectory): the controllers then fly inside the position loop.
    pub fn position_reference(&self) -> bool {
        self.trajectory.is_some()
            || self
                .reference
                .iter()
                .any(|s| s.reference.load_position.is_some())
    }
}

/// `[controller.model]`: what the controller believes of the vehicle, field by field; `None`
/// is the vehicle's true value. The plant always flies the true vehicle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BelievedModel {
    /// UAV mass [kg].
    pub uav_mass: Option<f64>,
    /// UAV principal inertia [kg·m²].
    pub uav_inertia: Option<Vector3<f64>>,
    /// Load mass [kg].
    pub load_mass: Option<f64>,
    /// Cable length [m].
    pub cable_length: Option<f64>,
    /// Hook offset `L` [m], body FRD.
    pub suspension_point: Option<Vector3<f64>>,
    /// Rotor arm [m].
    pub arm_length: Option<f64>,
    /// Rotor torque/thrust ratio [m].
    pub torque_ratio: Option<f64>,
}

impl BelievedModel {
    /// True when the controller believes the truth in every field.
    pub fn is_truth(&self) -> bool {
        *self == Self::default()
    }

    /// The controller's vehicle model: `truth` with every believed field replaced.
    pub fn apply(&self, truth: VehicleModel) -> VehicleModel {
        VehicleModel {
            uav_mass: self.uav_mass.unwrap_or(truth.uav_mass),
            uav_inertia: self.uav_inertia.unwrap_or(truth.uav_inertia),
            load_mass: self.load_mass.unwrap_or(truth.load_mass),
            cable_length: self.cable_length.unwrap_or(truth.cable_length),
            suspension_point: self.suspension_point.unwrap_or(truth.suspension_point),
            arm_length: self.arm_length.unwrap_or(truth.arm_length),
            torque_ratio: self.torque_ratio.unwrap_or(truth.torque_ratio),
            ..truth
        }
    }
}

/// Disturbances of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisturbanceSettings {
    /// Pushes on the load or the UAV.
    pub pushes: Vec<Push>,
    /// Recorded forces and torques (`[[disturbances.force_file]]`).
    pub forces: Vec<RecordedForce>,
    /// Mean wind and Dryden turbulence.
    pub wind: Option<WindSettings>,
    /// A recorded wind at the UAV (`[wind] file`), replacing the wind model.
    pub recorded_wind: Option<TimeSeries<3>>,
    /// Drag on the UAV (linear) and the load (quadratic), relative to the air.
    pub drag: bool,
    /// Rotor downwash on the load (acts through the load's drag).
    pub downwash: bool,
    /// The wake model's settings (`[downwash]`; used when `downwash` is on).
    pub downwash_settings: DownwashSettings,
    /// The ground (`[ground]`): ground effect and the wake's wall jet; no contact.
    pub ground: Option<Ground>,
}

/// `[record]`: the `.rrd` playback and the figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordSettings {
    /// Write `DIR/run.rrd`.
    pub rrd: bool,
    /// Rate of the 3-D scene in the `.rrd` [Hz].
    pub scene_hz: f64,
    /// Time series in the `.rrd` every this many samples.
    pub scalar_every: u64,
    /// Write `DIR/plots/*.png`.
    pub plots: bool,
    /// Open the `.rrd` at its last time instead of playing it from the start.
    pub open_at_end: bool,
}

impl Scenario {
    /// Step [s].
    pub fn dt(&self) -> f64 {
        self.plant.dt
    }

    /// The closed-loop setup, if the scenario has a controller.
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        match &self.drive {
            Drive::ClosedLoop(c) => Some(c),
            Drive::OpenLoop(_) => None,
        }
    }

    /// Checks that a run of this scenario at step `dt`, sampled every `sample` s, stays within
    /// [`Limits`]; the error gives the estimate and the limit it breaks.
    pub fn check_work(&self, dt: f64, sample: f64) -> Result<(), String> {
        if !(dt.is_finite() && dt > 0.0 && sample.is_finite() && sample > 0.0) {
            return Err(format!(
                "the step ({dt} s) and the sample period ({sample} s) must be positive numbers"
            ));
        }
        let steps = self.duration / dt * self.plant.rapier.engine_steps.max(1) as f64;
        if steps > self.limits.max_steps as f64 {
            return Err(format!(
                "the run needs {steps:.3e} engine steps ({} s at dt = {dt} s, {} engine steps each), more than limits.max_steps = {}",
                self.duration, self.plant.rapier.engine_steps, self.limits.max_steps
            ));
        }
        let samples = self.duration / sample;
        if samples > self.limits.max_samples as f64 {
            return Err(format!(
                "the run would record {samples:.3e} samples ({} s every {sample} s), more than limits.max_samples = {}",
                self.duration, self.limits.max_samples
            ));
        }
        Ok(())
    }

    /// True when nothing in the run draws random numbers (no turbulence in the wind or in the
    /// rotor wake, no sensor noise), so its solution converges as the step shrinks.
    pub fn is_deterministic(&self) -> bool {
        let d = &self.disturbances;
        let wake_turbulence = d.downwash
            && d.downwash_settings.model == crate::environment::WakeModel::MergedJet
            && d.downwash_settings.turbulence_intensity != [0.0; 2];
        d.wind.is_none_or(|w| w.turbulence_w20 <= 0.0)
            && !self.sensors.has_noise()
            && !wake_turbulence
    }
}
