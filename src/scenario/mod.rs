//! Scenario and vehicle files: TOML schemas read with serde (`deny_unknown_fields`) and
//! validated, with errors that name the file, the field and the reason.

mod error;
mod vehicle;

use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use error::Checker;
pub use error::{set_path, ConfigError};
pub use vehicle::{LoadSpec, UavSpec, VehicleFile};

use crate::model::{Params, State, Vector8};
use crate::plant::RapierOptions;
use crate::sim::{InputSchedule, InputSegment, SegmentInput};

/// Which plant runs a scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The rapier3d rigid-body world (the independent engine).
    #[default]
    Rapier,
    /// RK4 on the paper's Euler-Lagrange model.
    Analytic,
}

impl PlantKind {
    /// `"rapier"` or `"analytic"`.
    pub fn name(&self) -> &'static str {
        match self {
            PlantKind::Rapier => "rapier",
            PlantKind::Analytic => "analytic",
        }
    }
}

/// A scenario file as written.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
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
    /// Metrics to compute over the run (settling, overshoot, RMSE, window statistics).
    #[serde(default)]
    pub metrics: Vec<crate::metrics::MetricSpec>,
    /// Pushes on the load or the UAV.
    #[serde(default)]
    pub pushes: Vec<PushSpec>,
    /// Recording: `.rrd` playback and plots.
    #[serde(default)]
    pub record: RecordSpec,
    /// Seed of every random process of the run (wind, sensors).
    #[serde(default)]
    pub seed: u64,
    /// Mean wind and Dryden turbulence.
    pub wind: Option<crate::disturbance::WindSpec>,
    /// Which aerodynamic disturbances act.
    #[serde(default)]
    pub disturbances: DisturbanceSpec,
    /// What the controller's sensors add (noise, bias, rates, delays).
    #[serde(default)]
    pub sensors: crate::sensors::SensorSpec,
    /// Motor lag and thrust limits.
    #[serde(default)]
    pub actuators: crate::actuators::ActuatorSpec,
}

/// `[disturbances]`: aerodynamic effects on/off (their constants are in the vehicle's `[aero]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceSpec {
    /// Drag on UAV (linear) and load (quadratic), relative to the air.
    pub drag: bool,
    /// Rotor downwash on the load (acts through the load's drag).
    pub downwash: bool,
}

/// `[record]`: what a run writes besides `trajectory.csv` and `metrics.json`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordSpec {
    /// Write `DIR/run.rrd` (also with `--rrd FILE`).
    pub rrd: bool,
    /// Rate of the 3-D scene in the `.rrd` [Hz].
    pub scene_hz: f64,
    /// Time series in the `.rrd` every this many samples.
    pub scalar_every: u64,
    /// Write `DIR/plots/*.png`.
    pub plots: bool,
}

impl Default for RecordSpec {
    fn default() -> Self {
        Self {
            rrd: false,
            scene_hz: 60.0,
            scalar_every: 1,
            plots: true,
        }
    }
}

/// A push as written (`[[pushes]]`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// Start [s].
    pub t: f64,
    /// Impulse [N·s], NED.
    pub impulse: [f64; 3],
    /// Pulse length [s]; 0 (default) is one plant step.
    #[serde(default)]
    pub duration_s: f64,
    /// `"load"` (default) or `"uav"`.
    #[serde(default)]
    pub body: crate::disturbance::PushTarget,
}

/// Which controller runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's cascade controller.
    #[default]
    Proposed,
    /// Offset-agnostic backstepping (BASELINES.md 1).
    Backstepping,
    /// Zeng & Sreenath geometric control with Ω̇ ≈ 0 (BASELINES.md 2).
    Geometric,
    /// Plain cascaded PID (BASELINES.md 4).
    Pid,
}

impl ControllerKind {
    /// The name used in files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            ControllerKind::Proposed => "proposed",
            ControllerKind::Backstepping => "backstepping",
            ControllerKind::Geometric => "geometric",
            ControllerKind::Pid => "pid",
        }
    }
}

/// `K_ξp` reading (EQUATIONS.md F27).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityGainSpec {
    /// As printed, N per m/s.
    Literal,
    /// Acceleration gains, `F_td = m_p K e` (default).
    #[default]
    PerUnitMass,
}

