//! `uosl._uosl`: the simulator for Python. Scenarios are loaded and validated by the same
//! `uosl::config` as the CLI, and runs come from the same composition root
//! (`uosl::assemble`): Python gets no second wiring. The pure-Python package `uosl` wraps this
//! module (python/uosl/__init__.py).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use uosl::assemble::EpisodeOptions;
use uosl::assemble::{self, AssembleError, PlantUse, RunOptions};
use uosl::config::{ConfigError as RustConfigError, Scenario};
use uosl::drive::{ActionKind, AgentDriver, ControllerKind};
use uosl::episode::{
    observation_bounds, Episode, EpisodeBatch, InitialSpread, RewardWeights, ACTION_DIM,
    OBSERVATION_DIM, OBSERVATION_NAMES,
};
use uosl::plant::PlantKind;
use uosl::record::columns::for_run;
use uosl::record::rrd::{RrdFile, RrdRecorder};
use uosl::sim::Run;
use uosl_controllers::{Command, Controller, Estimate, Reference};

create_exception!(
    _uosl,
    ConfigError,
    PyValueError,
    "A scenario, vehicle, sweep or data file that cannot be used; the message names the file, the field and the reason."
);
create_exception!(
    _uosl,
    SimulationError,
    PyRuntimeError,
    "A run that stopped early: the plant diverged or left the model's domain (the message gives the time)."
);

fn config_error(e: RustConfigError) -> PyErr {
    ConfigError::new_err(e.to_string())
}

fn assemble_error(e: AssembleError) -> PyErr {
    match e {
        AssembleError::Config(c) => config_error(c),
        AssembleError::Options(o) => ConfigError::new_err(o),
    }
}

fn plant_kind(plant: Option<&str>, sc: &Scenario) -> PyResult<PlantKind> {
    match plant {
        None => Ok(sc.plant.kind),
        Some(p) => p
            .parse::<PlantKind>()
            .map_err(|e| ConfigError::new_err(format!("plant: {e}"))),
    }
}

fn controller_kind(name: Option<&str>) -> PyResult<Option<ControllerKind>> {
    name.map(|n| {
        n.parse::<ControllerKind>()
            .map_err(|e| ConfigError::new_err(format!("controller: {e}")))
    })
    .transpose()
}

/// A loaded and validated scenario (`uosl.load_scenario`).
#[pyclass(name = "Scenario", module = "uosl", frozen)]
struct PyScenario {
    inner: Scenario,
    sets: Vec<(String, String)>,
}

#[pymethods]
impl PyScenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The file it was read from.
    #[getter]
    fn file(&self) -> PathBuf {
        self.inner.file.clone()
    }

    /// Simulated time [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// Plant step [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// The plant it runs on unless told otherwise (`"rapier"` or `"analytic"`).
    #[getter]
    fn plant(&self) -> &'static str {
        self.inner.plant.kind.name()
    }

    /// The `--set`-style edits it was loaded with, as `(key, toml_text)` pairs.
    #[getter]
    fn sets(&self) -> Vec<(String, String)> {
        self.sets.clone()
    }

    /// Its controller's rate [Hz] (`None` for an open-loop scenario).
    #[getter]
    fn rate_hz(&self) -> Option<f64> {
        self.inner.closed_loop().map(|c| c.rate_hz)
    }

    /// Its seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The vehicle it flies (after `[vehicle_overrides]`), SI units: `gravity`, `uav_mass`,
    /// `uav_inertia`, `arm_length`, `torque_ratio`, `max_rotor_thrust`, `load_mass`,
    /// `cable_length`, `suspension_point`, and `hover_rotor_thrust` = (m_q + m_p) g / 4.
    /// A team's: its first vehicle's (`vehicles` has them all).
    #[getter]
    fn vehicle<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        vehicle_dict(py, &self.inner.params)
    }

    /// Every vehicle it flies, as `vehicle` gives one: one for a one-vehicle scenario, a
    /// team's in `[[vehicles]]` order (each `load_mass` its share at the hover).
    #[getter]
    fn vehicles<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        match &self.inner.team {
            Some(team) => team
                .params
                .vehicles
                .iter()
                .map(|p| vehicle_dict(py, p))
                .collect(),
            None => Ok(vec![vehicle_dict(py, &self.inner.params)?]),
        }
    }

    /// The surfaces, NED [m]: `ground`, the height (z) of the `[ground]` a body can touch, or of
    /// the ground under the rotors' ground effect, or `None`; `obstacles`, each box's `center`
    /// and edge lengths `size`.
    #[getter]
    fn terrain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.inner.terrain;
        let d = PyDict::new(py);
        let ground = t
            .ground
            .map(|(h, _)| h)
            .or(self.inner.disturbances.ground.map(|g| g.height));
        d.set_item("ground", ground)?;
        let obstacles = PyList::empty(py);
        for o in &t.obstacles {
            let b = PyDict::new(py);
            b.set_item("center", o.center.to_vec())?;
            b.set_item("size", o.size.to_vec())?;
            obstacles.append(b)?;
        }
        d.set_item("obstacles", obstacles)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, file={:?}, duration={} s, dt={} s)",
            self.inner.name,
            self.inner.file.display().to_string(),
            self.inner.duration,
            self.inner.dt()
        )
    }
}

/// A vehicle's parameters as a dict (SI units; see `Scenario.vehicle`).
fn vehicle_dict<'py>(py: Python<'py>, p: &uosl::model::Params) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gravity", p.gravity)?;
    d.set_item("uav_mass", p.uav_mass)?;
    d.set_item("uav_inertia", p.uav_inertia.as_slice().to_vec())?;
    d.set_item("arm_length", p.arm_length)?;
    d.set_item("torque_ratio", p.torque_ratio)?;
    d.set_item("max_rotor_thrust", p.max_rotor_thrust)?;
    d.set_item("load_mass", p.load_mass)?;
    d.set_item("cable_length", p.cable_length)?;
    d.set_item("suspension_point", p.suspension_point.as_slice().to_vec())?;
    d.set_item(
        "hover_rotor_thrust",
        (p.uav_mass + p.load_mass) * p.gravity / 4.0,
    )?;
    Ok(d)
}

/// Checks that `path` may be an output directory (`uosl simulate --out`'s rules: absent, empty,
/// or one uosl wrote), before a long run; a `ConfigError` naming it and the reason if not.
#[pyfunction]
fn check_output_dir(path: PathBuf) -> PyResult<()> {
    uosl::record::output::OutputDir::check(&path)
        .map_err(|e| ConfigError::new_err(format!("out: {e:#}")))
}

/// Loads and validates a scenario file, with `--set`-style edits `(key, toml_text)` applied
/// first; a bad file is a `ConfigError` naming the file, the field and the reason.
#[pyfunction]
#[pyo3(signature = (path, sets=Vec::new()))]
fn load_scenario(path: PathBuf, sets: Vec<(String, String)>) -> PyResult<PyScenario> {
    Scenario::load_with(&path, &sets)
        .map(|inner| PyScenario { inner, sets })
        .map_err(config_error)
}

/// A built-in controller's scenario: a scenario file, or a vehicle file as the vehicle
/// hovering under the default `[controller]` (`Scenario::load_scenario_or_vehicle`).
#[pyfunction]
#[pyo3(signature = (path, sets=Vec::new()))]
fn controller_scenario(path: PathBuf, sets: Vec<(String, String)>) -> PyResult<PyScenario> {
    Scenario::load_scenario_or_vehicle(&path, &sets)
        .map(|inner| PyScenario { inner, sets })
        .map_err(config_error)
}

