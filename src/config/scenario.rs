//! Scenario files: read, edited by `--set`, checked field by field, converted to [`Scenario`].

use std::path::Path;

use nalgebra::{SVector, Vector2, Vector3};
use serde::Deserialize;

use super::error::{check_numbers, read_table, Checker, ConfigError};
use super::schema::{
    CTermSpec, ControllerModelSpec, ControllerSpec, CorrectionSpec, FormSpec, FrameSpec,
    InitialSpec, InputSpec, PathKindSpec, ReferenceSpec, ScenarioFile, SensorSpec, ThrustFromSpec,
    TrajectorySpec, VelocityGainSpec,
};
use super::table::{read_series, SeriesColumns};
use super::{
    set_path, BelievedModel, ClosedLoop, ControllerSwitch, DisturbanceSettings, Drive,
    OpenLoopInput, OpenLoopSegment, PlantSettings, RecordSettings, Scenario,
};
use crate::contact::{Surface, Terrain};
use crate::drive::GroundPhaseSettings;
use crate::drive::{
    ControllerKind, LoadPathSettings, NamedGains, PathKind, PathRow, ReferenceSegment,
};
use crate::environment::{
    DownwashSettings, ForceFrame, Ground, Push, PushTarget, RecordedForce, SensorChannel,
    SensorSettings, TimeSeries, WakeModel,
};
use crate::model::{Params, State, Vector8};
use crate::sim::sample_ratio;

