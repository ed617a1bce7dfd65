//! The scenario file as written: serde structs read with `deny_unknown_fields`. Private to
//! `config`: the rest of the program sees only the validated [`super::Scenario`].

use std::path::PathBuf;

use serde::Deserialize;

use crate::contact::Obstacle;
use crate::drive::{ControllerKind, GroundPhaseSettings};
use crate::environment::{ActuatorSettings, DownwashSettings, Ground, PushTarget, WindSettings};
use crate::metrics::MetricDef;
use crate::plant::{AnalyticOptions, PlantKind, RapierOptions};

/// A scenario file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ScenarioFile {
    /// A name for reports.
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Vehicle file, relative to this scenario file.
    pub vehicle: PathBuf,
    /// Simulated time [s].
    pub duration: f64,
    /// Changes to the vehicle file's load and hook for this scenario.
    #[serde(default)]
    pub vehicle_overrides: VehicleOverrides,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Plant and integration settings.
    #[serde(default)]
    pub plant: PlantSpec,
    /// Output settings.
    #[serde(default)]
    pub output: OutputSpec,
    /// Open-loop input schedule: segments in time order (not with `[controller]`).
    #[serde(default)]
    pub inputs: Vec<InputSpec>,
    /// Closed loop: the controller and its settings.
    pub controller: Option<ControllerSpec>,
    /// Closed loop: the reference, as segments that each hold from `t_start` on.
    #[serde(default)]
    pub reference: Vec<ReferenceSpec>,
    /// Closed loop: a load trajectory (waypoints or a CSV file), flown by the position loop.
    pub trajectory: Option<TrajectorySpec>,
    /// Metrics to compute over the run.
    #[serde(default)]
    pub metrics: Vec<MetricDef>,
    /// Pushes on the load or the UAV.
    #[serde(default)]
    pub pushes: Vec<PushSpec>,
    /// Recording: `.rrd` playback and plots.
    #[serde(default)]
    pub record: RecordSpec,
    /// Seed of every random process of the run (wind, sensors).
    #[serde(default)]
    pub seed: u64,
    /// Mean wind and Dryden turbulence, or a recorded wind.
    pub wind: Option<WindSpec>,
    /// Which aerodynamic disturbances act.
    #[serde(default)]
    pub disturbances: DisturbanceSpec,
    /// The rotor wake's model and turbulence (with `disturbances.downwash`).
    pub downwash: Option<DownwashSettings>,
    /// A ground plane (ground effect, the wake along it, contact).
    pub ground: Option<Ground>,
    /// Boxes the bodies can touch: platforms, tables, walls.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// What flies the UAV while the load is on the ground (pick-up, set-down, landing).
    pub ground_phase: Option<GroundPhaseSettings>,
    /// What the controller's sensors add (noise, bias, rates, delays).
    #[serde(default)]
    pub sensors: SensorSpec,
    /// Motor lag and thrust limits.
    #[serde(default)]
    pub actuators: ActuatorSettings,
    /// Bounds on the work of one run.
    #[serde(default)]
    pub limits: LimitsSpec,
    /// The shared load and its law, when several vehicles carry it (docs/team.md 6).
    #[serde(default)]
    pub team: Option<super::team::TeamSpec>,
    /// The vehicles of a team.
    #[serde(default)]
    pub vehicles: Vec<super::team::VehicleEntrySpec>,
}

/// `[limits]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct LimitsSpec {
    pub max_steps: u64,
    pub max_samples: u64,
    pub max_series_rows: u64,
    pub failure_swing_deg: f64,
    pub failure_tilt_deg: f64,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        Self {
            max_steps: super::DEFAULT_MAX_STEPS,
            max_samples: super::DEFAULT_MAX_SAMPLES,
            max_series_rows: super::DEFAULT_MAX_SERIES_ROWS,
            failure_swing_deg: 45.0,
            failure_tilt_deg: 45.0,
        }
    }
}

/// `[disturbances]`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct DisturbanceSpec {
    pub drag: bool,
    /// Rotor downwash on the load; unset: on exactly when the file has a `[downwash]` table.
    pub downwash: Option<bool>,
    pub force_file: Vec<ForceFileSpec>,
}