/// Sets `key` of `d` to a float64 array of `v`.
fn set_array(d: &Bound<'_, PyDict>, key: &str, v: &[f64]) -> PyResult<()> {
    d.set_item(key, PyArray1::from_slice(d.py(), v))
}

/// The estimate as Python sees it: a dict of float64 arrays.
fn estimate_dict<'py>(py: Python<'py>, e: &Estimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    set_array(&d, "uav_velocity", e.uav_velocity.as_slice())?;
    set_array(&d, "uav_position", e.uav_position.as_slice())?;
    set_array(&d, "attitude", e.attitude.as_slice())?;
    set_array(&d, "attitude_rates", e.attitude_rates.as_slice())?;
    set_array(&d, "swing_angles", e.swing_angles.as_slice())?;
    set_array(&d, "swing_rates", e.swing_rates.as_slice())?;
    d.set_item("cable_distance", e.cable_distance)?;
    Ok(d)
}

/// The reference as Python sees it: a dict of float64 arrays and numbers.
fn reference_dict<'py>(py: Python<'py>, r: &Reference) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    set_array(&d, "load_velocity", r.load_velocity.as_slice())?;
    set_array(&d, "load_acceleration", r.load_acceleration.as_slice())?;
    d.set_item(
        "load_position",
        r.load_position
            .map(|p| PyArray1::from_slice(py, p.as_slice())),
    )?;
    d.set_item("yaw", r.yaw)?;
    set_array(&d, "attitude", r.attitude.as_slice())?;
    d.set_item("collective", r.collective)?;
    Ok(d)
}

/// A controller written in Python, called at the scenario's controller rate inside the Rust
/// loop: `callable(estimate, reference, t) -> rotor_thrusts` (4 numbers [N]). An exception it
/// raises stops the run and is re-raised by `simulate`.
struct PythonController {
    callable: Py<PyAny>,
    error: Arc<Mutex<Option<PyErr>>>,
    ticks: u64,
}

impl Controller for PythonController {
    fn name(&self) -> &'static str {
        "python"
    }

    fn update(&mut self, e: &Estimate, r: &Reference, dt: f64) -> Command {
        let t = self.ticks as f64 * dt;
        self.ticks += 1;
        let result: PyResult<[f64; 4]> = Python::attach(|py| {
            let out = self
                .callable
                .call1(py, (estimate_dict(py, e)?, reference_dict(py, r)?, t))?;
            out.extract::<[f64; 4]>(py)
        });
        match result {
            Ok(thrusts) => Command {
                rotor_thrusts: thrusts,
                ..Default::default()
            },
            Err(err) => {
                // A non-finite command stops the plant at once; simulate raises the error.
                *self.error.lock().expect("not poisoned") = Some(err);
                Command {
                    rotor_thrusts: [f64::NAN; 4],
                    ..Default::default()
                }
            }
        }
    }
}

/// Runs a scenario to its end; returns `(columns, metrics_json)`: every recorded column (the
/// names of `trajectory.csv`, `t` first) as a float64 array (NaN where undefined), and the
/// run's metrics as JSON. With `out`, also writes the CLI's `trajectory.csv` and
/// `metrics.json` there.
#[pyfunction]
#[pyo3(signature = (scenario, plant=None, controller=None, out=None, python_controller=None))]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    plant: Option<&str>,
    controller: Option<&str>,
    out: Option<PathBuf>,
    python_controller: Option<Py<PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let sc = &scenario.inner;
    if sc.team.is_some() {
        if controller.is_some() || python_controller.is_some() {
            return Err(PyValueError::new_err(
                "controller: a team flies the law of its [team] table (and each vehicle's own in a decentralised team); step it with uosl.Simulator to fly your own",
            ));
        }
        let o = RunOptions {
            plant: plant_kind(plant, sc)?,
            ..RunOptions::of(sc)
        };
        return simulate_team(py, sc, &o, out);
    }
    let o = RunOptions {
        plant: plant_kind(plant, sc)?,
        controller: controller_kind(controller)?,
        ..RunOptions::of(sc)
    };
    if let Some(callable) = python_controller {
        if out.is_some() {
            return Err(PyValueError::new_err(
                "out: a run with a Python controller is returned, not written (write its trajectory yourself)",
            ));
        }
        let error = Arc::new(Mutex::new(None));
        let c = PythonController {
            callable,
            error: error.clone(),
            ticks: 0,
        };
        let mut run = assemble::run_with_controller(sc, &o, Box::new(c)).map_err(assemble_error)?;
        let result = uosl::experiment::run_in_memory(sc, o.plant, &mut run, "python");
        if let Some(e) = error.lock().expect("not poisoned").take() {
            return Err(e);
        }
        let (t, m) = result.map_err(|e| SimulationError::new_err(e.to_string()))?;
        return columns_and_metrics(py, sc, o.plant, &t.samples, &m);
    }
    let (samples, metrics) = match out {
        Some(dest) => {
            // The CLI's whole-directory output: refused where the CLI refuses (a directory
            // uosl did not write, a symbolic link, one another process is writing), written
            // under a temporary name with its manifest, renamed into place when complete.
            let out = uosl::record::output::OutputDir::create(&dest)
                .map_err(|e| ConfigError::new_err(format!("out: {e:#}")))?;
            let r = uosl::experiment::run_to_dir(sc, &o, out.path(), &mut |_, _| {})
                .map_err(|e| SimulationError::new_err(format!("{e:#}")))?;
            out.finish("simulate", &sc.file)
                .map_err(|e| SimulationError::new_err(format!("{e:#}")))?;
            (r.trajectory.samples, r.metrics)
        }
        None => {
            let mut run = assemble::run(sc, &o).map_err(assemble_error)?;
            let label = assemble::label(sc, o.controller);
            let (t, m) = uosl::experiment::run_in_memory(sc, o.plant, &mut run, &label)
                .map_err(|e| SimulationError::new_err(e.to_string()))?;
            (t.samples, m)
        }
    };
    columns_and_metrics(py, sc, o.plant, &samples, &metrics)
}

/// [`simulate`] of a team: its columns (the team CSV's, `t` first) and metrics.
fn simulate_team<'py>(
    py: Python<'py>,
    sc: &Scenario,
    o: &RunOptions,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let sim_err = |e: anyhow::Error| SimulationError::new_err(format!("{e:#}"));
    let (samples, metrics) = match out {
        Some(dest) => {
            let out = uosl::record::output::OutputDir::create(&dest)
                .map_err(|e| ConfigError::new_err(format!("out: {e:#}")))?;
            let r = uosl::experiment::run_team_to_dir(sc, o, out.path(), None, &mut |_, _| {})
                .map_err(sim_err)?;
            out.finish("simulate", &sc.file).map_err(sim_err)?;
            (r.samples, r.metrics)
        }
        None => {
            let mut run = assemble::team_run(sc, o).map_err(assemble_error)?;
            let label = run.driver.label();
            let mut samples = Vec::new();
            run.run(
                &mut |s| {
                    samples.push(s);
                    Ok(())
                },
                &mut |_, _| {},
            )
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
            let m = uosl::experiment::team_metrics_of(sc, o.plant, &label, &samples);
            (samples, m)
        }
    };
    let n = samples.first().map_or(0, |s| s.states.len());
    let rows: Vec<Vec<f64>> = samples.iter().map(uosl::record::team_row).collect();
    let d = PyDict::new(py);
    for (j, name) in uosl::record::team_columns(n).iter().enumerate() {
        let v: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        d.set_item(name, PyArray1::from_vec(py, v))?;
    }
    let json =
        serde_json::to_string(&metrics).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok((d, json))
}