impl Scenario {
    /// Reads the scenario file, its vehicle file, applies overrides and validates everything.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::load_with(file, &[])
    }

    /// Like [`Scenario::load`], with fields set first (`("controller.velocity_gain",
    /// "literal")`, see [`set_path`]); what is set is validated like the rest of the file.
    pub fn load_with(file: &Path, sets: &[(String, String)]) -> Result<Self, ConfigError> {
        Self::from_table(file, read_table(file)?, sets)
    }

    /// The closed-loop scenario of a vehicle file alone: the vehicle hovering with its load at
    /// rest for 1 s under the default `[controller]` (and the fields `sets` gives), every other
    /// field its default. What a built-in controller made from a vehicle is built for (the
    /// Python package's `uosl.controllers`); errors name the vehicle file.
    pub fn around_vehicle(vehicle: &Path, sets: &[(String, String)]) -> Result<Self, ConfigError> {
        let name = vehicle.file_stem().unwrap_or_default().to_string_lossy();
        let file_name = vehicle.file_name().unwrap_or_default().to_string_lossy();
        let mut table = toml::Table::new();
        table.insert("name".into(), toml::Value::String(name.into_owned()));
        table.insert(
            "vehicle".into(),
            toml::Value::String(file_name.into_owned()),
        );
        table.insert("duration".into(), toml::Value::Float(1.0));
        table.insert("controller".into(), toml::Value::Table(toml::Table::new()));
        Self::from_table(vehicle, table, sets)
    }

    /// A scenario file like [`Scenario::load_with`], or a vehicle file (a `[uav]` table and no
    /// `vehicle` field) as its [`Scenario::around_vehicle`] scenario.
    pub fn load_scenario_or_vehicle(
        file: &Path,
        sets: &[(String, String)],
    ) -> Result<Self, ConfigError> {
        let table = read_table(file)?;
        if table.contains_key("uav") && !table.contains_key("vehicle") {
            Self::around_vehicle(file, sets)
        } else {
            Self::from_table(file, table, sets)
        }
    }

    /// A scenario from its file's table, with fields set first.
    fn from_table(
        file: &Path,
        mut table: toml::Table,
        sets: &[(String, String)],
    ) -> Result<Self, ConfigError> {
        for (k, v) in sets {
            set_path(file, &mut table, k, v)?;
        }
        if !sets.is_empty() {
            check_numbers(file, &toml::Value::Table(table.clone()), "")?;
        }
        let written = TeamFacts::of(&table);
        let spec: ScenarioFile =
            ScenarioFile::deserialize(toml::Value::Table(table)).map_err(|e| {
                ConfigError::Parse {
                    file: file.to_path_buf(),
                    message: super::error::toml_message(&e, None),
                }
            })?;
        let vehicle_path = file.parent().unwrap_or(Path::new(".")).join(&spec.vehicle);
        // A vehicle file that cannot be read is the scenario's `vehicle` field's error; one
        // that is read but wrong names its own file and field.
        let (mut params, form) =
            super::vehicle::load_vehicle_parts(&vehicle_path).map_err(|e| match e {
                ConfigError::Read { .. } => ConfigError::Invalid {
                    file: file.to_path_buf(),
                    field: "vehicle".into(),
                    reason: e.to_string(),
                },
                other => other,
            })?;
        let c = Checker { file };
        let o = &spec.vehicle_overrides;
        if let Some(l) = o.suspension_point {
            c.finite_all("vehicle_overrides.suspension_point", &l)?;
            params.suspension_point = Vector3::from(l);
        }
        if let Some(m) = o.load_mass {
            c.positive("vehicle_overrides.load_mass", m)?;
            let (lo, hi) = super::vehicle::LOAD_MASS_RANGE;
            params.load_mass = c.within("vehicle_overrides.load_mass", m, lo, hi, "kg")?;
        }
        if let Some(l) = o.cable_length {
            c.positive("vehicle_overrides.cable_length", l)?;
            let (lo, hi) = super::vehicle::CABLE_RANGE;
            params.cable_length = c.within("vehicle_overrides.cable_length", l, lo, hi, "m")?;
        }
        if let Some(shape) = o.load_shape {
            for (name, v) in shape.sizes() {
                let field = format!("vehicle_overrides.load_shape.{name}");
                c.positive(&field, v)?;
                c.within(&field, v, 0.0, 100.0, "m")?;
            }
            params.shapes.load = shape;
        }
        // The form follows the load's mass, shape and cable as overridden.
        if o.load_mass.is_some()
            || o.cable_length.is_some()
            || o.load_shape.is_some()
            || o.load_rigid_body.is_some()
            || o.cable.is_some()
        {
            *params.form = form
                .overridden(file, o.load_rigid_body, o.cable)
                .model_form(
                    &params.shapes.load,
                    params.load_mass,
                    params.cable_length,
                    params.gravity,
                )?;
        }
        if let Some(l) = o.suspension_point {
            let n = Vector3::from(l).norm();
            if n >= params.cable_length * 10.0 + 10.0 {
                return Err(c.fail(
                    "vehicle_overrides.suspension_point",
                    format!("|L| = {n} m is implausibly large"),
                ));
            }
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
        if r.engine_steps == 0 || r.engine_steps > 1000 {
            return Err(c.fail(
                "plant.rapier.engine_steps",
                format!("must be in 1..=1000, got {}", r.engine_steps),
            ));
        }
        if r.stabilization_iterations > 1000 {
            return Err(c.fail(
                "plant.rapier.stabilization_iterations",
                "must be at most 1000",
            ));
        }
        check_model_form(&c, &params, &spec.plant.rapier)?;
        let sample = c.positive("output.sample", spec.output.sample)?;
        sample_ratio(sample, dt).map_err(|e| c.fail("output.sample", e))?;
        if spec.limits.max_steps == 0 || spec.limits.max_samples == 0 {
            return Err(c.fail("limits", "max_steps and max_samples must be at least 1"));
        }
        if !(2..=super::table::MAX_SERIES_ROWS).contains(&spec.limits.max_series_rows) {
            return Err(c.fail(
                "limits.max_series_rows",
                format!(
                    "{} is outside [2, {}] (a time series needs two rows; the file size limit, {} MiB, bounds the rest)",
                    spec.limits.max_series_rows,
                    super::table::MAX_SERIES_ROWS,
                    super::table::MAX_SERIES_BYTES >> 20
                ),
            ));
        }
        for (field, v) in [
            ("limits.failure_swing_deg", spec.limits.failure_swing_deg),
            ("limits.failure_tilt_deg", spec.limits.failure_tilt_deg),
        ] {
            c.open_range(
                field,
                v,
                0.0,
                90.0,
                "a failure bound is an angle short of the ±90° singularity",
            )?;
        }
        let initial = initial_state(&c, &spec.initial)?;
        for (i, m) in spec.metrics.iter().enumerate() {
            let f = |name: &str| format!("metrics[{i}].{name}");
            c.finite(&f("t_start"), m.t_start)?;
            c.finite(&f("t_end"), m.t_end)?;
            c.after(&f("t_end"), m.t_end, m.t_start, "start")?;
            c.finite(&f("target"), m.target)?;
            c.positive(&f("band"), m.band)?;
        }
        let mut pushes = Vec::with_capacity(spec.pushes.len());
        for (i, p) in spec.pushes.iter().enumerate() {
            let f = |name: &str| format!("pushes[{i}].{name}");
            c.finite(&f("t"), p.t)?;
            c.finite_all(&f("impulse"), &p.impulse)?;
            let d = c.finite(&f("duration_s"), p.duration_s)?;
            if d < 0.0 {
                return Err(c.fail(f("duration_s"), "must be >= 0"));
            }
            c.within(&f("t"), p.t, -1e6, 1e6, "s")?;
            c.bounded_all(&f("impulse"), &p.impulse, 1e6, "N·s")?;
            c.within(&f("duration_s"), d, 0.0, 1e6, "s")?;
            // Duration 0 ("one plant step") is made a pulse below, once the step is known.
            pushes.push(Push {
                time: p.t,
                duration: d,
                impulse: Vector3::from(p.impulse),
                target: p.body,
            });
        }
        let dir = file.parent().unwrap_or(Path::new("."));
        let mut recorded_wind = None;
        if let Some(w) = &spec.wind {
            if let Some(f) = &w.file {
                if w.mean != [0.0; 3] || w.turbulence_w20 != 0.0 {
                    return Err(c.fail(
                        "wind.file",
                        "a recorded wind replaces the wind model: give either `file` or `mean`/`turbulence_w20`",
                    ));
                }
                let rows = series(
                    &c,
                    "wind.file",
                    &dir.join(f),
                    &SeriesColumns {
                        required: &["wx", "wy", "wz"],
                        optional: &[],
                    },
                    false,
                    spec.limits.max_series_rows,
                )?;
                recorded_wind = Some(TimeSeries {
                    times: rows.iter().map(|r| r.t).collect(),
                    values: rows
                        .iter()
                        .map(|r| Vector3::new(r.values[0], r.values[1], r.values[2]))
                        .collect(),
                });
            }
        }
        let mut forces = Vec::with_capacity(spec.disturbances.force_file.len());
        for (i, ff) in spec.disturbances.force_file.iter().enumerate() {
            let field = format!("disturbances.force_file[{i}]");
            if ff.body == PushTarget::Load && ff.frame == FrameSpec::Body {
                return Err(c.fail(
                    format!("{field}.frame"),
                    "body axes are the UAV's: a force on the load is given in NED",
                ));
            }
            let path = dir.join(&ff.file);
            let rows = series(
                &c,
                &format!("{field}.file"),
                &path,
                &SeriesColumns {
                    required: &["fx", "fy", "fz"],
                    optional: &[&["tx", "ty", "tz"]],
                },
                true,
                spec.limits.max_series_rows,
            )?;
            if ff.body == PushTarget::Load && !rows[0].groups[0].is_empty() {
                return Err(c.fail(
                    format!("{field}.file"),
                    format!(
                        "{}:1: torque columns (tx, ty, tz) act on the UAV only; this file pushes the load",
                        path.display()
                    ),
                ));
            }
            forces.push(RecordedForce {
                series: TimeSeries {
                    times: rows.iter().map(|r| r.t).collect(),
                    values: rows
                        .iter()
                        .map(|r| {
                            let t = r.groups[0].as_slice();
                            let t = if t.is_empty() { &[0.0; 3][..] } else { t };
                            SVector::<f64, 6>::from_column_slice(&[
                                r.values[0],
                                r.values[1],
                                r.values[2],
                                t[0],
                                t[1],
                                t[2],
                            ])
                        })
                        .collect(),
                },
                target: ff.body,
                frame: match ff.frame {
                    FrameSpec::Ned => ForceFrame::Ned,
                    FrameSpec::Body => ForceFrame::Body,
                },
            });
        }
        if let Some(w) = &spec.wind {
            c.finite_all("wind.mean", &w.mean)?;
            c.finite("wind.turbulence_w20", w.turbulence_w20)?;
            if w.turbulence_w20 < 0.0 {
                return Err(c.fail("wind.turbulence_w20", "must be >= 0"));
            }
            c.positive("wind.min_airspeed", w.min_airspeed)?;
            c.bounded_all("wind.mean", &w.mean, 1e3, "m/s")?;
            c.within("wind.turbulence_w20", w.turbulence_w20, 0.0, 1e3, "m/s")?;
            c.within("wind.min_airspeed", w.min_airspeed, 0.0, 1e3, "m/s")?;
        }
        let downwash = downwash_on(&spec);
        let downwash_settings = downwash_settings(&c, &spec)?;
        let ground = ground(&c, &spec, &params, &initial)?;
        let (terrain, initial_load_position) = terrain(&c, &spec, &params, &initial)?;
        let sensors = sensor_settings(&c, &spec.sensors)?;
        let tau = c.finite(
            "actuators.motor_time_constant_s",
            spec.actuators.motor_time_constant_s,
        )?;
        if tau < 0.0 {
            return Err(c.fail("actuators.motor_time_constant_s", "must be >= 0"));
        }
        c.within("actuators.motor_time_constant_s", tau, 0.0, 1e5, "s")?;
        c.positive("record.scene_hz", spec.record.scene_hz)?;
        c.within("record.scene_hz", spec.record.scene_hz, 0.0, 1e6, "Hz")?;
        if spec.record.scalar_every == 0 || spec.record.scalar_every > 1 << 32 {
            return Err(c.fail("record.scalar_every", "must be in 1..=2^32"));
        }
        let attach = c.finite("plant.load_attached_at", spec.plant.load_attached_at)?;
        if attach < 0.0 || attach >= spec.duration {
            return Err(c.fail(
                "plant.load_attached_at",
                format!("{attach} s is outside [0, duration)"),
            ));
        }
        let drive = match &spec.controller {
            None => {
                if !spec.reference.is_empty() {
                    return Err(c.fail("reference", "a reference needs a [controller]"));
                }
                if spec.trajectory.is_some() {
                    return Err(c.fail("trajectory", "a trajectory needs a [controller]"));
                }
                if spec.ground_phase.is_some() {
                    return Err(c.fail("ground_phase", "the ground phases need a [controller]"));
                }
                Drive::OpenLoop(input_schedule(&c, &spec.inputs, spec.duration)?)
            }
            Some(ctrl) => {
                if !spec.inputs.is_empty() {
                    return Err(c.fail(
                        "inputs",
                        "give either open-loop [[inputs]] or a [controller], not both",
                    ));
                }
                let mut cl = closed_loop(
                    &c,
                    ctrl,
                    &spec.reference,
                    spec.trajectory.as_ref(),
                    dir,
                    &params,
                    spec.limits.max_series_rows,
                )?;
                cl.ground_phase = spec
                    .ground_phase
                    .as_ref()
                    .map(|g| ground_phase(&c, g))
                    .transpose()?;
                sample_ratio(1.0 / cl.rate_hz, dt)
                    .map_err(|e| c.fail("controller.rate_hz", format!("controller period: {e}")))?;
                Drive::ClosedLoop(cl)
            }
        };
        let team = team(
            &c, file, &spec, &written, &params, &drive, &pushes, &sensors,
        )?;
        Ok(Self {
            file: file.to_path_buf(),
            team,
            name: spec.name,
            description: spec.description,
            params,
            duration: spec.duration,
            seed: spec.seed,
            initial,
            initial_load_position,
            terrain,
            plant: PlantSettings {
                kind: spec.plant.kind,
                dt,
                rapier: spec.plant.rapier,
                analytic: spec.plant.analytic,
                roll_bench: spec.plant.roll_bench,
                load_attached_at: attach,
            },
            sample,
            drive,
            disturbances: DisturbanceSettings {
                pushes: pushes
                    .into_iter()
                    .map(|p| {
                        if p.duration > 0.0 {
                            p
                        } else {
                            Push::one_step(p.time, p.impulse, p.target, dt)
                        }
                    })
                    .collect(),
                forces,
                wind: spec
                    .wind
                    .as_ref()
                    .filter(|w| w.file.is_none())
                    .map(|w| w.settings()),
                recorded_wind,
                drag: spec.disturbances.drag,
                downwash,
                downwash_settings,
                ground,
            },
            sensors,
            actuators: spec.actuators,
            metrics: spec.metrics,
            record: RecordSettings {
                rrd: spec.record.rrd,
                scene_hz: spec.record.scene_hz,
                scalar_every: spec.record.scalar_every,
                plots: spec.record.plots,
                open_at_end: spec.record.open_at_end,
            },
            limits: super::Limits {
                max_steps: spec.limits.max_steps,
                max_samples: spec.limits.max_samples,
                max_series_rows: spec.limits.max_series_rows,
                failure_swing_deg: spec.limits.failure_swing_deg,
                failure_tilt_deg: spec.limits.failure_tilt_deg,
            },
        })
        .and_then(|sc: Scenario| {
            sc.check_work(dt, sample)
                .map_err(|e| c.fail("plant.dt", e))?;
            Ok(sc)
        })
    }
}