/// `[[disturbances.force_file]]`: a recorded force on the load or the UAV.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ForceFileSpec {
    pub file: PathBuf,
    #[serde(default)]
    pub body: PushTarget,
    #[serde(default)]
    pub frame: FrameSpec,
}

/// `frame` of a force file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum FrameSpec {
    #[default]
    Ned,
    Body,
}

/// `[wind]`: the model's settings, or a recorded wind `file`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct WindSpec {
    pub mean: [f64; 3],
    pub turbulence_w20: f64,
    pub min_airspeed: f64,
    pub seed: u64,
    pub file: Option<PathBuf>,
}

impl Default for WindSpec {
    fn default() -> Self {
        let w = WindSettings::default();
        Self {
            mean: w.mean,
            turbulence_w20: w.turbulence_w20,
            min_airspeed: w.min_airspeed,
            seed: w.seed,
            file: None,
        }
    }
}

impl WindSpec {
    /// The model's settings.
    pub fn settings(&self) -> WindSettings {
        WindSettings {
            mean: self.mean,
            turbulence_w20: self.turbulence_w20,
            min_airspeed: self.min_airspeed,
            seed: self.seed,
        }
    }
}

/// `[record]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RecordSpec {
    pub rrd: bool,
    pub scene_hz: f64,
    pub scalar_every: u64,
    pub plots: bool,
    pub open_at_end: bool,
}

impl Default for RecordSpec {
    fn default() -> Self {
        Self {
            rrd: false,
            scene_hz: 60.0,
            scalar_every: 1,
            plots: true,
            open_at_end: false,
        }
    }
}

/// `[[pushes]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PushSpec {
    pub t: f64,
    pub impulse: [f64; 3],
    #[serde(default)]
    pub duration_s: f64,
    #[serde(default)]
    pub body: PushTarget,
}

/// `velocity_gain` (docs/controller.md F27).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum VelocityGainSpec {
    Literal,
    #[default]
    PerUnitMass,
}

/// `kappa` (F14) and `tension` (F23).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum FormSpec {
    Paper,
    #[default]
    Exact,
}

/// `cable_torque` (F6) and `swing_loop_c` (F12).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum CorrectionSpec {
    #[default]
    Corrected,
    Paper,
}

/// `outer_c_term` (F19).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum CTermSpec {
    #[default]
    Dropped,
    Paper,
}

/// `[controller.model]`: what the controller believes; each field defaults to the vehicle's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct ControllerModelSpec {
    pub uav_mass: Option<f64>,
    pub uav_inertia: Option<[f64; 3]>,
    pub load_mass: Option<f64>,
    pub cable_length: Option<f64>,
    pub suspension_point: Option<[f64; 3]>,
    pub arm_length: Option<f64>,
    pub torque_ratio: Option<f64>,
}

/// `[trajectory]`: a load path through waypoints, or from a CSV file.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TrajectorySpec {
    pub waypoints: Option<Vec<[f64; 3]>>,
    pub times: Option<Vec<f64>>,
    #[serde(default)]
    pub kind: PathKindSpec,
    pub file: Option<PathBuf>,
}

/// `[trajectory] kind`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum PathKindSpec {
    #[default]
    MinSnap,
    Stops,
}

/// `thrust_from` (F18).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ThrustFromSpec {
    #[default]
    Desired,
    Actual,
}