/// Paper form or exact form of an approximation (κ F14, tension F23).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormSpec {
    /// The paper's form.
    Paper,
    /// The exact form (default).
    #[default]
    Exact,
}

/// Which angles give the collective (F18).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThrustFromSpec {
    /// The desired angles: `F_l = −‖F^r‖` (default).
    #[default]
    Desired,
    /// The measured angles (tilt compensation).
    Actual,
}

/// Controller settings (EQUATIONS.md 3, 5.2, 5.4).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// Which controller.
    pub kind: ControllerKind,
    /// Switch to this controller at `switch_at` (E2: BS, then the proposed one).
    pub switch_to: Option<ControllerKind>,
    /// Time of the switch [s].
    pub switch_at: Option<f64>,
    /// Tick rate [Hz]; its period must be a whole number of plant steps.
    pub rate_hz: f64,
    /// F27.
    pub velocity_gain: VelocityGainSpec,
    /// F14.
    pub kappa: FormSpec,
    /// F23.
    pub tension: FormSpec,
    /// F18.
    pub thrust_from: ThrustFromSpec,
    /// F32: time constant of the dirty derivative giving σ̇_d [s]; 0 means σ̇_d = 0.
    pub swing_rate_filter_s: f64,
    /// F32: time constant of the dirty derivative giving η̇_d [s]; 0 means η̇_d = 0. Not with
    /// `swing_rate_filter_s` (P8: differentiating both diverged).
    pub attitude_rate_filter_s: f64,
    /// Rate of the outer and middle loops [Hz] (default: `rate_hz`); must divide `rate_hz`.
    pub outer_rate_hz: Option<f64>,
    /// Outer and middle loops on (off: attitude loop alone, the paper's E1).
    pub outer_loops: bool,
    /// `F_up` [N].
    pub max_collective: f64,
    /// `F_min` [N].
    pub min_collective: f64,
    /// Limit of the desired swing angles [deg].
    pub max_swing_deg: f64,
    /// Limit of the desired tilt [deg].
    pub max_tilt_deg: f64,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Proposed,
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
        }
    }
}

/// One reference segment.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Start of the segment [s].
    pub t_start: f64,
    /// Desired load velocity `ξ̇_pd` [m/s], NED.
    #[serde(default)]
    pub load_velocity: [f64; 3],
    /// Desired yaw `ψ_d` [deg] (also the yaw of `attitude_deg`).
    #[serde(default)]
    pub yaw_deg: f64,
    /// Time to move from the previous segment's values to these [s], along a quintic
    /// (minimum-jerk) path whose rates and accelerations are fed forward; 0 is a step.
    #[serde(default)]
    pub ramp_s: f64,
    /// Desired roll and pitch [deg] (outer loops off); its yaw entry is ignored for `yaw_deg`.
    #[serde(default)]
    pub attitude_deg: [f64; 3],
    /// Collective thrust [N, up] (outer loops off; default `(m_q+m_p) g`).
    pub collective_thrust: Option<f64>,
}

/// A validated closed-loop setup.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// Controller settings as written.
    pub spec: ControllerSpec,
    /// The options for the proposed controller.
    pub options: uosl_controllers::CascadeOptions,
    /// Reference profile.
    pub reference: crate::sim::ReferenceProfile,
}

impl ClosedLoop {
    /// Plant steps per controller tick at step `dt`.
    pub fn control_every(&self, dt: f64) -> Result<u64, String> {
        sample_ratio(1.0 / self.spec.rate_hz, dt).map_err(|e| format!("controller period: {e}"))
    }

    /// A fresh controller of `kind` for `params`, with this setup's options and limits.
    pub fn controller(
        &self,
        kind: ControllerKind,
        params: &Params,
    ) -> Box<dyn uosl_controllers::Controller> {
        use uosl_controllers::baselines::{Backstepping, CascadedPid, Geometric, ThrustLimits};
        let v = params.controller_model();
        let o = &self.options;
        let limits = ThrustLimits {
            max_collective: o.max_collective,
            min_collective: o.min_collective,
            max_tilt: o.max_tilt,
        };
        match kind {
            ControllerKind::Proposed => Box::new(uosl_controllers::CascadeController::new(
                v,
                uosl_controllers::CascadeGains::default(),
                *o,
            )),
            ControllerKind::Backstepping => {
                let mut c = Backstepping::new(v, Default::default());
                c.limits = limits;
                c.outer_loops = o.outer_loops;
                Box::new(c)
            }
            ControllerKind::Geometric => {
                let mut c = Geometric::new(v, Default::default());
                c.outer_loops = o.outer_loops;
                c.max_collective = o.max_collective;
                Box::new(c)
            }
            ControllerKind::Pid => {
                let mut c = CascadedPid::new(v, Default::default());
                c.limits = limits;
                c.outer_loops = o.outer_loops;
                Box::new(c)
            }
        }
    }