/// A time series named by the scenario's `field`: any error of the file (unreadable, or a bad
/// line, which the message names as `file:line`) is that field's error.
fn series(
    c: &Checker,
    field: &str,
    file: &Path,
    columns: &SeriesColumns,
    allow_jumps: bool,
    max_rows: u64,
) -> Result<Vec<super::table::SeriesRow>, ConfigError> {
    read_series(file, columns, allow_jumps, max_rows).map_err(|e| c.fail(field, e.to_string()))
}

/// Whether the rotor wake reaches the load: `[disturbances] downwash` when the file says, else
/// whether it has a `[downwash]` table (writing one asks for it; `downwash = false` turns it
/// off again, e.g. from `--set`).
fn downwash_on(spec: &ScenarioFile) -> bool {
    spec.disturbances
        .downwash
        .unwrap_or(spec.downwash.is_some())
}

/// `[downwash]`: the wake model's settings, checked (docs/disturbances.md 4.5).
fn downwash_settings(c: &Checker, spec: &ScenarioFile) -> Result<DownwashSettings, ConfigError> {
    let Some(d) = spec.downwash else {
        return Ok(DownwashSettings::default());
    };
    let f = |name: &str| format!("downwash.{name}");
    c.within(
        &f("near_wake_radii"),
        d.near_wake_radii,
        0.0,
        100.0,
        "rotor radii",
    )?;
    c.positive(&f("near_wake_radii"), d.near_wake_radii)?;
    c.within(&f("spreading_rate"), d.spreading_rate, 0.0, 1.0, "")?;
    c.positive(&f("spreading_rate"), d.spreading_rate)?;
    c.finite_all(&f("merge_diameters"), &d.merge_diameters)?;
    let [a, b] = d.merge_diameters;
    if !(0.0 <= a && a < b && b <= 100.0) {
        return Err(c.fail(
            f("merge_diameters"),
            format!(
                "[{a}, {b}]: must be [start, end] vehicle diameters with 0 <= start < end <= 100"
            ),
        ));
    }
    c.finite_all(&f("turbulence_intensity"), &d.turbulence_intensity)?;
    for (i, name) in ["axial", "lateral"].iter().enumerate() {
        let v = d.turbulence_intensity[i];
        if !(0.0..=2.0).contains(&v) {
            return Err(c.fail(
                f("turbulence_intensity"),
                format!(
                    "the {name} intensity {v} must be in [0, 2] (rms over the mean wake speed)"
                ),
            ));
        }
    }
    c.positive(&f("length_scale"), d.length_scale)?;
    c.within(
        &f("length_scale"),
        d.length_scale,
        0.0,
        100.0,
        "half-widths",
    )?;
    Ok(d)
}