/// `[controller]` (docs/controller.md 3, 5.2; docs/parameters.md 5.4).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct ControllerSpec {
    pub kind: ControllerKind,
    pub switch_to: Option<ControllerKind>,
    pub switch_at: Option<f64>,
    pub rate_hz: f64,
    pub velocity_gain: VelocityGainSpec,
    pub kappa: FormSpec,
    pub tension: FormSpec,
    pub thrust_from: ThrustFromSpec,
    pub swing_rate_filter_s: f64,
    pub attitude_rate_filter_s: f64,
    pub outer_rate_hz: Option<f64>,
    pub outer_loops: bool,
    pub max_collective: f64,
    pub min_collective: f64,
    pub max_swing_deg: f64,
    pub max_tilt_deg: f64,
    pub cable_torque: CorrectionSpec,
    pub swing_loop_c: CorrectionSpec,
    pub outer_c_term: CTermSpec,
    pub mixer: FormSpec,
    pub gains: toml::Table,
    pub model: ControllerModelSpec,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::PROPOSED,
            switch_to: None,
            switch_at: None,
            rate_hz: 1000.0,
            velocity_gain: VelocityGainSpec::PerUnitMass,
            kappa: FormSpec::Exact,
            tension: FormSpec::Exact,
            thrust_from: ThrustFromSpec::Desired,
            swing_rate_filter_s: 0.0,
            attitude_rate_filter_s: 0.0,
            outer_rate_hz: None,
            outer_loops: true,
            max_collective: 25.0,
            min_collective: 0.5,
            max_swing_deg: 25.0,
            max_tilt_deg: 35.0,
            cable_torque: CorrectionSpec::Corrected,
            swing_loop_c: CorrectionSpec::Corrected,
            outer_c_term: CTermSpec::Dropped,
            mixer: FormSpec::Exact,
            gains: toml::Table::new(),
            model: ControllerModelSpec::default(),
        }
    }
}

/// `[[reference]]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReferenceSpec {
    pub t_start: f64,
    #[serde(default)]
    pub load_velocity: [f64; 3],
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default)]
    pub ramp_s: f64,
    #[serde(default)]
    pub attitude_deg: [f64; 3],
    pub collective_thrust: Option<f64>,
    pub load_position: Option<[f64; 3]>,
}

/// `[vehicle_overrides]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VehicleOverrides {
    pub suspension_point: Option<[f64; 3]>,
    pub load_mass: Option<f64>,
    pub cable_length: Option<f64>,
    /// The load's shape, in place of the vehicle's `[load.shape]`.
    pub load_shape: Option<crate::contact::LoadShape>,
    /// Fields of the vehicle's `[load.rigid_body]` (docs/model_form.md 1).
    pub load_rigid_body: Option<super::form::RigidBodySpec>,
    /// Fields of the vehicle's `[load.cable]` (docs/model_form.md 2).
    pub cable: Option<super::form::CableSpec>,
}

/// `[initial]`, angles in degrees.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct InitialSpec {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub attitude_deg: [f64; 3],
    pub attitude_rates_deg_s: [f64; 3],
    pub swing_deg: [f64; 2],
    pub swing_rates_deg_s: [f64; 2],
    /// The load's centre [m], NED, when it does not hang at the cable's end: `[x, y]` rests it
    /// on the surface under that point, `[x, y, z]` puts it there (the cable then starts slack).
    pub load_position: Option<Vec<f64>>,
}

/// `[plant]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct PlantSpec {
    pub kind: PlantKind,
    pub dt: f64,
    pub rapier: RapierOptions,
    pub analytic: AnalyticOptions,
    pub roll_bench: bool,
    pub load_attached_at: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            kind: PlantKind::Rapier,
            dt: 1e-3,
            rapier: RapierOptions::default(),
            analytic: AnalyticOptions::default(),
            roll_bench: false,
            load_attached_at: 0.0,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct OutputSpec {
    pub sample: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { sample: 0.01 }
    }
}

/// `[[inputs]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct InputSpec {
    pub t_end: f64,
    pub rotor_thrusts: Option<[f64; 4]>,
    pub collective_thrust: Option<f64>,
    pub body_torque: Option<[f64; 3]>,
    #[serde(default)]
    pub trim: bool,
}

/// One sensor's rate and delay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct ChannelSpec {
    pub rate_hz: f64,
    pub delay_s: f64,
}

/// `[sensors]`, angles in degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct SensorSpec {
    pub imu: ChannelSpec,
    pub flow: ChannelSpec,
    pub swing: ChannelSpec,
    pub attitude_noise_deg: f64,
    pub attitude_bias_deg: [f64; 3],
    pub rate_noise_deg_s: f64,
    pub rate_bias_deg_s: [f64; 3],
    pub velocity_noise: f64,
    pub swing_noise_deg: f64,
    pub swing_rate_noise_deg_s: f64,
    pub seed: u64,
}