    /// The scenario's controllers (with the switch, if any), or `kind` alone for the whole run
    /// when given (what `uosl compare` does).
    pub fn build(
        &self,
        params: &Params,
        kind: Option<ControllerKind>,
    ) -> crate::sim::ControllerSchedule {
        let first = kind.unwrap_or(self.spec.kind);
        let mut s = crate::sim::ControllerSchedule::single(self.controller(first, params));
        if let (None, Some(to), Some(at)) = (kind, self.spec.switch_to, self.spec.switch_at) {
            s.stages.push((at, self.controller(to, params)));
        }
        s
    }
}

/// Per-scenario overrides of the vehicle file.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleOverrides {
    /// Hook offset `L` [m], body FRD.
    pub suspension_point: Option<[f64; 3]>,
    /// Load mass `m_p` [kg].
    pub load_mass: Option<f64>,
    /// Cable length `l` [m].
    pub cable_length: Option<f64>,
}

/// Initial state, in the paper's coordinates; angles in degrees (edge of the program).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// UAV CoM position `ξ_q` [m], NED (z down: altitude 10 m is z = −10).
    pub position: [f64; 3],
    /// UAV CoM velocity [m/s], NED.
    pub velocity: [f64; 3],
    /// `[φ, θ, ψ]` [deg].
    pub attitude_deg: [f64; 3],
    /// `[φ̇, θ̇, ψ̇]` [deg/s] (Euler rates, not body rates).
    pub attitude_rates_deg_s: [f64; 3],
    /// `[α, β]` [deg].
    pub swing_deg: [f64; 2],
    /// `[α̇, β̇]` [deg/s].
    pub swing_rates_deg_s: [f64; 2],
}

/// Plant settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// Plant used by `uosl simulate` unless `--plant` says otherwise.
    pub kind: PlantKind,
    /// Step [s].
    pub dt: f64,
    /// rapier solver settings.
    pub rapier: RapierOptions,
    /// Mount the UAV on the roll test bench (a revolute joint about body x; rapier only, E2).
    pub roll_bench: bool,
    /// Hang the load at this time [s] instead of at t = 0 (rapier only, E2).
    pub load_attached_at: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            kind: PlantKind::Rapier,
            dt: 1e-3,
            rapier: RapierOptions::default(),
            roll_bench: false,
            load_attached_at: 0.0,
        }
    }
}

/// Output settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Sample period of `trajectory.csv` [s]; a multiple of `plant.dt`.
    pub sample: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { sample: 0.01 }
    }
}

/// One open-loop input segment, active until `t_end`.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// End of the segment [s].
    pub t_end: f64,
    /// Rotor thrusts `F_1..F_4` [N] (quad-X numbering). Excludes the other fields.
    pub rotor_thrusts: Option<[f64; 4]>,
    /// Collective thrust [N], positive up (`F_l = −collective`).
    pub collective_thrust: Option<f64>,
    /// Body torque [N·m], FRD; added to the trim torque when `trim = true`.
    pub body_torque: Option<[f64; 3]>,
    /// Start from the hover trim: collective `(m_q+m_p) g` and the torque that cancels the
    /// cable's torque `−L × R_i^b(m_p g e3)` at the initial attitude (from G, EQUATIONS.md 2.5).
    #[serde(default)]
    pub trim: bool,
}

/// A loaded and validated scenario, ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it came from.
    pub file: PathBuf,
    /// The file as written.
    pub spec: ScenarioFile,
    /// Vehicle parameters after overrides.
    pub params: Params,
    /// Initial state.
    pub initial: State,
    /// Open-loop inputs.
    pub inputs: InputSchedule,
    /// Closed-loop setup, when the scenario has a `[controller]`.
    pub closed_loop: Option<ClosedLoop>,
    /// Disturbances.
    pub disturbances: crate::disturbance::Disturbances,
}