/// `[ground]`, checked: a finite height at or below the initial UAV and load (docs/disturbances.md
/// 4.4), and only with a wake model that knows it.
fn ground(
    c: &Checker,
    spec: &ScenarioFile,
    params: &Params,
    initial: &State,
) -> Result<Option<Ground>, ConfigError> {
    let Some(g) = spec.ground else {
        return Ok(None);
    };
    c.within("ground.height", g.height, -1e5, 1e5, "m")?;
    let load = crate::model::kinematics::Kinematics::new(params, initial).load_position;
    for (what, z) in [("UAV", initial.q[2]), ("load", load.z)] {
        if g.clearance(z) <= 0.0 && spec.initial.load_position.is_none() {
            return Err(c.fail(
                "ground.height",
                format!(
                    "the {what} starts at z = {z:.4} m, not above the ground at z = {} m (NED: \
                     up is -z)",
                    g.height
                ),
            ));
        }
    }
    c.within("ground.friction", g.friction, 0.0, 10.0, "")?;
    c.within("ground.restitution", g.restitution, 0.0, 1.0, "")?;
    if downwash_on(spec) && spec.downwash.is_some_and(|d| d.model == WakeModel::TopHat) {
        return Err(c.fail(
            "downwash.model",
            "the tophat wake has no ground model: use merged_jet with a [ground], or remove [ground]",
        ));
    }
    Ok(Some(g))
}

/// The surfaces (`[ground]`, `[[obstacles]]`) and where the load starts when `[initial]
/// load_position` places it (docs/contact.md 2), checked: positive sizes, μ in [0, 10], e in
/// [0, 1]; no body starting inside the ground or an obstacle; the load within the cable's reach
/// of the hook; a cable long enough for the load to hang clear of the UAV's gear.
fn terrain(
    c: &Checker,
    spec: &ScenarioFile,
    params: &Params,
    initial: &State,
) -> Result<(Terrain, Option<Vector3<f64>>), ConfigError> {
    let mut terrain = Terrain {
        ground: spec.ground.map(|g| {
            (
                g.height,
                Surface {
                    friction: g.friction,
                    restitution: g.restitution,
                },
            )
        }),
        obstacles: Vec::with_capacity(spec.obstacles.len()),
    };
    if spec.obstacles.len() > MAX_OBSTACLES {
        return Err(c.fail(
            "obstacles",
            format!("{} boxes; at most {MAX_OBSTACLES}", spec.obstacles.len()),
        ));
    }
    for (i, o) in spec.obstacles.iter().enumerate() {
        let f = |name: &str| format!("obstacles[{i}].{name}");
        c.bounded_all(&f("center"), &o.center, 1e5, "m")?;
        for (k, v) in o.size.iter().enumerate() {
            c.positive(&format!("obstacles[{i}].size[{k}]"), *v)?;
            c.within(&format!("obstacles[{i}].size[{k}]"), *v, 0.0, 1e4, "m")?;
        }
        c.within(&f("friction"), o.friction, 0.0, 10.0, "")?;
        c.within(&f("restitution"), o.restitution, 0.0, 1.0, "")?;
        terrain.obstacles.push(*o);
    }
    let shapes = params.shapes;
    let k = crate::model::kinematics::Kinematics::new(params, initial);
    let hook = k.suspension_point;
    let half = shapes.load.half_height();
    let load = match &spec.initial.load_position {
        None => None,
        Some(v) => {
            let field = "initial.load_position";
            for (i, x) in v.iter().enumerate() {
                c.within(&format!("{field}[{i}]"), *x, -1e5, 1e5, "m")?;
            }
            Some(match *v.as_slice() {
                [x, y] => {
                    let at = Vector3::new(x, y, f64::NEG_INFINITY);
                    let Some(s) = terrain.support_below(&at, f64::NEG_INFINITY, 0.0) else {
                        return Err(c.fail(
                            field,
                            "[x, y] rests the load on the surface under it, and there is none: \
                             give [x, y, z] or a [ground]",
                        ));
                    };
                    Vector3::new(x, y, s.height - half)
                }
                [x, y, z] => Vector3::new(x, y, z),
                _ => {
                    return Err(c.fail(
                        field,
                        format!("{} numbers: give [x, y] (resting) or [x, y, z]", v.len()),
                    ))
                }
            })
        }
    };
    if let Some(p) = load {
        let d = (p - hook).norm();
        if d > params.cable_length * (1.0 + 1e-9) {
            return Err(c.fail(
                "initial.load_position",
                format!(
                    "the load is {d:.4} m from the hook, farther than the cable's {} m",
                    params.cable_length
                ),
            ));
        }
    }
    if terrain.is_empty() {
        return Ok((terrain, load));
    }
    let load_at = load.unwrap_or(k.load_position);
    // Nothing starts inside a surface (resting on one, within a micrometre, is fine).
    const TOUCH: f64 = 1e-6;
    let load_box = shapes.load.half_extents();
    if let Some((height, _)) = terrain.ground {
        if load_at.z + half > height + TOUCH {
            return Err(c.fail(
                "ground.height",
                format!(
                    "the load's shape reaches z = {:.4} m, into the ground at z = {height} m \
                     (NED: up is -z)",
                    load_at.z + half
                ),
            ));
        }
    }
    let uav_points = uav_points(params, &k.rotation, &initial.uav_position());
    for (what, p, r) in &uav_points {
        if let Some((height, _)) = terrain.ground {
            if p.z + r > height + TOUCH {
                return Err(c.fail(
                    "ground.height",
                    format!(
                        "the UAV's {what} reaches z = {:.4} m, into the ground at z = {height} m",
                        p.z + r
                    ),
                ));
            }
        }
    }
    for (i, o) in terrain.obstacles.iter().enumerate() {
        let overlap = (load_at - Vector3::from(o.center)).abs() - o.half_extents() - load_box;
        if overlap.max() < -TOUCH {
            return Err(c.fail(
                format!("obstacles[{i}]"),
                format!("the load starts inside this box (centre {load_at:?} m)"),
            ));
        }
        for (what, p, r) in &uav_points {
            if o.signed_distance(p) < r - TOUCH {
                return Err(c.fail(
                    format!("obstacles[{i}]"),
                    format!("the UAV's {what} starts inside this box"),
                ));
            }
        }
    }
    // Hanging plumb below the hook of the level UAV, the load's top clears the gear and frame.
    let lowest = shapes
        .gear
        .height
        .max(0.5 * crate::contact::FRAME_THICKNESS_M);
    let top = params.suspension_point.z + params.cable_length - half;
    if top <= lowest {
        return Err(c.fail(
            "load.cable_length",
            format!(
                "the cable ({} m, from the hook at z = {} m in the body) is too short for the \
                 load to hang free: its top would be {top:.3} m below the CoM, not below the \
                 landing gear's {lowest:.3} m (vehicle file or [vehicle_overrides])",
                params.cable_length, params.suspension_point.z
            ),
        ));
    }
    Ok((terrain, load))
}