/// The columns of `samples` as float64 arrays by name, and the metrics as JSON.
fn columns_and_metrics<'py>(
    py: Python<'py>,
    sc: &Scenario,
    plant: PlantKind,
    samples: &[uosl::record::Sample],
    metrics: &uosl::metrics::RunMetrics,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let columns = for_run(assemble::run_kind(sc, plant));
    let d = PyDict::new(py);
    let times: Vec<f64> = samples.iter().map(|s| s.time).collect();
    d.set_item("t", PyArray1::from_vec(py, times))?;
    for c in &columns {
        let v: Vec<f64> = samples
            .iter()
            .map(|s| (c.value)(s).unwrap_or(f64::NAN))
            .collect();
        d.set_item(c.csv, PyArray1::from_vec(py, v))?;
    }
    let json =
        serde_json::to_string(metrics).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok((d, json))
}

/// A built-in controller of a scenario (its gains table and believed model), callable from
/// Python like a Python controller: `c(estimate, reference, t)` gives the rotor thrusts, so a
/// user can wrap it or compare against it.
#[pyclass(name = "BuiltinController", module = "uosl", unsendable)]
struct PyBuiltin {
    inner: Box<dyn Controller>,
    dt: f64,
}

fn vec3(d: &Bound<'_, PyDict>, key: &str) -> PyResult<nalgebra::Vector3<f64>> {
    let v: Vec<f64> = d
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("missing `{key}`")))?
        .extract()?;
    (v.len() == 3)
        .then(|| nalgebra::Vector3::new(v[0], v[1], v[2]))
        .ok_or_else(|| PyValueError::new_err(format!("`{key}` needs 3 numbers")))
}

fn vec2(d: &Bound<'_, PyDict>, key: &str) -> PyResult<nalgebra::Vector2<f64>> {
    let v: Vec<f64> = d
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("missing `{key}`")))?
        .extract()?;
    (v.len() == 2)
        .then(|| nalgebra::Vector2::new(v[0], v[1]))
        .ok_or_else(|| PyValueError::new_err(format!("`{key}` needs 2 numbers")))
}

#[pymethods]
impl PyBuiltin {
    #[new]
    fn new(scenario: &PyScenario, kind: &str) -> PyResult<Self> {
        let sc = &scenario.inner;
        let cl = sc.closed_loop().ok_or_else(|| {
            ConfigError::new_err("a built-in controller needs a closed-loop scenario")
        })?;
        let kind = controller_kind(Some(kind))?.expect("given");
        let inner = assemble::controller(cl, sc, kind).map_err(assemble_error)?;
        Ok(Self {
            inner,
            dt: 1.0 / cl.rate_hz,
        })
    }

    /// One tick: the rotor thrusts [N] for this estimate and reference.
    fn __call__(
        &mut self,
        estimate: &Bound<'_, PyDict>,
        reference: &Bound<'_, PyDict>,
        _t: f64,
    ) -> PyResult<[f64; 4]> {
        let e = Estimate {
            uav_velocity: vec3(estimate, "uav_velocity")?,
            uav_position: vec3(estimate, "uav_position")?,
            attitude: vec3(estimate, "attitude")?,
            attitude_rates: vec3(estimate, "attitude_rates")?,
            swing_angles: vec2(estimate, "swing_angles")?,
            swing_rates: vec2(estimate, "swing_rates")?,
            cable_distance: estimate
                .get_item("cable_distance")?
                .map(|v| v.extract::<Option<f64>>())
                .transpose()?
                .flatten(),
        };
        let load_position = match reference.get_item("load_position")? {
            Some(v) if !v.is_none() => Some(vec3(reference, "load_position")?),
            _ => None,
        };
        let r = Reference {
            load_velocity: vec3(reference, "load_velocity")?,
            load_acceleration: vec3(reference, "load_acceleration")?,
            load_position,
            yaw: reference
                .get_item("yaw")?
                .map(|v| v.extract())
                .transpose()?
                .unwrap_or(0.0),
            attitude: vec3(reference, "attitude")?,
            collective: reference
                .get_item("collective")?
                .map(|v| v.extract())
                .transpose()?
                .unwrap_or(0.0),
            ..Default::default()
        };
        Ok(self.inner.update(&e, &r, self.dt).rotor_thrusts)
    }

    /// Forget internal state (filters, integrators).
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// The true state of a plant as a dict of float64 arrays.
fn state_dict<'py>(py: Python<'py>, p: &dyn uosl::plant::Plant) -> PyResult<Bound<'py, PyDict>> {
    let s = p.state();
    let d = PyDict::new(py);
    set_array(&d, "q", s.q.as_slice())?;
    set_array(&d, "qdot", s.qdot.as_slice())?;
    set_array(&d, "load_position", p.load_position().as_slice())?;
    set_array(&d, "load_velocity", p.load_velocity().as_slice())?;
    set_array(&d, "cable_force", p.cable_tension().as_slice())?;
    Ok(d)
}

/// A team plant's state as a dict of float64 arrays (N×8 `q`, `qdot`; N×3 `cable_force`).
fn team_state_dict<'py>(
    py: Python<'py>,
    p: &dyn uosl::plant::TeamPlant,
) -> PyResult<Bound<'py, PyDict>> {
    let states = p.states();
    let d = PyDict::new(py);
    let rows = |f: &dyn Fn(&uosl::model::State) -> Vec<f64>| -> Vec<Vec<f64>> {
        states.iter().map(f).collect()
    };
    d.set_item(
        "q",
        PyArray2::from_vec2(py, &rows(&|s| s.q.as_slice().to_vec()))?,
    )?;
    d.set_item(
        "qdot",
        PyArray2::from_vec2(py, &rows(&|s| s.qdot.as_slice().to_vec()))?,
    )?;
    set_array(&d, "load_position", p.load_position().as_slice())?;
    set_array(&d, "load_velocity", p.load_velocity().as_slice())?;
    let forces: Vec<Vec<f64>> = p
        .cable_tensions()
        .iter()
        .map(|f| f.as_slice().to_vec())
        .collect();
    d.set_item("cable_force", PyArray2::from_vec2(py, &forces)?)?;
    let ends: Vec<Vec<f64>> = p
        .cable_ends()
        .iter()
        .map(|e| e.as_slice().to_vec())
        .collect();
    d.set_item("cable_ends", PyArray2::from_vec2(py, &ends)?)?;
    Ok(d)
}

/// One plant of a scenario with its environment (wind, drag, downwash, pushes, motors) and
/// sensors, stepped from Python one plant step at a time.
#[pyclass(name = "Simulator", module = "uosl", unsendable)]
struct PySimulator {
    scenario: Scenario,
    plant: PlantKind,
    run: SimRun,
    /// What the run records as it steps (`record=True`), for `write`.
    recording: Option<Recording>,
    /// Whether `write` took the run's last sample (it may step no more).
    ended: bool,
}

/// What a [`PySimulator`] steps: one vehicle whose actions it sets, one vehicle flown by the
/// scenario's own controllers (`builtin=True`), or a team whose actions it sets.
enum SimRun {
    One(Box<Run<AgentDriver>>),
    Builtin(Box<Run<uosl::drive::ClosedLoopDriver>>),
    Team(Box<uosl::sim::TeamRun>, Arc<Mutex<Vec<[f64; 4]>>>),
}

