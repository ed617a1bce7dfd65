//! `uosl._uosl`: the simulator for Python. Scenarios are loaded and validated by the same
//! `uosl::config` as the CLI, and runs come from the same composition root
//! (`uosl::assemble`): Python gets no second wiring. The pure-Python package `uosl` wraps this
//! module (python/uosl/__init__.py).

use std::cell::Cell;
use std::path::PathBuf;
use std::rc::Rc;

use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uosl::assemble::{self, AssembleError, RunOptions};
use uosl::config::{ConfigError as RustConfigError, Scenario};
use uosl::drive::{ControllerKind, Driver};
use uosl::model::State;
use uosl::plant::{CableReport, PlantKind};
use uosl::record::columns::for_run;
use uosl::record::Trajectory;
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

/// Loads and validates a scenario file, with `--set`-style edits `(key, toml_text)` applied
/// first; a bad file is a `ConfigError` naming the file, the field and the reason.
#[pyfunction]
#[pyo3(signature = (path, sets=Vec::new()))]
fn load_scenario(path: PathBuf, sets: Vec<(String, String)>) -> PyResult<PyScenario> {
    Scenario::load_with(&path, &sets)
        .map(|inner| PyScenario { inner })
        .map_err(config_error)
}

/// The estimate as Python sees it: a dict of float64 arrays.
fn estimate_dict<'py>(py: Python<'py>, e: &Estimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "uav_velocity",
        PyArray1::from_slice(py, e.uav_velocity.as_slice()),
    )?;
    d.set_item(
        "uav_position",
        PyArray1::from_slice(py, e.uav_position.as_slice()),
    )?;
    d.set_item("attitude", PyArray1::from_slice(py, e.attitude.as_slice()))?;
    d.set_item(
        "attitude_rates",
        PyArray1::from_slice(py, e.attitude_rates.as_slice()),
    )?;
    d.set_item(
        "swing_angles",
        PyArray1::from_slice(py, e.swing_angles.as_slice()),
    )?;
    d.set_item(
        "swing_rates",
        PyArray1::from_slice(py, e.swing_rates.as_slice()),
    )?;
    d.set_item("cable_distance", e.cable_distance)?;
    Ok(d)
}

/// The reference as Python sees it: a dict of float64 arrays and numbers.
fn reference_dict<'py>(py: Python<'py>, r: &Reference) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "load_velocity",
        PyArray1::from_slice(py, r.load_velocity.as_slice()),
    )?;
    d.set_item(
        "load_acceleration",
        PyArray1::from_slice(py, r.load_acceleration.as_slice()),
    )?;
    d.set_item(
        "load_position",
        r.load_position
            .map(|p| PyArray1::from_slice(py, p.as_slice())),
    )?;
    d.set_item("yaw", r.yaw)?;
    d.set_item("attitude", PyArray1::from_slice(py, r.attitude.as_slice()))?;
    d.set_item("collective", r.collective)?;
    Ok(d)
}