/// Most `[[obstacles]]` of a scenario (each is a collider and a surface to search per step).
pub(crate) const MAX_OBSTACLES: usize = 256;

/// The UAV's touching points in the world, with their radii: the gear's parts (a skid by its
/// two ends) and the frame box's eight corners.
fn uav_points(
    p: &Params,
    rotation: &nalgebra::Matrix3<f64>,
    position: &Vector3<f64>,
) -> Vec<(&'static str, Vector3<f64>, f64)> {
    let mut out: Vec<_> = p
        .shapes
        .gear
        .world_points(rotation, position)
        .into_iter()
        .map(|(at, r)| ("landing gear", at, r))
        .collect();
    let h = crate::contact::frame_half_extents(p.arm_length, p.aero.rotor_radius);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let corner = Vector3::new(sx * h.x, sy * h.y, sz * h.z);
                out.push(("frame", position + rotation * corner, 0.0));
            }
        }
    }
    out
}

fn sensor_settings(c: &Checker, se: &SensorSpec) -> Result<SensorSettings, ConfigError> {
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
    for (name, ch) in [("imu", se.imu), ("flow", se.flow), ("swing", se.swing)] {
        c.within(
            &format!("sensors.{name}.rate_hz"),
            ch.rate_hz,
            0.0,
            1e9,
            "Hz",
        )?;
        c.within(
            &format!("sensors.{name}.delay_s"),
            ch.delay_s,
            0.0,
            1e5,
            "s",
        )?;
    }
    c.bounded_all(
        "sensors.attitude_bias_deg",
        &se.attitude_bias_deg,
        1e6,
        "deg",
    )?;
    c.bounded_all("sensors.rate_bias_deg_s", &se.rate_bias_deg_s, 1e6, "deg/s")?;
    let channel = |s: super::schema::ChannelSpec| SensorChannel {
        rate_hz: s.rate_hz,
        delay_s: s.delay_s,
    };
    let rad = f64::to_radians;
    Ok(SensorSettings {
        imu: channel(se.imu),
        flow: channel(se.flow),
        swing: channel(se.swing),
        attitude_noise: rad(se.attitude_noise_deg),
        attitude_bias: Vector3::from(se.attitude_bias_deg).map(rad),
        rate_noise: rad(se.rate_noise_deg_s),
        rate_bias: Vector3::from(se.rate_bias_deg_s).map(rad),
        velocity_noise: se.velocity_noise,
        swing_noise: rad(se.swing_noise_deg),
        swing_rate_noise: rad(se.swing_rate_noise_deg_s),
        seed: se.seed,
    })
}

fn initial_state(c: &Checker, s: &InitialSpec) -> Result<State, ConfigError> {
    c.finite_all("initial.position", &s.position)?;
    c.finite_all("initial.velocity", &s.velocity)?;
    c.finite_all("initial.attitude_rates_deg_s", &s.attitude_rates_deg_s)?;
    c.finite_all("initial.swing_rates_deg_s", &s.swing_rates_deg_s)?;
    c.finite_all("initial.attitude_deg", &s.attitude_deg)?;
    c.bounded_all("initial.position", &s.position, 1e5, "m")?;
    c.bounded_all("initial.velocity", &s.velocity, 1e3, "m/s")?;
    c.bounded_all(
        "initial.attitude_rates_deg_s",
        &s.attitude_rates_deg_s,
        1e5,
        "deg/s",
    )?;
    c.bounded_all(
        "initial.swing_rates_deg_s",
        &s.swing_rates_deg_s,
        1e5,
        "deg/s",
    )?;
    c.within(
        "initial.attitude_deg[2]",
        s.attitude_deg[2],
        -1e5,
        1e5,
        "deg",
    )?;
    let why =
        "the model's ZYX Euler and swing coordinates are singular at ±90° (docs/conventions.md 1.1)";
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
) -> Result<Vec<OpenLoopSegment>, ConfigError> {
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
            c.bounded_all(&f("rotor_thrusts"), &th, 1e6, "N")?;
            OpenLoopInput::RotorThrusts(th)
        } else {
            let torque = s.body_torque.unwrap_or([0.0; 3]);
            c.finite_all(&f("body_torque"), &torque)?;
            c.bounded_all(&f("body_torque"), &torque, 1e6, "N·m")?;
            let collective_up = match (s.collective_thrust, s.trim) {
                (Some(v), _) => Some(c.within(&f("collective_thrust"), v, -1e6, 1e6, "N")?),
                (None, true) => None,
                (None, false) => {
                    return Err(c.fail(f("collective_thrust"), "missing: give rotor_thrusts, collective_thrust (with body_torque), or trim = true"));
                }
            };
            OpenLoopInput::Wrench {
                collective_up,
                body_torque: Vector3::from(torque),
                trim: s.trim,
            }
        };
        segments.push(OpenLoopSegment { t_end, input });
    }
    if t_prev < duration - 1e-12 {
        return Err(c.fail(
            "inputs",
            format!("the input schedule ends at {t_prev} s, before the scenario's duration {duration} s"),
        ));
    }
    Ok(segments)
}

