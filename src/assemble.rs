//! The composition root: the one place that names every stage and turns a validated
//! [`Scenario`] into a runnable [`Run`]: the plant (with the roll bench and a delayed load), the
//! driver (the open-loop schedule with its hover trim, or the controllers with their switch,
//! sensors and reference), the environment (pushes, wind, drag, downwash, motors) and the
//! timing. `simulate`, `compare`, `validate`, `sweep`, `bench`, the benchmarks and the tests all
//! get their runs from here; nothing else builds a plant or a controller.

use nalgebra::Vector3;

use crate::config::{ConfigError, Drive, OpenLoopInput, Scenario};
use crate::drive::{
    ActionKind, AgentDriver, ClosedLoopDriver, ControllerKind, ControllerSchedule, ControllerSetup,
    Driver, InputSchedule, InputSegment, LoadTrajectory, OpenLoop, ReferenceProfile, SegmentInput,
};
use crate::environment::{
    Actuators, Disturbances, Downwash, DragModel, Environment, Sensors, Wind,
};
use crate::episode::{
    Episode, EpisodeSettings, EpisodeStart, FailureBounds, InitialSpread, RewardWeights,
    VehicleFacts,
};
use crate::model::hover_trim;
use crate::plant::{
    AnalyticCable, AnalyticPlant, CableKind, HybridPlant, Plant, PlantKind, RapierPlant,
};
use crate::record::rrd::RrdSettings;
use crate::sim::{sample_ratio, Run, RunTiming};
use uosl_controllers::VehicleModel;

/// How to run a scenario: what a command may change of the scenario's own settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Plant.
    pub plant: PlantKind,
    /// A controller for the whole run instead of the scenario's (and its switch).
    pub controller: Option<ControllerKind>,
    /// Step [s].
    pub dt: f64,
    /// Sample period [s].
    pub sample: f64,
    /// Integrate the input work `∫ Q·q̇ dt`, which the energy columns, the `.rrd` energy plot
    /// and `validate`'s energy balance read. Off (for a run that only steps, as `uosl bench`
    /// and the benchmarks do), the analytic plant skips it and reports it as NaN.
    pub input_work: bool,
}

impl RunOptions {
    /// How the run uses its plant: a single run steps its own rapier world.
    fn plant_use(&self) -> PlantUse {
        PlantUse {
            input_work: self.input_work,
            engine_per_thread: false,
        }
    }

    /// The scenario's own settings.
    pub fn of(sc: &Scenario) -> Self {
        Self {
            plant: sc.plant.kind,
            controller: None,
            dt: sc.dt(),
            sample: sc.sample,
            input_work: true,
        }
    }
}

impl RunOptions {
    /// The scenario's settings with a command's overrides (`--plant`, `--dt`, `--sample`),
    /// checked: a step in (0, 0.1] s, a sample period that is a whole number of steps, and a
    /// run within the scenario's `[limits]`. The error names the option.
    pub fn with_overrides(
        sc: &Scenario,
        plant: Option<PlantKind>,
        dt: Option<f64>,
        sample: Option<f64>,
    ) -> Result<Self, String> {
        let mut o = Self::of(sc);
        if let Some(p) = plant {
            o.plant = p;
        }
        if let Some(dt) = dt {
            if !(dt > 0.0 && dt <= 0.1) {
                return Err(format!("--dt: {dt} is outside (0, 0.1] s"));
            }
            o.dt = dt;
        }
        if let Some(s) = sample {
            if !(s > 0.0 && s.is_finite()) {
                return Err(format!("--sample: {s} is not a positive number of seconds"));
            }
            o.sample = s;
        }
        RunTiming::new(sc.duration, o.dt, o.sample).map_err(|e| format!("--sample: {e}"))?;
        sc.check_work(o.dt, o.sample)
            .map_err(|e| format!("--dt/--sample: {e}"))?;
        Ok(o)
    }
}

/// Why a scenario cannot be assembled with the given options.
#[derive(Debug, thiserror::Error)]
pub enum AssembleError {
    /// A field of the scenario that this plant or these options cannot honour.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A command's option that does not fit the scenario (e.g. `--sample`).
    #[error("{0}")]
    Options(String),
}

/// The label of what drives a run: a controller name, `a_then_b` for a switch, `open_loop`.
pub fn label(sc: &Scenario, controller: Option<ControllerKind>) -> String {
    match (&sc.drive, controller) {
        (Drive::OpenLoop(_), _) => "open_loop".into(),
        (Drive::ClosedLoop(_), Some(k)) => k.name().into(),
        (Drive::ClosedLoop(cl), None) => match cl.switch {
            Some(s) => format!("{}_then_{}", cl.controller.name(), s.to.name()),
            None => cl.controller.name().into(),
        },
    }
}

/// The plant of `kind` for `sc`, with the roll bench and the delayed load when asked. The
/// analytic model has neither (its q has all 8 degrees of freedom and a load from t = 0): it
/// refuses such a scenario rather than run it with part of it dropped.
pub fn plant(sc: &Scenario, kind: PlantKind) -> Result<Box<dyn Plant>, ConfigError> {
    plant_with(sc, kind, PlantUse::default())
}