/// What a [`PySimulator`] records: one vehicle's run, or a team's.
enum Recording {
    One(Box<uosl::experiment::SteppedRecording>),
    Team(uosl::experiment::SteppedTeamRecording),
}

impl PySimulator {
    fn build(sc: &Scenario, plant: PlantKind, builtin: bool) -> PyResult<SimRun> {
        if sc.team.is_some() {
            if builtin {
                return Err(PyValueError::new_err(
                    "builtin: a team's controllers are flown by uosl.simulate (a stepped team takes rotor thrusts)",
                ));
            }
            let (run, actions) = assemble::team_agent_run(sc, plant).map_err(assemble_error)?;
            return Ok(SimRun::Team(Box::new(run), actions));
        }
        if builtin {
            let o = RunOptions {
                plant,
                ..RunOptions::of(sc)
            };
            return assemble::commanded_run(sc, &o)
                .map(|r| SimRun::Builtin(Box::new(r)))
                .map_err(assemble_error);
        }
        assemble::agent_run(sc, plant, ActionKind::RotorThrusts, 1, PlantUse::default())
            .map(|r| SimRun::One(Box::new(r)))
            .map_err(assemble_error)
    }

    /// What labels the run in its metrics: the scenario's controllers' name when they fly it.
    fn label(&self) -> String {
        match self.run {
            SimRun::Builtin(_) => assemble::label(&self.scenario, None),
            _ => "python".into(),
        }
    }

    fn recording(sc: &Scenario, plant: PlantKind, label: &str) -> PyResult<Recording> {
        let r = match sc.team {
            Some(_) => uosl::experiment::SteppedTeamRecording::new(sc).map(Recording::Team),
            None => uosl::experiment::SteppedRecording::new(sc, plant, label)
                .map(|r| Recording::One(Box::new(r))),
        };
        r.map_err(|e| ConfigError::new_err(format!("record: {e:#}")))
    }

    /// Refuses a step of a run that was written.
    fn check_not_ended(&self, what: &str) -> PyResult<()> {
        if self.ended {
            return Err(PyValueError::new_err(format!(
                "{what}: the run was written and has ended (reset() starts it again)"
            )));
        }
        Ok(())
    }
}

/// The rotor thrusts of a collective thrust `up` [N, positive up] and a body torque [N·m, FRD]
/// by `params`' exact allocation.
fn mixed(params: &uosl::model::Params, up: f64, body_torque: [f64; 3]) -> [f64; 4] {
    params.mixer().thrusts(&uosl_controllers::Wrench {
        collective: -up,
        torque: nalgebra::Vector3::from(body_torque),
    })
}