impl Scenario {
    /// Reads the scenario file, its vehicle file, applies overrides and validates everything.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::load_with(file, &[])
    }

    /// Like [`Scenario::load`], with fields set first (`("controller.velocity_gain",
    /// "literal")`, see [`set_path`]); what is set is validated like the rest of the file.
    pub fn load_with(file: &Path, sets: &[(String, String)]) -> Result<Self, ConfigError> {
        let mut table = error::read_table(file)?;
        for (k, v) in sets {
            set_path(file, &mut table, k, v)?;
        }
        let spec: ScenarioFile =
            ScenarioFile::deserialize(toml::Value::Table(table)).map_err(|e| {
                ConfigError::Parse {
                    file: file.to_path_buf(),
                    message: e.to_string().trim_end().to_string(),
                }
            })?;
        let vehicle_path = file.parent().unwrap_or(Path::new(".")).join(&spec.vehicle);
        let (_, mut params) = VehicleFile::load(&vehicle_path)?;
        let c = Checker { file };
        let o = &spec.vehicle_overrides;
        if let Some(l) = o.suspension_point {
            c.finite_all("vehicle_overrides.suspension_point", &l)?;
            params.suspension_point = Vector3::from(l);
        }
        if let Some(m) = o.load_mass {
            params.load_mass = c.positive("vehicle_overrides.load_mass", m)?;
        }
        if let Some(l) = o.cable_length {
            params.cable_length = c.positive("vehicle_overrides.cable_length", l)?;
        }
        c.positive("duration", spec.duration)?;
        if spec.duration > 1e5 {
            return Err(c.fail("duration", "longer than 1e5 s"));
        }
        let dt = c.open_range(
            "plant.dt",
            spec.plant.dt,
            0.0,
            0.1,
            "a step must be positive and at most 0.1 s",
        )?;
        let r = &spec.plant.rapier;
        if r.substeps == 0 || r.substeps > 1000 {
            return Err(c.fail(
                "plant.rapier.substeps",
                format!("must be in 1..=1000, got {}", r.substeps),
            ));
        }
        if r.pgs_iterations == 0 || r.pgs_iterations > 1000 {
            return Err(c.fail(
                "plant.rapier.pgs_iterations",
                format!("must be in 1..=1000, got {}", r.pgs_iterations),
            ));
        }
        if r.stabilization_iterations > 1000 {
            return Err(c.fail(
                "plant.rapier.stabilization_iterations",
                "must be at most 1000",
            ));
        }
        let sample = c.positive("output.sample", spec.output.sample)?;
        sample_ratio(sample, dt).map_err(|e| c.fail("output.sample", e))?;
        let initial = initial_state(&c, &spec.initial)?;
        for (i, m) in spec.metrics.iter().enumerate() {
            let f = |name: &str| format!("metrics[{i}].{name}");
            c.finite(&f("t_start"), m.t_start)?;
            c.finite(&f("t_end"), m.t_end)?;
            c.after(&f("t_end"), m.t_end, m.t_start, "start")?;
            c.finite(&f("target"), m.target)?;
            c.positive(&f("band"), m.band)?;
        }
        let mut disturbances = crate::disturbance::Disturbances::default();
        for (i, p) in spec.pushes.iter().enumerate() {
            let f = |name: &str| format!("pushes[{i}].{name}");
            c.finite(&f("t"), p.t)?;
            c.finite_all(&f("impulse"), &p.impulse)?;
            let d = c.finite(&f("duration_s"), p.duration_s)?;
            if d < 0.0 {
                return Err(c.fail(f("duration_s"), "must be >= 0"));
            }
            disturbances.pushes.push(crate::disturbance::Push {
                time: p.t,
                duration: d,
                impulse: Vector3::from(p.impulse),
                target: p.body,
            });
        }
        if let Some(w) = &spec.wind {
            c.finite_all("wind.mean", &w.mean)?;
            c.finite("wind.turbulence_w20", w.turbulence_w20)?;
            if w.turbulence_w20 < 0.0 {
                return Err(c.fail("wind.turbulence_w20", "must be >= 0"));
            }
            c.positive("wind.min_airspeed", w.min_airspeed)?;
        }
        let se = &spec.sensors;
        for (name, ch) in [("imu", se.imu), ("flow", se.flow), ("swing", se.swing)] {
            for (field, v) in [("rate_hz", ch.rate_hz), ("delay_s", ch.delay_s)] {
                c.finite(&format!("sensors.{name}.{field}"), v)?;
                if v < 0.0 {
                    return Err(c.fail(format!("sensors.{name}.{field}"), "must be >= 0"));
                }
            }
        }
        for (field, v) in [
            ("attitude_noise_deg", se.attitude_noise_deg),
            ("rate_noise_deg_s", se.rate_noise_deg_s),
            ("velocity_noise", se.velocity_noise),
            ("swing_noise_deg", se.swing_noise_deg),
            ("swing_rate_noise_deg_s", se.swing_rate_noise_deg_s),
        ] {
            c.finite(&format!("sensors.{field}"), v)?;
            if v < 0.0 {
                return Err(c.fail(format!("sensors.{field}"), "a noise level must be >= 0"));
            }
        }
        c.finite_all("sensors.attitude_bias_deg", &se.attitude_bias_deg)?;
        c.finite_all("sensors.rate_bias_deg_s", &se.rate_bias_deg_s)?;
        let tau = c.finite(
            "actuators.motor_time_constant_s",
            spec.actuators.motor_time_constant_s,
        )?;
        if tau < 0.0 {
            return Err(c.fail("actuators.motor_time_constant_s", "must be >= 0"));
        }
        c.positive("record.scene_hz", spec.record.scene_hz)?;
        if spec.record.scalar_every == 0 {
            return Err(c.fail("record.scalar_every", "must be at least 1"));
        }
        let attach = c.finite("plant.load_attached_at", spec.plant.load_attached_at)?;
        if attach < 0.0 || attach >= spec.duration {
            return Err(c.fail(
                "plant.load_attached_at",
                format!("{attach} s is outside [0, duration)"),
            ));
        }
        let (inputs, closed_loop) = match &spec.controller {
            None => {
                if !spec.reference.is_empty() {
                    return Err(c.fail("reference", "a reference needs a [controller]"));
                }
                (
                    input_schedule(&c, &spec.inputs, spec.duration, &params, &initial)?,
                    None,
                )
            }
            Some(ctrl) => {
                if !spec.inputs.is_empty() {
                    return Err(c.fail(
                        "inputs",
                        "give either open-loop [[inputs]] or a [controller], not both",
                    ));
                }
                let cl = closed_loop(&c, ctrl, &spec.reference, &params)?;
                cl.control_every(dt)
                    .map_err(|e| c.fail("controller.rate_hz", e))?;
                (InputSchedule::default(), Some(cl))
            }
        };
        Ok(Self {
            file: file.to_path_buf(),
            spec,
            params,
            initial,
            inputs,
            closed_loop,
            disturbances,
        })
    }

    /// The plant of `kind` for this scenario, with the roll bench and delayed load when asked.
    /// The analytic model has neither (its q has all 8 degrees of freedom and a load from t = 0).
    pub fn build_plant(
        &self,
        kind: PlantKind,
    ) -> Result<Box<dyn crate::plant::Plant>, ConfigError> {
        let c = Checker { file: &self.file };
        let p = &self.spec.plant;
        match kind {
            PlantKind::Analytic if p.roll_bench => Err(c.fail(
                "plant.roll_bench",
                "the analytic model has no roll bench (it is the free 8-DOF system): run it with --plant rapier",
            )),
            PlantKind::Analytic if p.load_attached_at > 0.0 => Err(c.fail(
                "plant.load_attached_at",
                "the analytic model carries its load from t = 0: run it with --plant rapier",
            )),
            PlantKind::Analytic => Ok(crate::plant::build(kind, &self.params, self.initial, &p.rapier)),
            PlantKind::Rapier => {
                let mut r = crate::plant::RapierPlant::new(self.params.clone(), self.initial, p.rapier)
                    .with_load_attached_at(p.load_attached_at);
                if p.roll_bench {
                    r = r.with_roll_bench();
                }
                Ok(Box::new(r))
            }
        }
    }

    /// The `.rrd` rates of this scenario.
    pub fn rrd_settings(&self) -> crate::record::rrd::RrdSettings {
        crate::record::rrd::RrdSettings {
            scene_hz: self.spec.record.scene_hz,
            scalar_every: self.spec.record.scalar_every,
        }
    }

    /// The run's environment: pushes, wind, drag, downwash and motors, seeded by the scenario.
    pub fn environment(&self) -> crate::sim::Environment {
        use crate::disturbance::{DownwashModel, DragModel, Wind};
        let a = self.params.aero;
        let mut d = self.disturbances.clone();
        let sp = &self.spec;
        d.wind = sp.wind.map(|w| Wind::new(w, sp.seed));
        let drag = DragModel {
            uav_linear: a.uav_linear_drag,
            load_cd_area: a.load_cd_area,
            air_density: a.air_density,
        };
        // Downwash acts on the load through its drag.
        d.drag = (sp.disturbances.drag || sp.disturbances.downwash).then_some(drag);
        if sp.disturbances.downwash && !sp.disturbances.drag {
            d.drag = Some(DragModel {
                uav_linear: [0.0; 3],
                ..drag
            });
        }
        d.downwash = sp.disturbances.downwash.then_some(DownwashModel {
            rotor_radius: a.rotor_radius,
            air_density: a.air_density,
            ..DownwashModel::default()
        });
        crate::sim::Environment {
            params: self.params.clone(),
            disturbances: d,
            actuators: crate::actuators::Actuators::new(sp.actuators, self.params.max_rotor_thrust),
        }
    }

    /// The controller's sensors (`None`: perfect state feedback).
    pub fn sensors(&self) -> Option<crate::sensors::Sensors> {
        let s = self.spec.sensors;
        (!s.is_perfect()).then(|| crate::sensors::Sensors::new(s, self.spec.seed))
    }

    /// Step [s].
    pub fn dt(&self) -> f64 {
        self.spec.plant.dt
    }

    /// A short name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }
}