/// How a run uses its plant, beyond the scenario: what changes its cost, never its numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlantUse {
    /// Integrate the input work ([`RunOptions::input_work`]; the rigid analytic plant is the
    /// one that can skip it).
    pub input_work: bool,
    /// A rapier plant steps through one engine world per thread (for many runs stepped in
    /// turn, as a vector environment's: `RapierPlant::with_engine_per_thread`).
    pub engine_per_thread: bool,
}

impl Default for PlantUse {
    fn default() -> Self {
        Self {
            input_work: true,
            engine_per_thread: false,
        }
    }
}

/// [`plant`], used as `used` says.
fn plant_with(
    sc: &Scenario,
    kind: PlantKind,
    used: PlantUse,
) -> Result<Box<dyn Plant>, ConfigError> {
    if sc.team.is_some() {
        return Err(ConfigError::Invalid {
            file: sc.file.clone(),
            field: "vehicles".into(),
            reason: "a team of vehicles flies through `uosl simulate`, `uosl validate`, `uosl bench` and `uosl.simulate`/`uosl.Simulator` in Python; this command flies one vehicle (docs/team.md 8)".into(),
        });
    }
    let input_work = used.input_work;
    let p = &sc.plant;
    let fail = |field: &str, reason: &str| ConfigError::Invalid {
        file: sc.file.clone(),
        field: field.into(),
        reason: reason.into(),
    };
    if !sc.params.form.is_paper() {
        model_form_limits(sc, kind)?;
    }
    match kind {
        PlantKind::Analytic if p.roll_bench => Err(fail(
            "plant.roll_bench",
            "the analytic model has no roll bench (it is the free 8-DOF system): run it with --plant rapier",
        )),
        PlantKind::Analytic if p.load_attached_at > 0.0 => Err(fail(
            "plant.load_attached_at",
            "the analytic model carries its load from t = 0: run it with --plant rapier",
        )),
        PlantKind::Analytic
            if sc
                .closed_loop()
                .and_then(|c| c.ground_phase)
                .is_some_and(|g| g.land_at.is_some()) =>
        {
            Err(fail(
                "ground_phase.land_at",
                "the analytic plant does not model the UAV's own contact, so it cannot land: run \
                 it with --plant rapier (docs/contact.md 4)",
            ))
        }
        PlantKind::Analytic if p.analytic.cable == AnalyticCable::Rigid && needs_slack(sc) => {
            Err(fail(
                "plant.analytic.cable",
                "a load placed off the cable's end or a scenario with [[obstacles]] needs a cable that \
                 can go slack: set [plant.analytic] cable = \"hybrid\" (docs/contact.md 2)",
            ))
        }
        PlantKind::Rapier if p.rapier.cable == CableKind::Spherical && needs_slack(sc) => Err(fail(
            "plant.rapier.cable",
            "a load placed off the cable's end or a scenario with [[obstacles]] needs a cable that can \
             go slack: set [plant.rapier] cable = \"rope\" (docs/contact.md 2)",
        )),
        PlantKind::Analytic => Ok(match p.analytic.cable {
            AnalyticCable::Rigid => {
                // The paper's model of the vehicle's load and cable (docs/model_form.md 4).
                let a = AnalyticPlant::new(sc.params.paper_model(), sc.initial);
                Box::new(if input_work {
                    a
                } else {
                    a.without_input_work()
                })
            }
            AnalyticCable::Hybrid => {
                // A point load on the cable, elastic if the vehicle's is (docs/model_form.md 4).
                let mut h = HybridPlant::new(sc.params.point_load_model(), sc.initial)
                    .with_contact(sc.terrain.clone());
                if let Some(at) = sc.initial_load_position {
                    h = h.with_load_at(at);
                }
                Box::new(h)
            }
        }),
        PlantKind::Rapier => {
            let mut r = RapierPlant::new(sc.params.clone(), sc.initial, p.rapier)
                .with_load_attached_at(p.load_attached_at);
            if p.rapier.cable == CableKind::Rope {
                r = r.with_contact(&sc.terrain);
                if let Some(at) = sc.initial_load_position {
                    r = r.with_load_at(at);
                }
            }
            if p.roll_bench {
                r = r.with_roll_bench();
            }
            if used.engine_per_thread {
                r = r.with_engine_per_thread();
            }
            Ok(Box::new(r))
        }
    }
}