/// One step of `run`, handed to `recording` when there is one.
fn step_one<D: uosl::drive::Driver + ?Sized>(
    run: &mut Run<D>,
    recording: Option<&mut Recording>,
) -> PyResult<()> {
    match recording {
        Some(Recording::One(r)) => run.step_recorded(r.as_mut()),
        _ => run.step().map_err(Into::into),
    }
    .map_err(|e| SimulationError::new_err(e.to_string()))
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (scenario, plant=None, record=false, builtin=false))]
    fn new(
        scenario: &PyScenario,
        plant: Option<&str>,
        record: bool,
        builtin: bool,
    ) -> PyResult<Self> {
        let sc = scenario.inner.clone();
        let plant = plant_kind(plant, &sc)?;
        let run = Self::build(&sc, plant, builtin)?;
        let mut out = Self {
            scenario: sc,
            plant,
            run,
            recording: None,
            ended: false,
        };
        if record {
            out.recording = Some(Self::recording(&out.scenario, plant, &out.label())?);
        }
        Ok(out)
    }

    /// Writes the run so far into the directory `out` as `uosl simulate` writes one:
    /// `trajectory.csv` (the scenario's sample grid, its last sample the state now),
    /// `metrics.json`, `manifest.json`, and `run.rrd` (or the `.rrd` file `rrd`, as
    /// `uosl simulate --rrd` places it) and `plots/` where the scenario's `[record]` asks for
    /// them, as a whole or not at all (the CLI's rules: a directory uosl did
    /// not write is refused). Needs `record=True`; the run steps no more. Stepped with
    /// `rotor_thrusts`, the last row's rotor thrusts are the last ones set (the CLI's
    /// controller ticks once more there); flown by `fly`, the directory is the CLI's.
    #[pyo3(signature = (out, rrd=None))]
    fn write(&mut self, out: PathBuf, rrd: Option<PathBuf>) -> PyResult<()> {
        let label = self.label();
        if rrd.is_some() && !self.scenario.record.rrd {
            return Err(PyValueError::new_err(
                "rrd: this run records no .rrd (set record.rrd = true in the scenario)",
            ));
        }
        let Some(rec) = self.recording.as_mut() else {
            return Err(PyValueError::new_err(
                "write: make the Simulator with record=True",
            ));
        };
        if !self.ended {
            match (&mut self.run, &mut *rec) {
                (SimRun::One(run), Recording::One(r)) => run.record_end(r.as_mut()),
                (SimRun::Builtin(run), Recording::One(r)) => run.record_end(r.as_mut()),
                (SimRun::Team(run, _), Recording::Team(r)) => run.record_end(&mut |s| r.record(s)),
                _ => unreachable!("a run's recording is of its kind"),
            }
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
            self.ended = true;
        }
        let sim_err = |e: anyhow::Error| SimulationError::new_err(format!("{e:#}"));
        let dir = uosl::record::output::OutputDir::create(&out)
            .map_err(|e| ConfigError::new_err(format!("out: {e:#}")))?;
        let rrd = rrd
            .map(|p| dir.place_file(&p, "rrd", "rrd"))
            .transpose()
            .map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
        let rrd = rrd.as_deref();
        match rec {
            Recording::One(r) => r.write(&self.scenario, self.plant, &label, dir.path(), rrd),
            Recording::Team(r) => r.write(&self.scenario, self.plant, &label, dir.path(), rrd),
        }
        .map_err(sim_err)?;
        dir.finish("simulate", &self.scenario.file)
            .map_err(sim_err)?;
        Ok(())
    }

    /// Back to the scenario's initial state; `seed` replaces the scenario's seed (every random
    /// process of the environment and the sensors derives from it).
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        if let Some(s) = seed {
            self.scenario.seed = s;
        }
        let builtin = matches!(self.run, SimRun::Builtin(_));
        self.run = Self::build(&self.scenario, self.plant, builtin)?;
        if self.recording.is_some() {
            self.recording = Some(Self::recording(&self.scenario, self.plant, &self.label())?);
        }
        self.ended = false;
        Ok(())
    }

    /// One plant step, held over the step, then through the motors and with the environment's
    /// forces: either `rotor_thrusts` [N] (quad-X numbering), or `collective` thrust [N,
    /// positive up] with `body_torque` [N·m, FRD], mixed by the vehicle's exact allocation.
    ///
    /// A team takes `rotor_thrusts` only: one row of four per vehicle (N×4).
    #[pyo3(signature = (rotor_thrusts=None, collective=None, body_torque=None))]
    fn step(
        &mut self,
        rotor_thrusts: Option<Bound<'_, PyAny>>,
        collective: Option<f64>,
        body_torque: Option<[f64; 3]>,
    ) -> PyResult<()> {
        if let SimRun::Builtin(_) = self.run {
            return Err(PyValueError::new_err(
                "step: the scenario's controllers fly a builtin=True Simulator: call fly(steps)",
            ));
        }
        self.check_not_ended("step")?;
        if let SimRun::Team(run, actions) = &mut self.run {
            let n = run.plant.vehicles();
            let rows: Vec<[f64; 4]> = match (&rotor_thrusts, collective, body_torque) {
                (Some(f), None, None) => f.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "rotor_thrusts: a team of {n} takes {n} rows of 4 thrusts [N]"
                    ))
                })?,
                (None, Some(_), _) => {
                    return Err(PyValueError::new_err(format!(
                        "collective: a team of {n} takes rotor_thrusts (mix() turns each vehicle's wrench into its rotors')"
                    )))
                }
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "step: a team of {n} takes rotor_thrusts, {n} rows of 4 [N]"
                    )))
                }
            };
            if rows.len() != n {
                return Err(PyValueError::new_err(format!(
                    "rotor_thrusts: {} rows for a team of {n}",
                    rows.len()
                )));
            }
            if let Some((i, _)) = rows
                .iter()
                .enumerate()
                .find(|(_, r)| r.iter().any(|x| !x.is_finite()))
            {
                return Err(PyValueError::new_err(format!(
                    "rotor_thrusts[{i}]: not finite"
                )));
            }
            *actions.lock().unwrap_or_else(|e| e.into_inner()) = rows;
            return match self.recording.as_mut() {
                Some(Recording::Team(r)) => run.step_recorded(&mut |s| r.record(s)),
                _ => run.step(),
            }
            .map_err(|e| SimulationError::new_err(e.to_string()));
        }
        let rotor_thrusts: Option<[f64; 4]> = rotor_thrusts
            .map(|f| f.extract())
            .transpose()
            .map_err(|_| PyValueError::new_err("rotor_thrusts: 4 numbers [N]"))?;
        let thrusts = match (rotor_thrusts, collective, body_torque) {
            (Some(f), None, None) => f,
            (None, Some(up), torque) => {
                mixed(&self.scenario.params, up, torque.unwrap_or([0.0; 3]))
            }
            _ => {
                return Err(PyValueError::new_err(
                    "step: give rotor_thrusts, or collective (with an optional body_torque)",
                ))
            }
        };
        let SimRun::One(run) = &mut self.run else {
            unreachable!("a team and a builtin run are stepped above");
        };
        run.driver.set_action(thrusts);
        step_one(run, self.recording.as_mut())
    }

    /// The rotor thrusts [N] (quad-X numbering) of `collective` thrust [N, positive up] and
    /// `body_torque` [N·m, FRD] by vehicle `vehicle`'s exact allocation, unsaturated: what
    /// `step(collective=..., body_torque=...)` flies, for a team's vehicles too.
    #[pyo3(signature = (collective, body_torque, vehicle=0))]
    fn mix(&self, collective: f64, body_torque: [f64; 3], vehicle: usize) -> PyResult<[f64; 4]> {
        let params = match &self.scenario.team {
            Some(team) => team.params.vehicles.get(vehicle).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "vehicle: {vehicle} is not one of the team's {}",
                    team.params.vehicles.len()
                ))
            })?,
            None if vehicle == 0 => &self.scenario.params,
            None => {
                return Err(PyValueError::new_err(format!(
                    "vehicle: {vehicle} in a one-vehicle scenario"
                )))
            }
        };
        Ok(mixed(params, collective, body_torque))
    }

    /// `steps` plant steps flown by the scenario's own controllers (a `builtin=True`
    /// Simulator): `uosl simulate`'s run, bit for bit, until a `load_position` is given. A
    /// `load_position` [m, NED] then holds from this step on: the controllers fly the load to it
    /// and keep it there at rest (their position loop, docs/ros.md 3), yaw and the rest still
    /// the scenario's. Runs in Rust, without the GIL's per-step cost; at most to the run's end.
    #[pyo3(signature = (steps, load_position=None))]
    fn fly(&mut self, steps: u64, load_position: Option<[f64; 3]>) -> PyResult<()> {
        self.check_not_ended("fly")?;
        let SimRun::Builtin(run) = &mut self.run else {
            return Err(PyValueError::new_err(
                "fly: make the Simulator with builtin=True (this one takes actions: step)",
            ));
        };
        if let Some(p) = load_position {
            if let Some(i) = p.iter().position(|x| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "load_position[{i}]: not a finite number"
                )));
            }
            run.driver.load_position_hold = Some(nalgebra::Vector3::from(p));
        }
        let (at, end) = (run.step_index(), run.timing.steps);
        if steps > end - at.min(end) {
            return Err(PyValueError::new_err(format!(
                "steps: {steps} from step {at} pass the run's end at step {end} (its duration)"
            )));
        }
        for _ in 0..steps {
            step_one(run, self.recording.as_mut())?;
        }
        Ok(())
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        match &self.run {
            SimRun::One(r) => r.time(),
            SimRun::Builtin(r) => r.time(),
            SimRun::Team(r, _) => r.time(),
        }
    }

    /// A team's rotor thrusts as last set, N×4 [N]: at the start, the hover's of the team model
    /// (docs/team.md 3), which hold it still.
    #[getter]
    fn team_rotor_thrusts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.run {
            SimRun::Team(_, actions) => {
                let rows: Vec<Vec<f64>> = actions
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .iter()
                    .map(|r| r.to_vec())
                    .collect();
                Ok(PyArray2::from_vec2(py, &rows)?)
            }
            _ => Err(PyValueError::new_err(
                "team_rotor_thrusts: a one-vehicle scenario has no team",
            )),
        }
    }

    /// The rotor thrusts the plant was last given, after the motors [N] (zeros before the first
    /// step): 4, or N×4 for a team.
    #[getter]
    fn rotor_thrusts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let one = |r: &[f64; 4]| PyArray1::from_slice(py, r).into_any();
        Ok(match &self.run {
            SimRun::One(r) => one(&r.last_input().rotor_thrusts),
            SimRun::Builtin(r) => one(&r.last_input().rotor_thrusts),
            SimRun::Team(r, _) => {
                let rows: Vec<Vec<f64>> = r.rotor_thrusts().iter().map(|x| x.to_vec()).collect();
                PyArray2::from_vec2(py, &rows)?.into_any()
            }
        })
    }

    /// Number of vehicles (1 for a one-vehicle scenario).
    #[getter]
    fn vehicles(&self) -> usize {
        match &self.run {
            SimRun::Team(r, _) => r.plant.vehicles(),
            _ => 1,
        }
    }

    /// The true state: `q`, `qdot` (8 each: UAV position NED [m], ZYX Euler angles [rad], swing
    /// angles [rad], and their rates), `load_position`, `load_velocity` and `cable_force` (the
    /// cable's force on the load [N], NED, mean over the last step).
    #[getter]
    ///
    /// A team's: `q` and `qdot` are N×8 (each vehicle in the same coordinates),
    /// `cable_force` N×3 (each cable's force on the shared load), and `cable_ends` N×3 (where
    /// each cable meets the load, NED [m]: the load's position, or a rigid load's attachment).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match &self.run {
            SimRun::One(r) => state_dict(py, r.plant.as_ref()),
            SimRun::Builtin(r) => state_dict(py, r.plant.as_ref()),
            SimRun::Team(r, _) => team_state_dict(py, r.plant.as_ref()),
        }
    }

    /// What the scenario's sensors give now (the estimate a controller gets: noise, biases,
    /// rates and delays of `[sensors]`), as a dict of float64 arrays.
    #[getter]
    fn estimate<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e =
            match &mut self.run {
                SimRun::One(r) => uosl::episode::estimate_now(r),
                SimRun::Builtin(r) => {
                    let (k, t) = (r.step_index(), r.time());
                    r.driver.sensors.observe_plant(k, t, r.plant.as_ref())
                }
                SimRun::Team(..) => return Err(PyValueError::new_err(
                    "estimate: a team's vehicles have perfect state feedback here: read `state`",
                )),
            };
        estimate_dict(py, &e)
    }

    /// The scenario's reference now (a dict, as a Python controller gets it).
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match &self.run {
            SimRun::One(r) => reference_dict(py, &r.driver.reference.at(r.time())),
            SimRun::Builtin(r) => reference_dict(
                py,
                &uosl::drive::Driver::reference(r.driver.as_ref(), r.time())
                    .expect("a closed loop has a reference"),
            ),
            SimRun::Team(r, _) => reference_dict(py, &r.driver.reference(r.time())),
        }
    }
}