fn closed_loop(
    c: &Checker,
    s: &ControllerSpec,
    refs: &[ReferenceSpec],
    trajectory: Option<&TrajectorySpec>,
    dir: &Path,
    params: &Params,
    max_series_rows: u64,
) -> Result<ClosedLoop, ConfigError> {
    use uosl_controllers::cascade::{
        CableTorque, DesiredRates, Kappa, OuterCTerm, SwingLoopC, TensionEstimate, ThrustFrom,
        VelocityGain,
    };
    c.positive("controller.rate_hz", s.rate_hz)?;
    c.within("controller.rate_hz", s.rate_hz, 0.0, 1e7, "Hz")?;
    let switch = match (s.switch_to, s.switch_at) {
        (Some(to), Some(t)) => Some(ControllerSwitch {
            at: c.positive("controller.switch_at", t)?,
            to,
        }),
        (None, None) => None,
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
    };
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
    c.within("controller.max_collective", f_up, 0.0, 1e6, "N")?;
    c.within("controller.swing_rate_filter_s", tau, 0.0, 1e5, "s")?;
    c.within("controller.attitude_rate_filter_s", tau_eta, 0.0, 1e5, "s")?;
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
                    "differentiate σ_d or η_d, not both: the chain amplifies steps and diverged in SIM (docs/controller.md P8)",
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
        cable_torque: match s.cable_torque {
            CorrectionSpec::Corrected => CableTorque::Corrected,
            CorrectionSpec::Paper => CableTorque::Paper,
        },
        swing_loop_c: match s.swing_loop_c {
            CorrectionSpec::Corrected => SwingLoopC::Corrected,
            CorrectionSpec::Paper => SwingLoopC::Paper,
        },
        outer_c_term: match s.outer_c_term {
            CTermSpec::Dropped => OuterCTerm::Dropped,
            CTermSpec::Paper => OuterCTerm::Paper,
        },
        mixer: match s.mixer {
            FormSpec::Exact => uosl_controllers::MixerInverse::Exact,
            FormSpec::Paper => uosl_controllers::MixerInverse::Paper,
        },
    };
    let gains = gain_tables(c, s)?;
    let model = believed_model(c, &s.model)?;
    let mut segments = Vec::with_capacity(refs.len().max(1));
    let mut t_prev = f64::NEG_INFINITY;
    for (i, r) in refs.iter().enumerate() {
        let f = |name: &str| format!("reference[{i}].{name}");
        let t0 = c.finite(&f("t_start"), r.t_start)?;
        c.after(&f("t_start"), t0, t_prev, "start")?;
        t_prev = t0;
        c.finite_all(&f("load_velocity"), &r.load_velocity)?;
        c.bounded_all(&f("load_velocity"), &r.load_velocity, 1e3, "m/s")?;
        c.finite(&f("yaw_deg"), r.yaw_deg)?;
        c.within(&f("yaw_deg"), r.yaw_deg, -1e5, 1e5, "deg")?;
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
        c.within(&f("ramp_s"), ramp, 0.0, 1e6, "s")?;
        let mut attitude = Vector3::from(r.attitude_deg).map(f64::to_radians);
        attitude.z = r.yaw_deg.to_radians();
        if let Some(p) = r.load_position {
            c.finite_all(&f("load_position"), &p)?;
            c.bounded_all(&f("load_position"), &p, 1e5, "m")?;
            if r.load_velocity != [0.0; 3] {
                return Err(c.fail(
                    f("load_velocity"),
                    "a segment holding a load_position moves there along its ramp: give no load_velocity",
                ));
            }
        }
        if trajectory.is_some() && (r.load_position.is_some() || r.load_velocity != [0.0; 3]) {
            return Err(c.fail(
                f("load_position"),
                "with a [trajectory], the reference segments give yaw and attitude only",
            ));
        }
        if i > 0 && r.load_position.is_some() != refs[0].load_position.is_some() {
            return Err(c.fail(
                f("load_position"),
                "give a load_position in every reference segment or in none",
            ));
        }
        segments.push(ReferenceSegment {
            t_start: t0,
            ramp,
            reference: uosl_controllers::Reference {
                load_position: r.load_position.map(Vector3::from),
                load_velocity: Vector3::from(r.load_velocity),
                yaw: r.yaw_deg.to_radians(),
                attitude,
                collective: -up,
                ..Default::default()
            },
        });
    }
    if segments.is_empty() {
        segments.push(ReferenceSegment {
            reference: uosl_controllers::Reference {
                collective: -params.total_mass() * params.gravity,
                ..Default::default()
            },
            ..Default::default()
        });
    }
    let trajectory = match trajectory {
        Some(t) => {
            let path = load_path(c, t, dir, max_series_rows)?;
            // Solvable (the minimum-snap system meets every waypoint), checked once here so a
            // bad path is the file's error, not the run's.
            crate::drive::LoadTrajectory::new(&path).map_err(|e| c.fail("trajectory", e))?;
            Some(path)
        }
        None => None,
    };
    Ok(ClosedLoop {
        controller: s.kind,
        switch,
        rate_hz: s.rate_hz,
        options,
        reference: segments,
        trajectory,
        gains,
        model,
        ground_phase: None,
    })
}

/// `[ground_phase]`, checked (docs/contact.md 5): speeds, lengths and times positive and
/// bounded.
fn ground_phase(c: &Checker, g: &GroundPhaseSettings) -> Result<GroundPhaseSettings, ConfigError> {
    let f = |name: &str| format!("ground_phase.{name}");
    for (name, v, hi, unit) in [
        ("climb_speed_m_s", g.climb_speed_m_s, 10.0, "m/s"),
        ("handover_speed_m_s", g.handover_speed_m_s, 10.0, "m/s"),
        ("slow_down_m", g.slow_down_m, 100.0, "m"),
        ("taut_tolerance_m", g.taut_tolerance_m, 1.0, "m"),
        ("slack_distance_m", g.slack_distance_m, 10.0, "m"),
        ("hold_gain", g.hold_gain, 100.0, "1/s"),
        ("descent_speed_m_s", g.descent_speed_m_s, 10.0, "m/s"),
    ] {
        c.positive(&f(name), v)?;
        c.within(&f(name), v, 0.0, hi, unit)?;
    }
    for (name, v) in [
        ("min_carry_s", g.min_carry_s),
        ("land_after_s", g.land_after_s),
    ] {
        c.within(&f(name), v, 0.0, 1e6, "s")?;
    }
    if g.handover_speed_m_s > g.climb_speed_m_s {
        return Err(c.fail(
            f("handover_speed_m_s"),
            format!(
                "{} m/s is faster than climb_speed_m_s = {} m/s: the climb slows to it",
                g.handover_speed_m_s, g.climb_speed_m_s
            ),
        ));
    }
    if let Some(at) = &g.land_at {
        c.bounded_all(&f("land_at"), at, 1e5, "m")?;
    }
    Ok(*g)
}