/// `sample / dt` as a whole number of steps, or why not.
pub fn sample_ratio(sample: f64, dt: f64) -> Result<u64, String> {
    let r = sample / dt;
    let n = r.round();
    if n < 1.0 || (r - n).abs() > 1e-6 * n {
        return Err(format!(
            "{sample} s is not a whole multiple of the step dt = {dt} s"
        ));
    }
    Ok(n as u64)
}

fn initial_state(c: &Checker, s: &InitialSpec) -> Result<State, ConfigError> {
    c.finite_all("initial.position", &s.position)?;
    c.finite_all("initial.velocity", &s.velocity)?;
    c.finite_all("initial.attitude_rates_deg_s", &s.attitude_rates_deg_s)?;
    c.finite_all("initial.swing_rates_deg_s", &s.swing_rates_deg_s)?;
    c.finite_all("initial.attitude_deg", &s.attitude_deg)?;
    let why = "the model's ZYX Euler and swing coordinates are singular at ±90° (EQUATIONS.md 1.1)";
    c.open_range(
        "initial.attitude_deg[0]",
        s.attitude_deg[0],
        -90.0,
        90.0,
        why,
    )?;
    c.open_range(
        "initial.attitude_deg[1]",
        s.attitude_deg[1],
        -90.0,
        90.0,
        why,
    )?;
    c.open_range("initial.swing_deg[0]", s.swing_deg[0], -90.0, 90.0, why)?;
    c.open_range("initial.swing_deg[1]", s.swing_deg[1], -90.0, 90.0, why)?;
    let deg = |v: f64| v.to_radians();
    let mut q = Vector8::zeros();
    let mut qd = Vector8::zeros();
    q.fixed_rows_mut::<3>(0)
        .copy_from(&Vector3::from(s.position));
    q.fixed_rows_mut::<3>(3)
        .copy_from(&Vector3::from(s.attitude_deg).map(deg));
    q.fixed_rows_mut::<2>(6)
        .copy_from(&Vector2::from(s.swing_deg).map(deg));
    qd.fixed_rows_mut::<3>(0)
        .copy_from(&Vector3::from(s.velocity));
    qd.fixed_rows_mut::<3>(3)
        .copy_from(&Vector3::from(s.attitude_rates_deg_s).map(deg));
    qd.fixed_rows_mut::<2>(6)
        .copy_from(&Vector2::from(s.swing_rates_deg_s).map(deg));
    Ok(State::new(q, qd))
}