/// Builds the episode options from Python's arguments.
fn episode_options(
    sc: &Scenario,
    plant: Option<&str>,
    action: &str,
    spread: Option<Vec<f64>>,
    reward_weights: Option<[f64; 4]>,
) -> PyResult<EpisodeOptions> {
    let action = action
        .parse::<ActionKind>()
        .map_err(|e| ConfigError::new_err(format!("action: {e}")))?;
    let spread = match spread {
        None => InitialSpread::default(),
        Some(v) if v.len() == 16 => InitialSpread {
            q: std::array::from_fn(|i| v[i]),
            qdot: std::array::from_fn(|i| v[8 + i]),
        },
        Some(v) => {
            return Err(ConfigError::new_err(format!(
                "initial_spread: 16 half-widths needed (q then qdot), {} given",
                v.len()
            )))
        }
    };
    let reward = match reward_weights {
        None => RewardWeights::default(),
        Some(w) if w.iter().all(|x| x.is_finite()) => RewardWeights {
            alive: w[0],
            tracking: w[1],
            swing: w[2],
            effort: w[3],
        },
        Some(w) => {
            return Err(ConfigError::new_err(format!(
                "reward_weights: {w:?} are not all finite"
            )))
        }
    };
    Ok(EpisodeOptions {
        plant: plant_kind(plant, sc)?,
        action,
        spread,
        reward,
        engine_per_thread: false,
        input_work: true,
    })
}

fn episode_error(e: uosl::episode::EpisodeError) -> PyErr {
    match e {
        uosl::episode::EpisodeError::Action(_) | uosl::episode::EpisodeError::Ended => {
            PyValueError::new_err(e.to_string())
        }
        uosl::episode::EpisodeError::Run(_) => SimulationError::new_err(e.to_string()),
    }
}

/// An action from Python: a float64 array (no copy) or any sequence of numbers.
fn action_of(a: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(arr) = a.extract::<PyReadonlyArray1<'_, f64>>() {
        if let Ok(s) = arr.as_slice() {
            return Ok(s.to_vec());
        }
    }
    a.extract::<Vec<f64>>()
        .map_err(|_| PyValueError::new_err("action: a sequence of 4 numbers"))
}

/// The `.rrd` of one episode being written.
struct EpisodeRecording {
    file: RrdFile,
    recorder: RrdRecorder,
}

/// One learning episode of a scenario (the Rust core of `uosl.envs.SlungLoadEnv`).
#[pyclass(name = "EpisodeCore", module = "uosl", unsendable)]
struct PyEpisode {
    inner: Episode,
    scenario: Scenario,
    plant: PlantKind,
    recording: Option<EpisodeRecording>,
}

#[pymethods]
impl PyEpisode {
    #[new]
    #[pyo3(signature = (scenario, plant=None, action="rotor_thrusts", initial_spread=None, reward_weights=None))]
    fn new(
        scenario: &PyScenario,
        plant: Option<&str>,
        action: &str,
        initial_spread: Option<Vec<f64>>,
        reward_weights: Option<[f64; 4]>,
    ) -> PyResult<Self> {
        let sc = &scenario.inner;
        let o = episode_options(sc, plant, action, initial_spread, reward_weights)?;
        Ok(Self {
            inner: assemble::episode(sc, &o).map_err(assemble_error)?,
            scenario: sc.clone(),
            plant: o.plant,
            recording: None,
        })
    }

    /// Lowest and highest action (4 each).
    fn action_bounds(&self) -> ([f64; 4], [f64; 4]) {
        self.inner.action_bounds()
    }

    /// Agent steps before truncation.
    #[getter]
    fn max_steps(&self) -> u64 {
        self.inner.settings().max_steps
    }

    /// Agent step [s] (the scenario's controller period).
    #[getter]
    fn step_s(&self) -> f64 {
        self.inner.run().timing.dt * self.inner.run().driver.control_every() as f64
    }

    /// A new episode (`seed` restarts the seed stream); the first observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut obs = [0.0; OBSERVATION_DIM];
        self.inner.reset(seed, &mut obs).map_err(episode_error)?;
        Ok(PyArray1::from_slice(py, &obs))
    }

    /// One agent step: `(observation, reward, terminated, truncated, failure)`.
    #[allow(clippy::type_complexity)] // gymnasium's step tuple
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool, Option<String>)> {
        let a = action_of(action)?;
        let mut obs = [0.0; OBSERVATION_DIM];
        let rec = self
            .recording
            .as_mut()
            .map(|r| &mut r.recorder as &mut dyn uosl::record::Recorder);
        let out = self.inner.step(&a, &mut obs, rec).map_err(episode_error)?;
        Ok((
            PyArray1::from_slice(py, &obs),
            out.reward,
            out.terminated,
            out.truncated,
            out.failure,
        ))
    }

    /// Starts recording the episode into the `.rrd` file `path` (finishing any earlier one).
    fn record_to(&mut self, path: PathBuf) -> PyResult<()> {
        self.finish_recording()?;
        let root = "episode".to_string();
        let file = RrdFile::create(&path, "uosl-episode", std::slice::from_ref(&root))
            .map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))?;
        let columns = for_run(assemble::run_kind(&self.scenario, self.plant));
        let recorder = RrdRecorder::with_columns(
            &file,
            &root,
            &self.scenario.params,
            assemble::rrd_settings(&self.scenario),
            columns,
        )
        .with_wake(assemble::downwash(&self.scenario), &self.scenario.params)
        .with_contact(
            assemble::has_contact(&self.scenario, self.plant)
                .then(|| self.scenario.terrain.clone()),
        );
        self.recording = Some(EpisodeRecording { file, recorder });
        Ok(())
    }

    /// Finishes the `.rrd` being written (with the episode's last state); returns its path.
    fn finish_recording(&mut self) -> PyResult<Option<PathBuf>> {
        let Some(mut r) = self.recording.take() else {
            return Ok(None);
        };
        self.inner
            .record_now(&mut r.recorder)
            .map_err(episode_error)?;
        r.recorder
            .finish()
            .map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))?;
        r.file
            .finish()
            .map(Some)
            .map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))
    }

    /// The true state now.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, self.inner.run().plant.as_ref())
    }

    /// The sensors' estimate now.
    #[getter]
    fn estimate<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        estimate_dict(py, &self.inner.estimate())
    }

    /// The reference now.
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        reference_dict(py, &self.inner.reference())
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.run().time()
    }

    /// The seed of the current episode's run.
    #[getter]
    fn run_seed(&self) -> u64 {
        self.inner.seed()
    }
}

/// Many episodes stepped together in Rust, in parallel, the GIL released (the core of
/// `uosl.envs.SlungLoadVecEnv`).
#[pyclass(name = "BatchCore", module = "uosl")]
struct PyBatch {
    /// The episodes, behind a lock so any Python thread may step them.
    state: Mutex<EpisodeBatch>,
    num_envs: usize,
}