/// A gain value: a number or an array of numbers.
pub(crate) fn gain_value(
    c: &Checker,
    field: &str,
    v: &toml::Value,
) -> Result<Vec<f64>, ConfigError> {
    let num = |x: &toml::Value| match x {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match v {
        toml::Value::Array(a) => a
            .iter()
            .map(|x| {
                num(x).ok_or_else(|| c.fail(field, "a gain is a number or an array of numbers"))
            })
            .collect(),
        x => num(x)
            .map(|f| vec![f])
            .ok_or_else(|| c.fail(field, "a gain is a number or an array of numbers")),
    }
}

/// `[controller.gains]`: flat keys are gains of the controller in use (`kind`); a sub-table
/// named after a controller (`[controller.gains.geometric]`) holds that controller's gains, for
/// `compare`, a switch or `--controller`. Each gain is checked against its controller's table.
fn gain_tables(
    c: &Checker,
    s: &ControllerSpec,
) -> Result<Vec<(ControllerKind, NamedGains)>, ConfigError> {
    let mut out: Vec<(ControllerKind, NamedGains)> = Vec::new();
    let mut add = |kind: ControllerKind, field: String, name: &str, v: &toml::Value| {
        let value = gain_value(c, &field, v)?;
        kind.check_gain(name, &value)
            .map_err(|e| c.fail(&field, e))?;
        let i = match out.iter().position(|(k, _)| *k == kind) {
            Some(i) => i,
            None => {
                out.push((kind, Vec::new()));
                out.len() - 1
            }
        };
        out[i].1.push((name.to_string(), value));
        Ok::<(), ConfigError>(())
    };
    let has_flat = s.gains.values().any(|v| !v.is_table());
    for (key, v) in &s.gains {
        match (v, ControllerKind::from_name(key)) {
            (toml::Value::Table(t), Some(kind)) => {
                if kind == s.kind && has_flat {
                    return Err(c.fail(
                        format!("controller.gains.{key}"),
                        format!("`{key}` is the controller in use: give its gains either directly in [controller.gains] or in [controller.gains.{key}], not both"),
                    ));
                }
                for (name, g) in t {
                    add(kind, format!("controller.gains.{key}.{name}"), name, g)?;
                }
            }
            (toml::Value::Table(_), None) => {
                return Err(c.fail(
                    format!("controller.gains.{key}"),
                    format!(
                        "no controller `{key}`: a sub-table of [controller.gains] is named after one of {}",
                        ControllerKind::names()
                    ),
                ))
            }
            (g, _) => add(s.kind, format!("controller.gains.{key}"), key, g)?,
        }
    }
    Ok(out)
}

/// `[controller.model]`, each field in the vehicle file's physical range.
fn believed_model(c: &Checker, m: &ControllerModelSpec) -> Result<BelievedModel, ConfigError> {
    use super::vehicle::{CABLE_RANGE, LOAD_MASS_RANGE, MASS_RANGE};
    let scalar = |field: &str, v: Option<f64>, lo: f64, hi: f64, unit: &str| {
        v.map(|x| {
            c.positive(field, x)?;
            c.within(field, x, lo, hi, unit)
        })
        .transpose()
    };
    let uav_inertia = match m.uav_inertia {
        Some(i) => {
            for (k, x) in i.iter().enumerate() {
                let f = format!("controller.model.uav_inertia[{k}]");
                c.positive(&f, *x)?;
                c.within(&f, *x, 1e-9, 1e4, "kg·m²")?;
            }
            Some(Vector3::from(i))
        }
        None => None,
    };
    let suspension_point = match m.suspension_point {
        Some(l) => {
            c.finite_all("controller.model.suspension_point", &l)?;
            c.bounded_all("controller.model.suspension_point", &l, 100.0, "m")?;
            Some(Vector3::from(l))
        }
        None => None,
    };
    Ok(BelievedModel {
        uav_mass: scalar(
            "controller.model.uav_mass",
            m.uav_mass,
            MASS_RANGE.0,
            MASS_RANGE.1,
            "kg",
        )?,
        uav_inertia,
        load_mass: scalar(
            "controller.model.load_mass",
            m.load_mass,
            LOAD_MASS_RANGE.0,
            LOAD_MASS_RANGE.1,
            "kg",
        )?,
        cable_length: scalar(
            "controller.model.cable_length",
            m.cable_length,
            CABLE_RANGE.0,
            CABLE_RANGE.1,
            "m",
        )?,
        suspension_point,
        arm_length: scalar("controller.model.arm_length", m.arm_length, 1e-3, 1e2, "m")?,
        torque_ratio: scalar(
            "controller.model.torque_ratio",
            m.torque_ratio,
            1e-6,
            10.0,
            "m",
        )?,
    })
}

/// Most waypoints of a `[trajectory]` (its minimum-snap system has 8 unknowns per leg; longer
/// paths belong in a CSV file).
pub const MAX_WAYPOINTS: usize = 100;

/// `[trajectory]`: waypoints with times, or a CSV file of `t, x, y, z` (and optionally
/// `vx, vy, vz` and `ax, ay, az`).
fn load_path(
    c: &Checker,
    t: &TrajectorySpec,
    dir: &Path,
    max_rows: u64,
) -> Result<LoadPathSettings, ConfigError> {
    match (&t.file, &t.waypoints, &t.times) {
        (Some(f), None, None) => {
            let rows = series(
                c,
                "trajectory.file",
                &dir.join(f),
                &SeriesColumns {
                    required: &["x", "y", "z"],
                    optional: &[&["vx", "vy", "vz"], &["ax", "ay", "az"]],
                },
                false,
                max_rows,
            )?;
            let v3 = |v: &[f64]| (!v.is_empty()).then(|| Vector3::new(v[0], v[1], v[2]));
            Ok(LoadPathSettings::Table(
                rows.iter()
                    .map(|r| PathRow {
                        t: r.t,
                        position: Vector3::new(r.values[0], r.values[1], r.values[2]),
                        velocity: v3(&r.groups[0]),
                        acceleration: v3(&r.groups[1]),
                    })
                    .collect(),
            ))
        }
        (None, Some(points), Some(times)) => {
            if points.len() < 2 || points.len() > MAX_WAYPOINTS {
                return Err(c.fail(
                    "trajectory.waypoints",
                    format!(
                        "{} waypoints: give 2 to {MAX_WAYPOINTS} (longer paths: a CSV file)",
                        points.len()
                    ),
                ));
            }
            if times.len() != points.len() {
                return Err(c.fail(
                    "trajectory.times",
                    format!(
                        "{} times for {} waypoints: give one time per waypoint",
                        times.len(),
                        points.len()
                    ),
                ));
            }
            for (i, p) in points.iter().enumerate() {
                let f = format!("trajectory.waypoints[{i}]");
                c.finite_all(&f, p)?;
                c.bounded_all(&f, p, 1e5, "m")?;
            }
            let mut prev = f64::NEG_INFINITY;
            for (i, &x) in times.iter().enumerate() {
                let f = format!("trajectory.times[{i}]");
                c.finite(&f, x)?;
                c.within(&f, x, 0.0, 1e5, "s")?;
                if x < prev + 1e-3 {
                    return Err(c.fail(
                        f,
                        format!("{x} s is not at least 1 ms after the previous time {prev} s"),
                    ));
                }
                prev = x;
            }
            Ok(LoadPathSettings::Waypoints {
                points: points.iter().map(|p| Vector3::from(*p)).collect(),
                times: times.clone(),
                kind: match t.kind {
                    PathKindSpec::MinSnap => PathKind::MinSnap,
                    PathKindSpec::Stops => PathKind::Stops,
                },
            })
        }
        _ => Err(c.fail(
            "trajectory",
            "give either `file` (a CSV of t, x, y, z) or `waypoints` with `times`",
        )),
    }
}

/// The rapier plant's segments for the vehicle's cable (docs/model_form.md 3): a cable with
/// mass has 1 to `MAX_CABLE_SEGMENTS`, a massless one none.
fn check_model_form(
    c: &Checker,
    params: &Params,
    rapier: &crate::plant::RapierOptions,
) -> Result<(), ConfigError> {
    use crate::plant::rapier::MAX_CABLE_SEGMENTS;
    let field = "plant.rapier.cable_segments";
    match rapier.cable_segments {
        Some(0) => Err(c.fail(
            field,
            "must be at least 1 (a cable with mass is one or more segments)",
        )),
        Some(n) if n > MAX_CABLE_SEGMENTS => Err(c.fail(
            field,
            format!(
                "{n} is more than {MAX_CABLE_SEGMENTS}: each segment is a body costing about 1.3 µs \
                 a step, and at 16 the discretisation error is already below rapier's own \
                 (docs/model_form.md 3)"
            ),
        )),
        Some(_) if params.form.cable.mass_per_length == 0.0 => Err(c.fail(
            field,
            "the cable is massless (no [load.cable] mass_per_length): it has no segments",
        )),
        _ => Ok(()),
    }
}

/// What a team checks of the file as written, before defaults fill it in.
struct TeamFacts {
    initial: bool,
    rapier_cable: bool,
    vehicle_overrides: bool,
}

impl TeamFacts {
    fn of(table: &toml::Table) -> Self {
        let rapier_cable = table
            .get("plant")
            .and_then(|p| p.get("rapier"))
            .and_then(|r| r.get("cable"))
            .is_some();
        Self {
            initial: table.contains_key("initial"),
            rapier_cable,
            vehicle_overrides: table.contains_key("vehicle_overrides"),
        }
    }
}

/// `[team]` and `[[vehicles]]`, with what a team cannot have yet named (docs/team.md 8).
#[allow(clippy::too_many_arguments)] // one check, every fact it reads
fn team(
    c: &Checker,
    file: &Path,
    spec: &ScenarioFile,
    written: &TeamFacts,
    params: &Params,
    drive: &Drive,
    pushes: &[Push],
    sensors: &SensorSettings,
) -> Result<Option<super::team::TeamSettings>, ConfigError> {
    let t = match (&spec.team, spec.vehicles.is_empty()) {
        (None, true) => return Ok(None),
        (None, false) => {
            return Err(c.fail(
                "vehicles",
                "[[vehicles]] carry a shared load: give it in a [team] table (load_mass, load_position, controller)",
            ))
        }
        (Some(_), true) => {
            return Err(c.fail("team", "a [team] needs its [[vehicles]] (1 to 8)"))
        }
        (Some(t), false) => t,
    };
    let unsupported = |field: &str, what: &str| {
        Err(c.fail(
            field,
            format!("{what} is not modelled for a team yet (docs/team.md 8)"),
        ))
    };
    if written.initial {
        return Err(c.fail(
            "initial",
            "a team starts at its hover: the load at [team] load_position, each cable along its vehicle's tilt_deg and bearing_deg",
        ));
    }
    if written.vehicle_overrides {
        return Err(c.fail(
            "vehicle_overrides",
            "a team's vehicles are set in their [[vehicles]] entries (vehicle, suspension_point, cable_length)",
        ));
    }
    if written.rapier_cable && spec.plant.rapier.cable != crate::plant::CableKind::Rope {
        return Err(c.fail(
            "plant.rapier.cable",
            "a team's cables are ropes in rapier: one load body cannot be the rod of several spherical joints (docs/team.md 3.2)",
        ));
    }
    if spec.plant.roll_bench {
        return unsupported("plant.roll_bench", "the roll bench");
    }
    if spec.plant.load_attached_at > 0.0 {
        return unsupported("plant.load_attached_at", "a load hung later");
    }
    if spec.plant.analytic.cable != crate::plant::AnalyticCable::Rigid {
        return unsupported(
            "plant.analytic.cable",
            "a cable that goes slack in the analytic plant",
        );
    }
    if !sensors.is_perfect() {
        return unsupported("sensors", "sensor noise, rates and delays");
    }
    if downwash_on(spec) {
        return unsupported("disturbances.downwash", "the rotors' downwash on the load");
    }
    if spec.ground.is_some() || !spec.obstacles.is_empty() || spec.ground_phase.is_some() {
        return unsupported("ground", "the ground, obstacles and contact");
    }
    if !spec.disturbances.force_file.is_empty() {
        return unsupported("disturbances.force_file", "a recorded force");
    }
    if let Some(i) = pushes.iter().position(|p| p.target != PushTarget::Load) {
        return Err(c.fail(
            format!("pushes[{i}].body"),
            "a team's pushes act on the shared load (body = \"load\")",
        ));
    }
    let kind = match drive {
        Drive::OpenLoop(_) => {
            return Err(c.fail(
                "controller",
                "a team flies under a [controller] (open-loop [[inputs]] are for one vehicle)",
            ))
        }
        Drive::ClosedLoop(cl) => {
            if cl.switch.is_some() {
                return unsupported("controller.switch_to", "a controller switch");
            }
            if !cl.model.is_truth() {
                return unsupported("controller.model", "a believed model");
            }
            cl.controller
        }
    };
    let load = |path: &Path, field: &str| {
        super::vehicle::load_vehicle(path).map_err(|e| match e {
            ConfigError::Read { .. } => c.fail(field, e.to_string()),
            other => other,
        })
    };
    super::team::team_settings(c, file, t, &spec.vehicles, params, Some(kind), &load).map(Some)
}