fn input_schedule(
    c: &Checker,
    specs: &[InputSpec],
    duration: f64,
    params: &Params,
    initial: &State,
) -> Result<InputSchedule, ConfigError> {
    let mut segments = Vec::with_capacity(specs.len());
    let mut t_prev = 0.0;
    for (i, s) in specs.iter().enumerate() {
        let f = |name: &str| format!("inputs[{i}].{name}");
        let t_end = c.positive(&f("t_end"), s.t_end)?;
        c.after(&f("t_end"), t_end, t_prev, "end")?;
        t_prev = t_end;
        let input = if let Some(th) = s.rotor_thrusts {
            if s.collective_thrust.is_some() || s.body_torque.is_some() || s.trim {
                return Err(c.fail(
                    f("rotor_thrusts"),
                    "give either rotor_thrusts, or collective_thrust/body_torque/trim, not both",
                ));
            }
            c.finite_all(&f("rotor_thrusts"), &th)?;
            SegmentInput::RotorThrusts(th)
        } else {
            let torque = s.body_torque.unwrap_or([0.0; 3]);
            c.finite_all(&f("body_torque"), &torque)?;
            let collective = match (s.collective_thrust, s.trim) {
                (Some(v), _) => Some(c.finite(&f("collective_thrust"), v)?),
                (None, true) => None,
                (None, false) => {
                    return Err(c.fail(f("collective_thrust"), "missing: give rotor_thrusts, collective_thrust (with body_torque), or trim = true"));
                }
            };
            let (trim_collective, trim_torque) = if s.trim {
                let t = crate::sim::hover_trim(params, initial);
                (t.0, t.1)
            } else {
                (0.0, Vector3::zeros())
            };
            SegmentInput::Wrench {
                collective_up: collective.unwrap_or(trim_collective),
                body_torque: trim_torque + Vector3::from(torque),
            }
        };
        segments.push(InputSegment { t_end, input });
    }
    if t_prev < duration - 1e-12 {
        return Err(c.fail(
            "inputs",
            format!("the input schedule ends at {t_prev} s, before the scenario's duration {duration} s"),
        ));
    }
    Ok(InputSchedule { segments })
}