/// `Err` for what a scenario whose vehicle has a rigid load or a cable with mass or stretch
/// (docs/model_form.md) cannot run on `kind`, else `Ok` of nothing: the caller goes on to build
/// the plant. Such a vehicle needs rapier's rope (the impulse joints of its cable are ropes and
/// springs), no roll bench, no load hung later and no surfaces (the rigid load's contact and a
/// cable on the ground are not modelled), and on rapier an inextensible chain of beads no
/// lighter than [`crate::plant::rapier::min_bead_mass`].
fn model_form_limits(sc: &Scenario, kind: PlantKind) -> Result<(), ConfigError> {
    let p = &sc.plant;
    let form = &sc.params.form;
    let fail = |field: &str, reason: String| ConfigError::Invalid {
        file: sc.file.clone(),
        field: field.into(),
        reason,
    };
    let what = "the vehicle's rigid load or cable with mass or stretch (docs/model_form.md)";
    if p.roll_bench {
        return Err(fail(
            "plant.roll_bench",
            format!("{what} is not modelled on the roll bench"),
        ));
    }
    if p.load_attached_at > 0.0 {
        return Err(fail(
            "plant.load_attached_at",
            format!("{what} hangs from t = 0"),
        ));
    }
    let elastic_analytic = kind == PlantKind::Analytic
        && p.analytic.cable == AnalyticCable::Hybrid
        && form.cable.stiffness.is_some();
    if (kind == PlantKind::Rapier || elastic_analytic)
        && (!sc.terrain.is_empty() || sc.initial_load_position.is_some())
    {
        return Err(fail(
            "ground",
            format!("{what} has no contact with surfaces yet: leave out [ground], [[obstacles]] and [initial] load_position"),
        ));
    }
    if kind == PlantKind::Rapier {
        if p.rapier.cable != CableKind::Rope {
            return Err(fail(
                "plant.rapier.cable",
                format!("{what} hangs on rapier's ropes and springs: set [plant.rapier] cable = \"rope\""),
            ));
        }
        let c = &form.cable;
        if c.mass_per_length > 0.0 && c.stiffness.is_none() {
            let n = p
                .rapier
                .cable_segments
                .unwrap_or(crate::plant::rapier::DEFAULT_CABLE_SEGMENTS);
            let bead = c.mass(sc.params.cable_length) / n as f64;
            let least = crate::plant::rapier::min_bead_mass(sc.params.uav_mass, p.rapier.substeps);
            if bead < least {
                return Err(fail(
                    "plant.rapier.cable_segments",
                    format!(
                        "each of the {n} segments of the inextensible cable weighs {bead:.3e} kg, less than \
                         {least:.3e} kg: rapier's impulse solver does not converge on a chain that light \
                         between the UAV and the load (docs/model_form.md 3); use fewer segments, more \
                         [plant.rapier] substeps, or give the cable a stiffness"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Whether `sc` can only run with a cable that can go slack: its load starts off the cable's end,
/// or it has obstacles (a rigid link has no contact, and would carry the load through them).
fn needs_slack(sc: &Scenario) -> bool {
    sc.initial_load_position.is_some() || !sc.terrain.obstacles.is_empty()
}

/// Whether runs of `sc` on `kind` have contact (docs/contact.md): a ground or obstacles, and a
/// cable that can go slack (with a rigid link the bodies do not touch the ground).
pub fn has_contact(sc: &Scenario, kind: PlantKind) -> bool {
    !sc.terrain.is_empty() && slack_cable(sc, kind)
}

/// True when the cable of `sc` on `kind` can go slack: the hybrid analytic model or rapier's
/// rope (their runs record the cable's mode and distance).
pub fn slack_cable(sc: &Scenario, kind: PlantKind) -> bool {
    match kind {
        PlantKind::Analytic => sc.plant.analytic.cable == AnalyticCable::Hybrid,
        PlantKind::Rapier => sc.plant.rapier.cable == crate::plant::CableKind::Rope,
    }
}

/// What a run of `sc` on `kind` records (closed loop, position reference, slack cable,
/// downwash, contact, the model form's bodies), for its columns.
pub fn run_kind(sc: &Scenario, kind: PlantKind) -> crate::record::columns::RunKind {
    crate::record::columns::RunKind {
        closed_loop: sc.closed_loop().is_some(),
        position_reference: sc.closed_loop().is_some_and(|c| c.position_reference()),
        slack_cable: slack_cable(sc, kind),
        downwash: sc.disturbances.downwash,
        contact: has_contact(sc, kind),
        rigid_load: kind == PlantKind::Rapier && sc.params.form.rigid_load.is_some(),
        cable_stretch: match kind {
            PlantKind::Rapier => !sc.params.form.cable.is_ideal(),
            PlantKind::Analytic => {
                sc.plant.analytic.cable == AnalyticCable::Hybrid
                    && sc.params.form.cable.stiffness.is_some()
            }
        },
        segments: match kind {
            PlantKind::Rapier if sc.params.form.cable.mass_per_length > 0.0 => sc
                .plant
                .rapier
                .cable_segments
                .unwrap_or(crate::plant::rapier::DEFAULT_CABLE_SEGMENTS),
            _ => 0,
        },
    }
}

/// The open-loop schedule, with each trimmed segment's hover trim at the initial attitude.
fn input_schedule(sc: &Scenario, segments: &[crate::config::OpenLoopSegment]) -> InputSchedule {
    let segments = segments
        .iter()
        .map(|s| InputSegment {
            t_end: s.t_end,
            input: match s.input {
                OpenLoopInput::RotorThrusts(f) => SegmentInput::RotorThrusts(f),
                OpenLoopInput::Wrench {
                    collective_up,
                    body_torque,
                    trim,
                } => {
                    let (trim_collective, trim_torque) = if trim {
                        hover_trim(&sc.params.paper_model(), &sc.initial)
                    } else {
                        (0.0, Vector3::zeros())
                    };
                    SegmentInput::Wrench {
                        collective_up: collective_up.unwrap_or(trim_collective),
                        body_torque: trim_torque + body_torque,
                    }
                }
            },
        })
        .collect();
    InputSchedule { segments }
}

/// What the controllers of `sc` believe of the vehicle: the true vehicle with the scenario's
/// `[controller.model]` fields in place (the plant always flies the true one).
pub fn controller_model(sc: &Scenario) -> VehicleModel {
    let truth = sc.params.controller_model();
    match sc.closed_loop() {
        Some(cl) => cl.model.apply(truth),
        None => truth,
    }
}

/// The believed and the true vehicle, for `metrics.json`, when the scenario tells the
/// controller something other than the truth.
pub fn model_record(sc: &Scenario) -> Option<crate::metrics::ModelRecord> {
    let cl = sc.closed_loop()?;
    if cl.model.is_truth() {
        return None;
    }
    Some(crate::metrics::ModelRecord {
        believed: (&controller_model(sc)).into(),
        truth: (&sc.params.controller_model()).into(),
    })
}

/// One controller of `kind` for `sc`, with its gains table, the believed model and, for a
/// position reference, the position loop.
pub fn controller(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    kind: ControllerKind,
) -> Result<Box<dyn uosl_controllers::Controller>, AssembleError> {
    controller_with(cl, sc, kind, cl.position_reference())
}

/// [`controller`], wrapped in the position loop when `position_loop` (which passes a reference
/// without a position through unchanged, docs/controller.md 9).
fn controller_with(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    kind: ControllerKind,
    position_loop: bool,
) -> Result<Box<dyn uosl_controllers::Controller>, AssembleError> {
    let setup = ControllerSetup {
        model: controller_model(sc),
        options: &cl.options,
        gains: cl.gains_of(kind),
        position_loop,
    };
    let built = kind.build(&setup).map_err(|reason| {
        AssembleError::Config(ConfigError::Invalid {
            file: sc.file.clone(),
            field: format!("controller.gains.{kind}"),
            reason,
        })
    })?;
    Ok(with_ground_phases(cl, sc, built))
}

/// `c` inside the scenario's ground phases, when it has them (docs/contact.md 5).
fn with_ground_phases(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    c: Box<dyn uosl_controllers::Controller>,
) -> Box<dyn uosl_controllers::Controller> {
    match cl.ground_phase {
        Some(g) => Box::new(crate::drive::GroundPhases::new(c, controller_model(sc), g)),
        None => c,
    }
}

/// The scenario's controllers (with the switch, if any), or `kind` alone for the whole run when
/// given (what `uosl compare` does), each built for the vehicle the controller believes in.
pub fn controllers(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    kind: Option<ControllerKind>,
) -> Result<ControllerSchedule, AssembleError> {
    controllers_with(cl, sc, kind, cl.position_reference())
}

/// [`controllers`], each wrapped in the position loop when `position_loop`.
fn controllers_with(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    kind: Option<ControllerKind>,
    position_loop: bool,
) -> Result<ControllerSchedule, AssembleError> {
    let first = kind.unwrap_or(cl.controller);
    let mut s = ControllerSchedule::single(controller_with(cl, sc, first, position_loop)?);
    if let (None, Some(sw)) = (kind, cl.switch) {
        s.stages
            .push((sw.at, controller_with(cl, sc, sw.to, position_loop)?));
    }
    Ok(s)
}

/// The run's surroundings: pushes, wind, drag and downwash, and the motors, seeded by the
/// scenario (docs/disturbances.md).
pub fn environment(sc: &Scenario) -> Environment {
    let a = sc.params.aero;
    let d = &sc.disturbances;
    let drag = DragModel {
        uav_linear: a.uav_linear_drag,
        load_cd_area: a.load_cd_area,
        air_density: a.air_density,
    };
    // Downwash acts on the load through its drag; alone, it turns on the load's drag only.
    let drag = match (d.drag, d.downwash) {
        (true, _) => Some(drag),
        (false, true) => Some(DragModel {
            uav_linear: [0.0; 3],
            ..drag
        }),
        (false, false) => None,
    };
    Environment {
        params: sc.params.clone(),
        disturbances: Disturbances {
            pushes: d.pushes.clone(),
            forces: d.forces.clone(),
            wind: d.wind.map(|w| Wind::new(w, sc.seed)),
            recorded_wind: d.recorded_wind.clone(),
            drag,
            downwash: downwash(sc),
            ground: d.ground,
            air: Default::default(),
        },
        actuators: Actuators::new(sc.actuators, sc.params.max_rotor_thrust),
    }
}

/// The rotor downwash of `sc`, if it has one: its wake model, seeded by the run's seed, above
/// its ground (docs/disturbances.md 4).
pub fn downwash(sc: &Scenario) -> Option<Downwash> {
    let d = &sc.disturbances;
    let a = sc.params.aero;
    d.downwash.then(|| {
        Downwash::new(
            &d.downwash_settings,
            a.rotor_radius,
            a.air_density,
            vehicle_diameter(&sc.params),
            d.ground,
            sc.seed,
        )
    })
}

/// The vehicle's diameter for the wake's merging depths [m]: twice the mean distance of the
/// rotor axes from the UAV's centre (docs/disturbances.md 4.2).
fn vehicle_diameter(p: &crate::model::Params) -> f64 {
    let rotors = p.mixer().rotor_positions();
    2.0 * rotors.iter().map(|r| r.xy().norm()).sum::<f64>() / 4.0
}

/// The driver of `sc` at step `dt`: its open-loop schedule, or its controllers (or `controller`
/// alone) behind its sensors, ticking at the scenario's rate.
pub fn driver(
    sc: &Scenario,
    controller: Option<ControllerKind>,
    dt: f64,
) -> Result<Box<dyn Driver>, AssembleError> {
    driver_with(sc, controller.map(Chosen::Kind), dt)
}

/// The controller of a run when not the scenario's: a built-in one by name, or one built
/// elsewhere (a user's, e.g. from Python).
pub enum Chosen {
    /// A built-in controller, with the scenario's gains table and believed model.
    Kind(ControllerKind),
    /// A controller built elsewhere (wrapped in the position loop for a position reference).
    Custom(Box<dyn uosl_controllers::Controller>),
}

/// The reference of a closed-loop scenario: its `[[reference]]` segments and `[trajectory]`.
fn reference_profile(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
) -> Result<ReferenceProfile, AssembleError> {
    Ok(ReferenceProfile {
        segments: cl.reference.clone(),
        path: cl
            .trajectory
            .as_ref()
            .map(LoadTrajectory::new)
            .transpose()
            .map_err(|reason| {
                AssembleError::Config(ConfigError::Invalid {
                    file: sc.file.clone(),
                    field: "trajectory".into(),
                    reason,
                })
            })?,
    })
}

fn driver_with(
    sc: &Scenario,
    controller: Option<Chosen>,
    dt: f64,
) -> Result<Box<dyn Driver>, AssembleError> {
    Ok(match &sc.drive {
        Drive::OpenLoop(segments) => {
            if controller.is_some() {
                return Err(AssembleError::Options(format!(
                    "{}: an open-loop scenario has no controller to replace",
                    sc.file.display()
                )));
            }
            Box::new(OpenLoop {
                params: sc.params.clone(),
                inputs: input_schedule(sc, segments),
                dt,
            })
        }
        Drive::ClosedLoop(cl) => {
            let schedule = match controller {
                None => controllers(cl, sc, None)?,
                Some(Chosen::Kind(k)) => controllers(cl, sc, Some(k))?,
                Some(Chosen::Custom(c)) => ControllerSchedule::single(if cl.position_reference() {
                    Box::new(crate::drive::PositionTracking {
                        inner: c,
                        position: uosl_controllers::position::LoadPositionLoop::default(),
                        model: controller_model(sc),
                    })
                } else {
                    c
                }),
            };
            Box::new(closed_loop_driver(cl, sc, schedule, dt)?)
        }
    })
}

/// The closed-loop driver of `sc` flying `schedule` at the scenario's rate behind its sensors
/// and reference.
fn closed_loop_driver(
    cl: &crate::config::ClosedLoop,
    sc: &Scenario,
    schedule: ControllerSchedule,
    dt: f64,
) -> Result<ClosedLoopDriver, AssembleError> {
    let every = sample_ratio(1.0 / cl.rate_hz, dt).map_err(|e| {
        AssembleError::Options(format!("{}: controller period: {e}", sc.file.display()))
    })?;
    let mut d = ClosedLoopDriver::new(schedule, reference_profile(cl, sc)?, every, dt);
    d.sensors = crate::drive::StepSensors::new(
        (!sc.sensors.is_perfect()).then(|| Sensors::new(sc.sensors, sc.seed)),
    );
    Ok(d)
}

/// The timing of a run of `sc` with options `o`, within the scenario's `[limits]`.
fn checked_timing(sc: &Scenario, o: &RunOptions) -> Result<RunTiming, AssembleError> {
    let timing = RunTiming::new(sc.duration, o.dt, o.sample)
        .map_err(|e| AssembleError::Options(format!("sample period: {e}")))?;
    sc.check_work(o.dt, o.sample)
        .map_err(|e| AssembleError::Options(format!("{}: {e}", sc.file.display())))?;
    Ok(timing)
}

/// The whole run of `sc` with options `o`: plant, driver, environment and timing.
pub fn run(sc: &Scenario, o: &RunOptions) -> Result<Run, AssembleError> {
    let timing = checked_timing(sc, o)?;
    let driver = driver(sc, o.controller, o.dt)?;
    Ok(Run::new(
        plant_with(sc, o.plant, o.plant_use())?,
        driver,
        environment(sc),
        timing,
    ))
}

/// [`run`] with its driver's type kept, for a load position commanded from outside the scenario
/// (`ClosedLoopDriver::load_position_hold`, the ROS node's `load_position` command, docs/ros.md
/// 3): the scenario's own controllers, each wrapped in the position loop even when the
/// scenario's reference has no position (the loop passes such a reference through unchanged,
/// so until a position is commanded the run is [`run`]'s bit for bit).
pub fn commanded_run(
    sc: &Scenario,
    o: &RunOptions,
) -> Result<Run<ClosedLoopDriver>, AssembleError> {
    let timing = checked_timing(sc, o)?;
    let Some(cl) = sc.closed_loop() else {
        return Err(AssembleError::Options(format!(
            "{}: an open-loop scenario has no controller to command",
            sc.file.display()
        )));
    };
    let driver = closed_loop_driver(cl, sc, controllers_with(cl, sc, None, true)?, o.dt)?;
    Ok(Run::new(
        plant_with(sc, o.plant, o.plant_use())?,
        Box::new(driver),
        environment(sc),
        timing,
    ))
}

/// [`run`] with a controller built elsewhere (a user's) for the whole run, behind the
/// scenario's sensors, reference, disturbances and motors: the same assembly as every run.
pub fn run_with_controller(
    sc: &Scenario,
    o: &RunOptions,
    controller: Box<dyn uosl_controllers::Controller>,
) -> Result<Run, AssembleError> {
    let timing = checked_timing(sc, o)?;
    if sc.closed_loop().is_none() {
        return Err(AssembleError::Options(format!(
            "{}: an open-loop scenario has no controller to replace",
            sc.file.display()
        )));
    }
    let driver = driver_with(sc, Some(Chosen::Custom(controller)), o.dt)?;
    Ok(Run::new(
        plant_with(sc, o.plant, o.plant_use())?,
        driver,
        environment(sc),
        timing,
    ))
}

/// The `.rrd` rates of `sc`.
pub fn rrd_settings(sc: &Scenario) -> RrdSettings {
    RrdSettings {
        scene_hz: sc.record.scene_hz,
        scalar_every: sc.record.scalar_every,
        ground_height: sc.disturbances.ground.map(|g| g.height),
    }
}

/// A run of `sc` on `kind` driven by an agent's actions of `action`, held `every` plant steps,
/// behind the scenario's sensors and reference (empty for an open-loop scenario), its plant
/// used as `used` says: what an episode and the Python `Simulator` step.
pub fn agent_run(
    sc: &Scenario,
    kind: PlantKind,
    action: ActionKind,
    every: u64,
    used: PlantUse,
) -> Result<Run<AgentDriver>, AssembleError> {
    let timing = RunTiming::new(sc.duration, sc.dt(), sc.sample)
        .map_err(|e| AssembleError::Options(format!("sample period: {e}")))?;
    let reference = match sc.closed_loop() {
        Some(cl) => reference_profile(cl, sc)?,
        None => ReferenceProfile::default(),
    };
    let driver = AgentDriver::new(
        action,
        attitude_loop(sc, action)?,
        sc.params.mixer(),
        sc.params.max_rotor_thrust,
        reference,
        (!sc.sensors.is_perfect()).then(|| Sensors::new(sc.sensors, sc.seed)),
        every,
        sc.dt(),
    );
    Ok(Run::new(
        plant_with(sc, kind, used)?,
        Box::new(driver),
        environment(sc),
        timing,
    ))
}

/// The attitude loop under an agent's attitude action: the scenario's controller with its outer
/// loops off (as in the paper's E1), its gains and believed model; `None` for other actions.
fn attitude_loop(
    s: &Scenario,
    action: ActionKind,
) -> Result<Option<Box<dyn uosl_controllers::Controller>>, AssembleError> {
    if action != ActionKind::Attitude {
        return Ok(None);
    }
    let Some(cl) = s.closed_loop() else {
        return Ok(None);
    };
    let options = uosl_controllers::CascadeOptions {
        outer_loops: false,
        ..cl.options
    };
    let setup = ControllerSetup {
        model: controller_model(s),
        options: &options,
        gains: cl.gains_of(cl.controller),
        position_loop: false,
    };
    cl.controller.build(&setup).map(Some).map_err(|reason| {
        AssembleError::Config(ConfigError::Invalid {
            file: s.file.clone(),
            field: format!("controller.gains.{}", cl.controller),
            reason,
        })
    })
}

/// What a learning environment asks of a scenario's episodes (docs/learning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeOptions {
    /// The plant.
    pub plant: PlantKind,
    /// The action.
    pub action: ActionKind,
    /// Initial-state randomisation.
    pub spread: InitialSpread,
    /// The default reward's weights.
    pub reward: RewardWeights,
    /// Rapier plants step through one engine world per thread ([`PlantUse`]): for batches
    /// of episodes; the numbers are the same either way.
    pub engine_per_thread: bool,
    /// Integrate the input work ([`RunOptions::input_work`]), which a recording of the episode
    /// plots: off for episodes that are never recorded (the vector environment's), where the
    /// analytic plant then skips it (4 of its 16 evaluations per step, with the same numbers
    /// otherwise).
    pub input_work: bool,
}

/// Episodes of `sc` for a learning agent: each reset builds the scenario's run (plant,
/// sensors, reference, environment, timing) from a fresh seed and a spread initial state, with
/// the agent's driver in place of the controllers (for the attitude action, the scenario
/// controller's attitude loop alone flies the agent's attitude). An episode lasts the
/// scenario's duration and ends early past `[limits] failure_swing_deg`/`failure_tilt_deg`.
pub fn episode(sc: &Scenario, o: &EpisodeOptions) -> Result<Episode, AssembleError> {
    let fail = |field: &str, reason: String| {
        AssembleError::Config(ConfigError::Invalid {
            file: sc.file.clone(),
            field: field.into(),
            reason,
        })
    };
    let cl = sc.closed_loop().ok_or_else(|| {
        fail(
            "controller",
            "a learning environment needs a closed-loop scenario: its [controller] rate_hz is \
             the agent's rate and its [[reference]] the task"
                .into(),
        )
    })?;
    let dt = sc.dt();
    let every = sample_ratio(1.0 / cl.rate_hz, dt)
        .map_err(|e| fail("controller.rate_hz", format!("controller period: {e}")))?;
    sc.check_work(dt, sc.sample)
        .map_err(|e| AssembleError::Options(format!("{}: {e}", sc.file.display())))?;
    // The spread must keep roll, pitch and the swing angles short of ±90°.
    for (i, name) in [
        (3, "roll"),
        (4, "pitch"),
        (6, "swing alpha"),
        (7, "swing beta"),
    ] {
        let (base, w) = (sc.initial.q[i], o.spread.q[i]);
        if !(w.is_finite() && w >= 0.0) || (base.abs() + w) >= std::f64::consts::FRAC_PI_2 {
            return Err(AssembleError::Options(format!(
                "initial spread: {name} {:.3}° ± {:.3}° reaches the ±90° singularity",
                base.to_degrees(),
                w.to_degrees()
            )));
        }
    }
    if let Some(i) = o
        .spread
        .q
        .iter()
        .chain(&o.spread.qdot)
        .position(|w| !(w.is_finite() && *w >= 0.0))
    {
        return Err(AssembleError::Options(format!(
            "initial spread: component {i} must be a finite half-width >= 0"
        )));
    }
    // Build once here, so a scenario that cannot run fails now with its field.
    let used = PlantUse {
        input_work: o.input_work,
        engine_per_thread: o.engine_per_thread,
    };
    agent_run(sc, o.plant, o.action, every, used)?;
    let template = sc.clone();
    let (plant_kind, action) = (o.plant, o.action);
    let factory = move |start: &EpisodeStart| -> Result<Run<AgentDriver>, String> {
        let mut s = template.clone();
        s.seed = start.seed;
        s.initial = start.initial;
        agent_run(&s, plant_kind, action, every, used).map_err(|e| e.to_string())
    };
    let p = &sc.params;
    let mixer = p.mixer();
    let facts = VehicleFacts {
        max_rotor_thrust: p.max_rotor_thrust,
        hover_rotor_thrust: (p.uav_mass + p.paper_model().load_mass) * p.gravity / 4.0,
        max_tilt_torque: 2.0 * mixer.arm_projection * p.max_rotor_thrust,
        max_yaw_torque: 2.0 * mixer.torque_ratio * p.max_rotor_thrust,
        believed: controller_model(sc),
    };
    let settings = EpisodeSettings {
        action: o.action,
        max_steps: ((sc.duration * cl.rate_hz).round() as u64).max(1),
        spread: o.spread,
        reward: o.reward,
        failure: FailureBounds {
            swing: sc.limits.failure_swing_deg.to_radians(),
            tilt: sc.limits.failure_tilt_deg.to_radians(),
        },
    };
    Episode::new(Box::new(factory), sc.initial, settings, facts, sc.seed)
        .map_err(|e| AssembleError::Options(format!("{}: {e}", sc.file.display())))
}

/// The team's run of `sc` (`[team]`, `[[vehicles]]`; docs/team.md): its plant, driver,
/// motors and disturbances, and timing. A team of one flies today's one-vehicle plant
/// (`plant::OneVehicle`), so it is bit for bit the same scenario written for one vehicle
/// with a rope cable.
pub fn team_run(sc: &Scenario, o: &RunOptions) -> Result<crate::sim::TeamRun, AssembleError> {
    team_run_with(sc, o, None)
}

/// The team's run of `sc` with its rotor thrusts set from outside through the returned
/// actions (one per vehicle, the hover's to start with): what `uosl.Simulator` steps.
pub fn team_agent_run(
    sc: &Scenario,
    plant: PlantKind,
) -> Result<(crate::sim::TeamRun, crate::drive::TeamActions), AssembleError> {
    let actions = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let o = RunOptions {
        plant,
        ..RunOptions::of(sc)
    };
    let run = team_run_with(sc, &o, Some(actions.clone()))?;
    Ok((run, actions))
}

fn team_run_with(
    sc: &Scenario,
    o: &RunOptions,
    agent: Option<crate::drive::TeamActions>,
) -> Result<crate::sim::TeamRun, AssembleError> {
    use crate::config::TeamLaw;
    use crate::drive::{Cooperative, Decentralised, Member, TeamClock};
    use crate::environment::TeamEnvironment;
    use crate::model::team;
    use crate::plant::{OneVehicle, RapierTeamPlant, TeamAnalyticPlant, TeamPlant};
    use uosl_controllers::team::{CableFollower, CooperativeGains, LoadForceLaw};
    use uosl_controllers::Tunable;

    let ts = sc.team.as_ref().ok_or_else(|| {
        AssembleError::Options(format!("{}: not a team scenario", sc.file.display()))
    })?;
    let fail = |field: String, reason: String| {
        AssembleError::Config(ConfigError::Invalid {
            file: sc.file.clone(),
            field,
            reason,
        })
    };
    let p = &ts.params;
    let no_hover = || {
        fail(
            "vehicles".into(),
            "the cables' directions admit no hover".into(),
        )
    };
    let (states, hover_thrusts) = team::hover_states(
        p,
        ts.load_position,
        &ts.directions,
        ts.attachments(),
        &ts.yaws,
    )
    .ok_or_else(no_hover)?;
    let initial = team::TeamState::new(ts.load_position, Vector3::zeros(), &states);
    let (tensions, _) =
        team::hover_tensions(p, &ts.directions, ts.attachments()).ok_or_else(no_hover)?;
    // Each cable's force on the load at the hover: μ_i0 = −T_i n_i.
    let nominal: Vec<Vector3<f64>> = tensions
        .iter()
        .zip(&ts.directions)
        .map(|(t, n)| -n * *t)
        .collect();
    let mut options = sc.plant.rapier;
    options.cable = CableKind::Rope;
    let plant: Box<dyn TeamPlant> = match (p.len(), o.plant, &ts.rigid_load) {
        (_, PlantKind::Analytic, Some(_)) => {
            return Err(fail(
                "team.load_shape".into(),
                "the analytic team model carries a point load: a rigid shared load flies on rapier (--plant rapier; docs/team.md 3.5)".into(),
            ))
        }
        (_, PlantKind::Rapier, Some((_, rigid))) => Box::new(RapierTeamPlant::with_rigid_load(
                p.clone(),
                ts.load_position,
                rigid,
                &states,
                options,
            )),
        (1, kind, None) => {
            let mut one = p.vehicles[0].clone();
            one.load_mass = p.load_mass;
            let state = team::members(p, &initial)[0].state;
            let single: Box<dyn Plant> = match kind {
                PlantKind::Rapier => Box::new(RapierPlant::new(one, state, options)),
                PlantKind::Analytic => Box::new(AnalyticPlant::new(one, state)),
            };
            Box::new(OneVehicle(single))
        }
        (_, PlantKind::Rapier, None) => {
            Box::new(RapierTeamPlant::new(p.clone(), &initial, options))
        }
        (_, PlantKind::Analytic, None) => Box::new(TeamAnalyticPlant::new(p.clone(), initial)),
    };
    let Drive::ClosedLoop(cl) = &sc.drive else {
        return Err(fail(
            "controller".into(),
            "a team flies under a [controller]".into(),
        ));
    };
    let every = sample_ratio(1.0 / cl.rate_hz, o.dt).map_err(|e| {
        AssembleError::Options(format!("{}: controller period: {e}", sc.file.display()))
    })?;
    let clock = TeamClock {
        control_every: every,
        dt: o.dt,
    };
    let reference = reference_profile(cl, sc)?;
    let driver: Box<dyn crate::drive::TeamDriver> = match (&ts.law, agent) {
        (_, Some(actions)) => {
            *actions.lock().unwrap_or_else(|e| e.into_inner()) = hover_thrusts;
            Box::new(crate::drive::TeamAgent { actions, reference })
        }
        (TeamLaw::Cooperative(named), None) => {
            let mut gains = CooperativeGains::default();
            for (name, v) in named {
                gains
                    .set_gain(name, v)
                    .map_err(|e| fail(format!("team.gains.{name}"), e.to_string()))?;
            }
            let law = LoadForceLaw {
                load_mass: p.load_mass,
                gravity: p.gravity,
                gains,
            };
            let followers = p
                .vehicles
                .iter()
                .map(|v| CableFollower {
                    vehicle: v.controller_model(),
                    gains,
                    max_collective: cl.options.max_collective,
                })
                .collect();
            Box::new(Cooperative::new(law, followers, nominal, reference, clock))
        }
        (TeamLaw::Decentralised(kinds), None) => {
            let mut members = Vec::with_capacity(kinds.len());
            for (i, (kind, v)) in kinds.iter().zip(&p.vehicles).enumerate() {
                let setup = ControllerSetup {
                    model: v.controller_model(),
                    options: &cl.options,
                    gains: cl.gains_of(*kind),
                    position_loop: cl.position_reference(),
                };
                let controller = kind
                    .build(&setup)
                    .map_err(|e| fail(format!("controller.gains.{kind}"), e))?;
                // The nominal cable force less its share's weight: the internal force.
                let internal = nominal[i] + Vector3::z() * (v.load_mass * p.gravity);
                let internal_acceleration = if internal.norm() <= 1e-9 * p.total_mass() * p.gravity
                {
                    Vector3::zeros()
                } else {
                    let mass = controller.feedforward_mass().ok_or_else(|| {
                        fail(
                            format!("vehicles[{i}].controller"),
                            format!("the {kind} law cannot carry a share of an internal force (docs/team.md 4.1): its load loop takes its own cable for the load's only support, so a cable off the vertical is a swing to damp, which it does by accelerating its hook. Fly this team cooperative, hang its cables straight (tilt_deg = 0), or give this vehicle the pid or backstepping law"),
                        )
                    })?;
                    internal / mass
                };
                members.push(Member {
                    controller,
                    internal_acceleration,
                });
            }
            Box::new(Decentralised::new(members, reference, clock))
        }
    };
    let d = &sc.disturbances;
    let a = p.vehicles[0].aero;
    let environment = TeamEnvironment {
        actuators: p
            .vehicles
            .iter()
            .map(|v| Actuators::new(sc.actuators, v.max_rotor_thrust))
            .collect(),
        faults: ts.faults.clone(),
        wind: d.wind.map(|w| Wind::new(w, sc.seed)),
        recorded_wind: d.recorded_wind.clone(),
        drag: d.drag.then_some(DragModel {
            uav_linear: a.uav_linear_drag,
            load_cd_area: a.load_cd_area,
            air_density: a.air_density,
        }),
        pushes: d.pushes.clone(),
        last_wind: Vector3::zeros(),
    };
    let timing = RunTiming::new(sc.duration, o.dt, o.sample).map_err(AssembleError::Options)?;
    Ok(crate::sim::TeamRun::new(plant, driver, environment, timing))
}