#[pymethods]
impl PyBatch {
    #[new]
    #[pyo3(signature = (scenario, num_envs, plant=None, action="rotor_thrusts", initial_spread=None, reward_weights=None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        num_envs: usize,
        plant: Option<&str>,
        action: &str,
        initial_spread: Option<Vec<f64>>,
        reward_weights: Option<[f64; 4]>,
    ) -> PyResult<Self> {
        check_num_envs(num_envs)?;
        let sc = &scenario.inner;
        // The batch's rapier plants share one engine world per thread (the same numbers; the
        // worlds of a few hundred environments would not stay in the caches); a batch is never
        // recorded, so its plants skip the input work.
        let o = EpisodeOptions {
            engine_per_thread: true,
            input_work: false,
            ..episode_options(sc, plant, action, initial_spread, reward_weights)?
        };
        let first = assemble::episode(sc, &o).map_err(assemble_error)?;
        let rest: Vec<Result<Episode, String>> = py.detach(|| {
            use rayon::prelude::*;
            (1..num_envs)
                .into_par_iter()
                .map(|_| assemble::episode(sc, &o).map_err(|e| e.to_string()))
                .collect()
        });
        let mut episodes = vec![first];
        for e in rest {
            episodes.push(e.map_err(SimulationError::new_err)?);
        }
        Ok(Self {
            state: Mutex::new(EpisodeBatch::new(episodes)),
            num_envs,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Lowest and highest action (4 each).
    fn action_bounds(&self) -> PyResult<([f64; 4], [f64; 4])> {
        Ok(self.lock()?.episodes[0].action_bounds())
    }

    /// Resets every environment (environment `i` from `seed + i`); the observations
    /// `(num_envs, 23)`.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let obs = PyArray2::<f64>::zeros(py, [self.num_envs, OBSERVATION_DIM], false);
        {
            let mut rows = obs.readwrite();
            let rows = rows
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            py.detach(|| self.lock()?.reset(seed, rows).map_err(episode_error))?;
        }
        Ok(obs)
    }

    /// One step of every environment with `actions` `(num_envs, 4)` float64:
    /// `(observations, rewards, terminated, truncated, failures)`, `failures` a list of
    /// `(index, reason)` of the environments that failed this step.
    #[allow(clippy::type_complexity)] // the vector API's tuple
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Vec<(usize, String)>,
    )> {
        let n = self.num_envs;
        if actions.shape() != [n, ACTION_DIM] {
            return Err(PyValueError::new_err(format!(
                "actions: shape {:?}, expected ({n}, {ACTION_DIM})",
                actions.shape()
            )));
        }
        let a: Vec<f64> = match actions.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => actions.as_array().iter().copied().collect(),
        };
        // The observations go straight into the array returned, each thread writing its own
        // episodes' rows: no copy on this thread, which would read half of them from the other
        // core's cache at every step (docs/learning.md 7).
        // SAFETY: `new` leaves the elements uninitialised; a step that returns Ok has written
        // every row (each episode steps or resets into its own), and on an error the array is
        // dropped unread.
        let obs = unsafe { PyArray2::<f64>::new(py, [n, OBSERVATION_DIM], false) };
        let out = {
            let mut rows = obs.readwrite();
            let rows = rows
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            py.detach(|| self.lock()?.step(&a, rows).map_err(episode_error))?
        };
        let rewards: Vec<f64> = out.iter().map(|o| o.reward).collect();
        let terminated: Vec<bool> = out.iter().map(|o| o.terminated).collect();
        let truncated: Vec<bool> = out.iter().map(|o| o.truncated).collect();
        let failures = out
            .into_iter()
            .enumerate()
            .filter_map(|(i, o)| o.failure.map(|f| (i, f)))
            .collect();
        Ok((
            obs,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            failures,
        ))
    }

    /// Environments that reset at the next step (they ended on this one).
    fn pending_resets(&self) -> PyResult<Vec<bool>> {
        Ok(self.lock()?.pending_resets().to_vec())
    }
}

impl PyBatch {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, EpisodeBatch>> {
        self.state
            .lock()
            .map_err(|_| PyRuntimeError::new_err("an earlier step of this batch panicked"))
    }
}

/// The observation's layout: `(names, low, high)` (docs/learning.md 3).
#[pyfunction]
fn observation_layout() -> (Vec<&'static str>, Vec<f64>, Vec<f64>) {
    let (lo, hi) = observation_bounds();
    (OBSERVATION_NAMES.to_vec(), lo.to_vec(), hi.to_vec())
}

/// Most environments of one batch (every entry point that builds one checks it).
const MAX_ENVS: usize = 65_536;
/// Longest a benchmark entry point may time [s].
const MAX_BENCH_SECONDS: f64 = 3600.0;

/// A batch size within 1..=[`MAX_ENVS`], or a `ConfigError` (a `ValueError`).
fn check_num_envs(num_envs: usize) -> PyResult<()> {
    if num_envs == 0 || num_envs > MAX_ENVS {
        return Err(ConfigError::new_err(format!(
            "num_envs: {num_envs} is outside 1..={MAX_ENVS}"
        )));
    }
    Ok(())
}

/// A benchmark's timing length within (0, [`MAX_BENCH_SECONDS`]], or a `ValueError`.
fn check_seconds(seconds: f64) -> PyResult<()> {
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_BENCH_SECONDS) {
        return Err(PyValueError::new_err(format!(
            "seconds: {seconds} is outside (0, {MAX_BENCH_SECONDS}]"
        )));
    }
    Ok(())
}

/// Steps per second of the scenario's whole Rust closed loop (controller, sensors, motors,
/// disturbances, plant; nothing recorded) on one thread, timed over at least `seconds` of wall
/// time: the reference the Python benchmark compares against.
#[pyfunction]
#[pyo3(signature = (scenario, plant=None, seconds=0.5))]
fn rust_closed_loop_rate(
    py: Python<'_>,
    scenario: &PyScenario,
    plant: Option<&str>,
    seconds: f64,
) -> PyResult<f64> {
    check_seconds(seconds)?;
    let sc = &scenario.inner;
    let o = RunOptions {
        plant: plant_kind(plant, sc)?,
        ..RunOptions::of(sc)
    };
    py.detach(|| closed_loop_steps(sc, &o, seconds).map(|(n, t)| n as f64 / t))
        .map_err(SimulationError::new_err)
}

/// Summed steps per second of `threads` independent copies of the closed loop of
/// [`rust_closed_loop_rate`], each on its own thread, timed together: what the machine's cores
/// give for work that shares nothing, the ceiling of any batch.
#[pyfunction]
#[pyo3(signature = (scenario, threads=2, plant=None, seconds=0.5))]
fn rust_closed_loop_threads_rate(
    py: Python<'_>,
    scenario: &PyScenario,
    threads: usize,
    plant: Option<&str>,
    seconds: f64,
) -> PyResult<f64> {
    if threads == 0 || threads > 1024 {
        return Err(PyValueError::new_err(format!(
            "threads: {threads} is outside 1..=1024"
        )));
    }
    check_seconds(seconds)?;
    let sc = &scenario.inner;
    let o = RunOptions {
        plant: plant_kind(plant, sc)?,
        ..RunOptions::of(sc)
    };
    py.detach(|| -> Result<f64, String> {
        let each: Vec<Result<(u64, f64), String>> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|_| s.spawn(|| closed_loop_steps(sc, &o, seconds)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err("a timing thread panicked".into()))
                })
                .collect()
        });
        let mut rate = 0.0;
        for r in each {
            let (n, t) = r?;
            rate += n as f64 / t;
        }
        Ok(rate)
    })
    .map_err(SimulationError::new_err)
}