fn closed_loop(
    c: &Checker,
    s: &ControllerSpec,
    refs: &[ReferenceSpec],
    params: &Params,
) -> Result<ClosedLoop, ConfigError> {
    use uosl_controllers::cascade::{
        DesiredRates, Kappa, TensionEstimate, ThrustFrom, VelocityGain,
    };
    c.positive("controller.rate_hz", s.rate_hz)?;
    match (s.switch_to, s.switch_at) {
        (Some(_), Some(t)) => {
            c.positive("controller.switch_at", t)?;
        }
        (None, None) => {}
        (Some(_), None) => {
            return Err(c.fail(
                "controller.switch_at",
                "missing: switch_to needs a switch time",
            ))
        }
        (None, Some(_)) => {
            return Err(c.fail(
                "controller.switch_to",
                "missing: switch_at needs a controller to switch to",
            ))
        }
    }
    let tau = c.finite("controller.swing_rate_filter_s", s.swing_rate_filter_s)?;
    if tau < 0.0 {
        return Err(c.fail("controller.swing_rate_filter_s", "must be >= 0"));
    }
    let tau_eta = c.finite(
        "controller.attitude_rate_filter_s",
        s.attitude_rate_filter_s,
    )?;
    if tau_eta < 0.0 {
        return Err(c.fail("controller.attitude_rate_filter_s", "must be >= 0"));
    }
    let outer_every = match s.outer_rate_hz {
        None => 1,
        Some(hz) => {
            c.positive("controller.outer_rate_hz", hz)?;
            sample_ratio(1.0 / hz, 1.0 / s.rate_hz).map_err(|_| {
                c.fail(
                    "controller.outer_rate_hz",
                    format!("{hz} Hz does not divide rate_hz = {} Hz", s.rate_hz),
                )
            })? as u32
        }
    };
    let f_up = c.positive("controller.max_collective", s.max_collective)?;
    let f_min = c.positive("controller.min_collective", s.min_collective)?;
    if f_min >= f_up {
        return Err(c.fail(
            "controller.min_collective",
            format!("{f_min} N is not below max_collective {f_up} N"),
        ));
    }
    c.open_range(
        "controller.max_swing_deg",
        s.max_swing_deg,
        0.0,
        90.0,
        "a swing limit must keep away from the ±90° singularity",
    )?;
    c.open_range(
        "controller.max_tilt_deg",
        s.max_tilt_deg,
        0.0,
        90.0,
        "a tilt limit must keep away from the ±90° singularity",
    )?;
    let options = uosl_controllers::CascadeOptions {
        velocity_gain: match s.velocity_gain {
            VelocityGainSpec::Literal => VelocityGain::Literal,
            VelocityGainSpec::PerUnitMass => VelocityGain::PerUnitMass,
        },
        kappa: match s.kappa {
            FormSpec::Paper => Kappa::Paper,
            FormSpec::Exact => Kappa::Exact,
        },
        tension: match s.tension {
            FormSpec::Paper => TensionEstimate::Paper,
            FormSpec::Exact => TensionEstimate::Exact,
        },
        desired_rates: match (tau > 0.0, tau_eta > 0.0) {
            (true, true) => {
                return Err(c.fail(
                    "controller.attitude_rate_filter_s",
                    "differentiate σ_d or η_d, not both: the chain amplifies steps and diverged in SIM (EQUATIONS.md P8)",
                ))
            }
            (true, false) => DesiredRates::FilteredSwing(tau),
            (false, true) => DesiredRates::FilteredAttitude(tau_eta),
            (false, false) => DesiredRates::Zero,
        },
        thrust_from: match s.thrust_from {
            ThrustFromSpec::Desired => ThrustFrom::Desired,
            ThrustFromSpec::Actual => ThrustFrom::Actual,
        },
        outer_loops: s.outer_loops,
        max_collective: f_up,
        min_collective: f_min,
        max_swing: s.max_swing_deg.to_radians(),
        max_tilt: s.max_tilt_deg.to_radians(),
        outer_every,
    };
    let mut segments = Vec::with_capacity(refs.len().max(1));
    let mut t_prev = f64::NEG_INFINITY;
    for (i, r) in refs.iter().enumerate() {
        let f = |name: &str| format!("reference[{i}].{name}");
        let t0 = c.finite(&f("t_start"), r.t_start)?;
        c.after(&f("t_start"), t0, t_prev, "start")?;
        t_prev = t0;
        c.finite_all(&f("load_velocity"), &r.load_velocity)?;
        c.finite(&f("yaw_deg"), r.yaw_deg)?;
        c.finite_all(&f("attitude_deg"), &r.attitude_deg)?;
        let why = "the Euler coordinates are singular at ±90°";
        c.open_range(&f("attitude_deg[0]"), r.attitude_deg[0], -90.0, 90.0, why)?;
        c.open_range(&f("attitude_deg[1]"), r.attitude_deg[1], -90.0, 90.0, why)?;
        let up = match r.collective_thrust {
            Some(v) => c.positive(&f("collective_thrust"), v)?,
            None => params.total_mass() * params.gravity,
        };
        let ramp = c.finite(&f("ramp_s"), r.ramp_s)?;
        if ramp < 0.0 {
            return Err(c.fail(f("ramp_s"), "must be >= 0"));
        }
        let mut attitude = Vector3::from(r.attitude_deg).map(f64::to_radians);
        attitude.z = r.yaw_deg.to_radians();
        segments.push(crate::sim::ReferenceSegment {
            t_start: t0,
            ramp,
            reference: uosl_controllers::Reference {
                load_velocity: Vector3::from(r.load_velocity),
                yaw: r.yaw_deg.to_radians(),
                attitude,
                collective: -up,
                ..Default::default()
            },
        });
    }
    if segments.is_empty() {
        segments.push(crate::sim::ReferenceSegment {
            reference: uosl_controllers::Reference {
                collective: -params.total_mass() * params.gravity,
                ..Default::default()
            },
            ..Default::default()
        });
    }
    Ok(ClosedLoop {
        spec: s.clone(),
        options,
        reference: crate::sim::ReferenceProfile { segments },
    })
}