/// A controller written in Python, called at the scenario's controller rate inside the Rust
/// loop: `callable(estimate, reference, t) -> rotor_thrusts` (4 numbers [N]). An exception it
/// raises stops the run and is re-raised by `simulate`.
struct PythonController {
    callable: Py<PyAny>,
    error: Rc<Cell<Option<PyErr>>>,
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
                self.error.set(Some(err));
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
    let o = RunOptions {
        plant: plant_kind(plant, sc)?,
        controller: controller_kind(controller)?,
        ..RunOptions::of(sc)
    };
    if let Some(callable) = python_controller {
        let error = Rc::new(Cell::new(None));
        let c = PythonController {
            callable,
            error: error.clone(),
            ticks: 0,
        };
        let mut run = assemble::run_with_controller(sc, &o, Box::new(c)).map_err(assemble_error)?;
        let mut t = Trajectory::default();
        let result = run.run(&mut t, &mut |_, _| {});
        if let Some(e) = error.take() {
            return Err(e);
        }
        result.map_err(|e| SimulationError::new_err(e.to_string()))?;
        let m = uosl::metrics::run_metrics(&t.samples, &sc.metrics, "python", o.plant.name());
        return columns_and_metrics(py, sc, o.plant, &t.samples, &m);
    }
    let (samples, metrics) = match out {
        Some(dir) => {
            let r = uosl::experiment::run_to_dir(sc, &o, &dir, &mut |_, _| {})
                .map_err(|e| SimulationError::new_err(format!("{e:#}")))?;
            (r.trajectory.samples, r.metrics)
        }
        None => {
            let mut run = assemble::run(sc, &o).map_err(assemble_error)?;
            let mut t = Trajectory::default();
            run.run(&mut t, &mut |_, _| {})
                .map_err(|e| SimulationError::new_err(e.to_string()))?;
            let label = assemble::label(sc, o.controller);
            let m = uosl::metrics::run_metrics(&t.samples, &sc.metrics, &label, o.plant.name());
            (t.samples, m)
        }
    };
    columns_and_metrics(py, sc, o.plant, &samples, &metrics)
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
            Some(v) if !v.is_none() => {
                let p: Vec<f64> = v.extract()?;
                Some(nalgebra::Vector3::new(p[0], p[1], p[2]))
            }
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

/// The thrusts Python asked for, held until the next `step`.
struct Held(Rc<Cell<[f64; 4]>>);

impl Driver for Held {
    fn drive(
        &mut self,
        _k: u64,
        _t: f64,
        _state: &State,
        _cable: Option<CableReport>,
    ) -> ([f64; 4], Option<Command>) {
        (self.0.get(), None)
    }
}

/// One plant of a scenario with its environment (wind, drag, downwash, pushes, motors), stepped
/// from Python one plant step at a time.
#[pyclass(name = "Simulator", module = "uosl", unsendable)]
struct PySimulator {
    scenario: Scenario,
    plant: PlantKind,
    run: Run,
    thrusts: Rc<Cell<[f64; 4]>>,
    steps: u64,
}

impl PySimulator {
    fn build(sc: &Scenario, plant: PlantKind) -> PyResult<(Run, Rc<Cell<[f64; 4]>>)> {
        let timing = uosl::sim::RunTiming::new(sc.duration, sc.dt(), sc.sample)
            .map_err(ConfigError::new_err)?;
        let thrusts = Rc::new(Cell::new([0.0; 4]));
        let run = Run::new(
            assemble::plant(sc, plant).map_err(config_error)?,
            Box::new(Held(thrusts.clone())),
            assemble::environment(sc),
            timing,
        );
        Ok((run, thrusts))
    }
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (scenario, plant=None))]
    fn new(scenario: &PyScenario, plant: Option<&str>) -> PyResult<Self> {
        let sc = scenario.inner.clone();
        let plant = plant_kind(plant, &sc)?;
        let (run, thrusts) = Self::build(&sc, plant)?;
        Ok(Self {
            scenario: sc,
            plant,
            run,
            thrusts,
            steps: 0,
        })
    }

    /// Back to the scenario's initial state; `seed` replaces the scenario's seed (every random
    /// process of the environment derives from it).
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        if let Some(s) = seed {
            self.scenario.seed = s;
        }
        let (run, thrusts) = Self::build(&self.scenario, self.plant)?;
        self.run = run;
        self.thrusts = thrusts;
        self.steps = 0;
        Ok(())
    }

    /// One plant step, held over the step, then through the motors and with the environment's
    /// forces: either `rotor_thrusts` [N] (quad-X numbering), or `collective` thrust [N,
    /// positive up] with `body_torque` [N·m, FRD], mixed by the vehicle's exact allocation.
    #[pyo3(signature = (rotor_thrusts=None, collective=None, body_torque=None))]
    fn step(
        &mut self,
        rotor_thrusts: Option<[f64; 4]>,
        collective: Option<f64>,
        body_torque: Option<[f64; 3]>,
    ) -> PyResult<()> {
        let thrusts = match (rotor_thrusts, collective, body_torque) {
            (Some(f), None, None) => f,
            (None, Some(up), torque) => {
                self.scenario
                    .params
                    .mixer()
                    .thrusts(&uosl_controllers::Wrench {
                        collective: -up,
                        torque: nalgebra::Vector3::from(torque.unwrap_or([0.0; 3])),
                    })
            }
            _ => {
                return Err(PyValueError::new_err(
                    "step: give rotor_thrusts, or collective (with an optional body_torque)",
                ))
            }
        };
        self.thrusts.set(thrusts);
        self.run
            .step()
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
        self.steps += 1;
        Ok(())
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.steps as f64 * self.run.timing.dt
    }

    /// The true state: `q`, `qdot` (8 each: UAV position NED [m], ZYX Euler angles [rad], swing
    /// angles [rad], and their rates), `load_position`, `load_velocity` and `cable_force` (the
    /// cable's force on the load [N], NED, mean over the last step).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.run.plant.as_ref();
        let s = p.state();
        let d = PyDict::new(py);
        d.set_item("q", PyArray1::from_slice(py, s.q.as_slice()))?;
        d.set_item("qdot", PyArray1::from_slice(py, s.qdot.as_slice()))?;
        d.set_item(
            "load_position",
            PyArray1::from_slice(py, p.load_position().as_slice()),
        )?;
        d.set_item(
            "load_velocity",
            PyArray1::from_slice(py, p.load_velocity().as_slice()),
        )?;
        d.set_item(
            "cable_force",
            PyArray1::from_slice(py, p.cable_tension().as_slice()),
        )?;
        Ok(d)
    }
}

/// The extension module.
#[pymodule]
fn _uosl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimulator>()?;
    m.add_class::<PyBuiltin>()?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