/// Steps of the closed loop of `sc` taken in at least `seconds`, and the seconds they took.
fn closed_loop_steps(sc: &Scenario, o: &RunOptions, seconds: f64) -> Result<(u64, f64), String> {
    let mut run = assemble::run(sc, o).map_err(|e| e.to_string())?;
    let t0 = std::time::Instant::now();
    let mut steps = 0u64;
    while t0.elapsed().as_secs_f64() < seconds {
        for _ in 0..1000 {
            if run.step_index() >= run.timing.steps {
                run = assemble::run(sc, o).map_err(|e| e.to_string())?;
            }
            run.step().map_err(|e| e.to_string())?;
            steps += 1;
        }
    }
    Ok((steps, t0.elapsed().as_secs_f64()))
}

/// Environment steps per second of a batch of `num_envs` episodes stepped from Rust alone
/// (rayon, no Python per step), each with the constant `action`, timed over at least `seconds`:
/// what the vector environment would reach with no Python overhead.
#[pyfunction]
#[pyo3(signature = (scenario, num_envs, action_kind, action, plant=None, seconds=0.5))]
fn rust_batch_rate(
    py: Python<'_>,
    scenario: &PyScenario,
    num_envs: usize,
    action_kind: &str,
    action: [f64; 4],
    plant: Option<&str>,
    seconds: f64,
) -> PyResult<f64> {
    check_num_envs(num_envs)?;
    check_seconds(seconds)?;
    let sc = &scenario.inner;
    // Built as the vector environment builds its batch.
    let o = EpisodeOptions {
        engine_per_thread: true,
        input_work: false,
        ..episode_options(sc, plant, action_kind, None, None)?
    };
    py.detach(|| -> Result<f64, String> {
        let episodes = (0..num_envs.max(1))
            .map(|_| assemble::episode(sc, &o).map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let mut batch = EpisodeBatch::new(episodes);
        let mut obs = vec![0.0; batch.len() * OBSERVATION_DIM];
        let actions: Vec<f64> = (0..batch.len()).flat_map(|_| action).collect();
        batch.reset(Some(0), &mut obs).map_err(|e| e.to_string())?;
        let t0 = std::time::Instant::now();
        let mut steps = 0u64;
        while t0.elapsed().as_secs_f64() < seconds {
            for _ in 0..10 {
                batch.step(&actions, &mut obs).map_err(|e| e.to_string())?;
                steps += batch.len() as u64;
            }
        }
        Ok(steps as f64 / t0.elapsed().as_secs_f64())
    })
    .map_err(SimulationError::new_err)
}

/// Number of jobs of a sweep file (its runs × controllers), checked as `uosl sweep` checks it.
#[pyfunction]
fn sweep_jobs(path: PathBuf) -> PyResult<u64> {
    let sweep = uosl::config::Sweep::load(&path).map_err(config_error)?;
    uosl::sweep::base_scenario(&sweep).map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    let runs = uosl::sweep::points(&sweep)
        .map_err(|e| ConfigError::new_err(format!("{}: {e}", path.display())))?;
    Ok(runs * sweep.controllers.len().max(1) as u64)
}

/// Runs job `index` of a sweep file; its row as JSON (what an executor's worker returns). An
/// index the sweep does not have is a `ValueError`.
#[pyfunction]
fn sweep_run_job(py: Python<'_>, path: PathBuf, index: u64) -> PyResult<String> {
    let sweep = uosl::config::Sweep::load(&path).map_err(config_error)?;
    let jobs = sweep_jobs(path.clone())?;
    if index >= jobs {
        return Err(PyValueError::new_err(format!(
            "index: {index} is not a job of {} (it has jobs 0..{jobs})",
            path.display()
        )));
    }
    let row = py.detach(|| uosl::sweep::run_one(&sweep, index));
    serde_json::to_string(&row).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Writes a sweep's `results.csv` and `summary.md` from its rows (JSON, any order) into `out`
/// (default: the CLI's `out/sweep-NAME`), as `uosl sweep` does; returns the directory.
#[pyfunction]
#[pyo3(signature = (path, rows, out=None))]
fn sweep_write(path: PathBuf, rows: Vec<String>, out: Option<PathBuf>) -> PyResult<PathBuf> {
    let sweep = uosl::config::Sweep::load(&path).map_err(config_error)?;
    let rows: Vec<uosl::sweep::Row> = rows
        .iter()
        .map(|r| serde_json::from_str(r))
        .collect::<Result<_, _>>()
        .map_err(|e| PyValueError::new_err(format!("rows: {e}")))?;
    let expected = sweep_jobs(path.clone())?;
    if rows.len() as u64 != expected {
        return Err(PyValueError::new_err(format!(
            "rows: {} given, the sweep has {expected} jobs",
            rows.len()
        )));
    }
    // Each row must be one of this sweep's jobs, and each job's row must be there once: an
    // executor that returns a wrong or repeated row is caught here, not written.
    let mut seen = std::collections::BTreeSet::new();
    for (i, r) in rows.iter().enumerate() {
        if !uosl::sweep::is_row_of(&sweep, None, r) {
            return Err(PyValueError::new_err(format!(
                "rows[{i}]: run {} ({}) with seed {} is not a job of {}",
                r.run,
                uosl::config::excerpt(&r.controller),
                r.seed,
                path.display()
            )));
        }
        if !seen.insert((r.run, r.controller.clone())) {
            return Err(PyValueError::new_err(format!(
                "rows[{i}]: run {} ({}) is given twice",
                r.run,
                uosl::config::excerpt(&r.controller)
            )));
        }
    }
    let provenance = uosl::sweep::Provenance::of(&sweep, None)
        .map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    let dest = out.unwrap_or_else(|| {
        PathBuf::from("out").join(format!("sweep-{}", uosl::record::output::slug(&sweep.name)))
    });
    let write = || -> anyhow::Result<PathBuf> {
        let dir = uosl::record::output::OutputDir::create(&dest)?;
        uosl::sweep::write_outputs(&sweep.name, &rows, dir.path())?;
        provenance.write(dir.path())?;
        dir.finish("sweep", &path)
    };
    write().map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))
}

/// The bundled asset files: `(path under assets/, text)`.
#[pyfunction]
fn bundled_files() -> Vec<(&'static str, &'static str)> {
    bundled::BUNDLED.to_vec()
}

mod bundled {
    include!(concat!(env!("OUT_DIR"), "/bundled.rs"));
}

/// The extension module.
#[pymodule]
fn _uosl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(check_output_dir, m)?)?;
    m.add_function(wrap_pyfunction!(controller_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimulator>()?;
    m.add_class::<PyBuiltin>()?;
    m.add_class::<PyEpisode>()?;
    m.add_class::<PyBatch>()?;
    m.add_function(wrap_pyfunction!(observation_layout, m)?)?;
    m.add_function(wrap_pyfunction!(rust_closed_loop_rate, m)?)?;
    m.add_function(wrap_pyfunction!(rust_closed_loop_threads_rate, m)?)?;
    m.add_function(wrap_pyfunction!(rust_batch_rate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_jobs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run_job, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_write, m)?)?;
    m.add_function(wrap_pyfunction!(bundled_files, m)?)?;
    m.add("OBSERVATION_DIM", OBSERVATION_DIM)?;
    m.add("ACTION_DIM", ACTION_DIM)?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
