//! Running a scenario end to end: plant + driver + recorders + metrics, into a directory.
//! `uosl simulate` runs one; `uosl compare` runs one per controller and writes the report.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::metrics::{run_metrics, RunMetrics};
use crate::record::rrd::{RrdFile, RrdRecorder, RrdSettings};
use crate::record::{csv::CsvRecorder, ensure_dir, write_atomic};
use crate::scenario::{ControllerKind, PlantKind, Scenario};
use crate::sim::{run, ClosedLoopDriver, OpenLoop, Recorder, RunTiming, Sample, Trajectory};

/// How to run a scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Plant.
    pub plant: PlantKind,
    /// Controller for the whole run instead of the scenario's (and its switch).
    pub controller: Option<ControllerKind>,
    /// Step [s].
    pub dt: f64,
    /// Sample period [s].
    pub sample: f64,
}

impl RunOptions {
    /// The scenario's own settings.
    pub fn of(sc: &Scenario) -> Self {
        Self {
            plant: sc.spec.plant.kind,
            controller: None,
            dt: sc.dt(),
            sample: sc.spec.output.sample,
        }
    }
}

/// A finished run.
pub struct RunOutput {
    /// Who drove it: a controller name, `a_then_b` for a switch, `open_loop`.
    pub label: String,
    /// Every sample.
    pub trajectory: Trajectory,
    /// Its metrics.
    pub metrics: RunMetrics,
    /// The directory it was written to.
    pub dir: PathBuf,
}

/// Sends each sample to several recorders.
struct Tee<'a>(Vec<&'a mut dyn Recorder>);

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

/// Where a run is also recorded for the rerun viewer.
pub struct RrdTarget<'a> {
    /// The file.
    pub file: &'a RrdFile,
    /// The run's root entity path.
    pub root: String,
    /// Rates.
    pub settings: RrdSettings,
}

/// The label of what drives a run.
pub fn label(sc: &Scenario, controller: Option<ControllerKind>) -> String {
    match (&sc.closed_loop, controller) {
        (None, _) => "open_loop".into(),
        (Some(_), Some(k)) => k.name().into(),
        (Some(cl), None) => match cl.spec.switch_to {
            Some(to) => format!("{}_then_{}", cl.spec.kind.name(), to.name()),
            None => cl.spec.kind.name().into(),
        },
    }
}

/// Runs `sc` and writes `dir/trajectory.csv` and `dir/metrics.json`.
pub fn run_to_dir(
    sc: &Scenario,
    o: &RunOptions,
    dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunOutput> {
    run_recorded(sc, o, dir, None, progress)
}

/// [`run_to_dir`], also recording into an `.rrd` when `rrd` is given.
pub fn run_recorded(
    sc: &Scenario,
    o: &RunOptions,
    dir: &Path,
    rrd: Option<RrdTarget<'_>>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunOutput> {
    let timing = RunTiming::new(sc.spec.duration, o.dt, o.sample)
        .map_err(|e| anyhow::anyhow!("sample period: {e}"))?;
    ensure_dir(dir)?;
    let mut plant = sc.build_plant(o.plant)?;
    let mut csv = CsvRecorder::create(&dir.join("trajectory.csv"))?;
    let mut traj = Trajectory::default();
    let mut rrd_rec = rrd.map(|r| RrdRecorder::new(r.file, &r.root, &sc.params, r.settings));
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut csv, &mut traj];
    if let Some(r) = rrd_rec.as_mut() {
        recorders.push(r);
    }
    let mut tee = Tee(recorders);
    let label = label(sc, o.controller);
    let what = || {
        format!(
            "simulating {} ({label} on {})",
            sc.file.display(),
            o.plant.name()
        )
    };
    let mut open;
    let mut closed;
    let driver: &mut dyn crate::sim::Driver = match &sc.closed_loop {
        None => {
            if o.controller.is_some() {
                anyhow::bail!(
                    "{}: an open-loop scenario has no controller to replace",
                    sc.file.display()
                );
            }
            open = OpenLoop {
                params: sc.params.clone(),
                inputs: sc.inputs.clone(),
                dt: o.dt,
            };
            &mut open
        }
        Some(cl) => {
            let every = cl
                .control_every(o.dt)
                .map_err(|e| anyhow::anyhow!("{}: {e}", sc.file.display()))?;
            closed = ClosedLoopDriver::new(
                cl.build(&sc.params, o.controller),
                cl.reference.clone(),
                every,
                o.dt,
            );
            closed.sensors = sc.sensors();
            &mut closed
        }
    };
    run(
        plant.as_mut(),
        driver,
        &mut sc.environment(),
        &timing,
        &mut tee,
        progress,
    )
    .with_context(what)?;
    drop(tee);
    csv.finish()?;
    if let Some(r) = rrd_rec {
        r.finish().context("recording the .rrd")?;
    }
    let metrics = run_metrics(&traj.samples, &sc.spec.metrics, &label, o.plant.name());
    write_atomic(
        &dir.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?.as_bytes(),
    )?;
    Ok(RunOutput {
        label,
        trajectory: traj,
        metrics,
        dir: dir.to_path_buf(),
    })
}

/// `metrics.json` of a comparison.
#[derive(Serialize)]
struct CompareJson<'a> {
    scenario: &'a str,
    plant: &'a str,
    runs: Vec<&'a RunMetrics>,
}

/// Writes `report.md` (a table in the layout of the paper's Table II, the paper's figures
/// beside ours) and `metrics.json` for several runs of one scenario.
pub fn write_report(
    sc: &Scenario,
    plant: PlantKind,
    runs: &[RunOutput],
    dir: &Path,
) -> Result<String> {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "# {}: {}\n", sc.name(), sc.spec.description);
    let _ = writeln!(
        s,
        "Plant: {}, dt = {} ms, {} s. Paper figures (where the paper reports one) beside ours.\n",
        plant.name(),
        sc.dt() * 1e3,
        sc.spec.duration
    );
    let mut header = String::from("| metric | value |");
    let mut rule = String::from("|---|---|");
    for r in runs {
        let _ = write!(header, " {} (ours) | {} (paper) |", r.label, r.label);
        rule.push_str("---|---|");
    }
    let _ = writeln!(s, "{header}\n{rule}");
    let fmt = |v: Option<f64>| match v {
        Some(x) if x.is_finite() => format!("{x:.4}"),
        Some(_) => "n/a".to_string(),
        None => "".to_string(),
    };
    for (i, spec) in sc.spec.metrics.iter().enumerate() {
        let names: Vec<&'static str> = runs
            .first()
            .map(|r| r.metrics.metrics[i].values.keys().copied().collect())
            .unwrap_or_default();
        for name in names {
            let _ = write!(s, "| {} [{}] | {name} |", spec.name, spec.signal.unit());
            for r in runs {
                let ours = r.metrics.metrics[i].values.get(name).copied();
                let paper = spec.paper.get(&r.label).and_then(|m| m.get(name)).copied();
                let _ = write!(s, " {} | {} |", fmt(ours), fmt(paper));
            }
            s.push('\n');
        }
    }
    type Row = (&'static str, fn(&RunMetrics) -> f64);
    let rows: [Row; 3] = [
        ("swing RMS α [deg]", |m| m.swing_rms_alpha_deg),
        ("swing RMS β [deg]", |m| m.swing_rms_beta_deg),
        ("max tilt [deg]", |m| m.max_tilt_deg),
    ];
    for (name, f) in rows {
        let _ = write!(s, "| {name} | whole run |");
        for r in runs {
            let _ = write!(s, " {} | |", fmt(Some(f(&r.metrics))));
        }
        s.push('\n');
    }
    write_atomic(&dir.join("report.md"), s.as_bytes())?;
    let json = CompareJson {
        scenario: sc.name(),
        plant: plant.name(),
        runs: runs.iter().map(|r| &r.metrics).collect(),
    };
    write_atomic(
        &dir.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    Ok(s)
}

/// A scenario's loop advanced one step at a time, with nothing recorded: what the benchmarks
/// and `uosl bench` time (controller + sensors + motors + disturbances + plant).
pub struct Stepper {
    plant: Box<dyn crate::plant::Plant>,
    driver: Box<dyn crate::sim::Driver>,
    env: crate::sim::Environment,
    input: crate::plant::PlantInput,
    k: u64,
    dt: f64,
}

impl Stepper {
    /// The loop of `sc` on `plant` (its controller, or `controller` instead; or its open-loop
    /// inputs), with its sensors, motors and disturbances.
    pub fn new(
        sc: &Scenario,
        plant: PlantKind,
        controller: Option<ControllerKind>,
    ) -> Result<Self> {
        let driver: Box<dyn crate::sim::Driver> = match &sc.closed_loop {
            Some(cl) => {
                let every = cl
                    .control_every(sc.dt())
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                let mut d = ClosedLoopDriver::new(
                    cl.build(&sc.params, controller),
                    cl.reference.clone(),
                    every,
                    sc.dt(),
                );
                d.sensors = sc.sensors();
                Box::new(d)
            }
            None => Box::new(OpenLoop {
                params: sc.params.clone(),
                inputs: sc.inputs.clone(),
                dt: sc.dt(),
            }),
        };
        Ok(Self {
            plant: sc.build_plant(plant)?,
            driver,
            env: sc.environment(),
            input: Default::default(),
            k: 0,
            dt: sc.dt(),
        })
    }

    /// One step of the whole loop.
    pub fn step(&mut self) -> Result<(), crate::plant::PlantError> {
        crate::sim::prepare(
            self.plant.as_ref(),
            self.driver.as_mut(),
            &mut self.env,
            &mut self.input,
            self.k,
            self.dt,
        );
        self.plant.step(&self.input, self.dt)?;
        self.k += 1;
        Ok(())
    }
}

/// One row of `uosl bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// Scenario name.
    pub scenario: String,
    /// Plant.
    pub plant: String,
    /// Steps timed per pass.
    pub steps: u64,
    /// Passes timed (the figures are their median).
    pub passes: usize,
    /// Steps per second (wall).
    pub steps_per_s: f64,
    /// Wall time per step [µs].
    pub us_per_step: f64,
    /// Simulated time / wall time.
    pub real_time_factor: f64,
    /// For rapier rows: µs/step over that of the rapier cable world alone, measured in the
    /// same run ([`bench_engine_reference`]).
    pub vs_engine: Option<f64>,
    /// Why it did not run, when it did not.
    pub skipped: Option<String>,
}

/// At least this many passes per row...
const BENCH_MIN_PASSES: usize = 5;
/// ...and at least this much timed wall [s], so that a burst of load on a shared machine
/// moves the median of a short scenario no more than it moves a long one's.
const BENCH_MIN_WALL_S: f64 = 0.5;
/// Cap on the passes of a very short scenario.
const BENCH_MAX_PASSES: usize = 200;

impl BenchRow {
    fn new(scenario: &str, plant: &str, steps: u64) -> Self {
        Self {
            scenario: scenario.into(),
            plant: plant.into(),
            steps,
            passes: 0,
            steps_per_s: f64::NAN,
            us_per_step: f64::NAN,
            real_time_factor: f64::NAN,
            vs_engine: None,
            skipped: None,
        }
    }

    /// Times `pass` (one pass of `steps` steps of `dt` [s], returning its wall time [s])
    /// until both minimums are met, and fills the row from the median pass.
    fn time_passes(mut self, dt: f64, mut pass: impl FnMut() -> Result<f64, String>) -> Self {
        let mut times = Vec::new();
        while times.len() < BENCH_MIN_PASSES
            || (times.iter().sum::<f64>() < BENCH_MIN_WALL_S && times.len() < BENCH_MAX_PASSES)
        {
            match pass() {
                Ok(t) => times.push(t),
                Err(why) => {
                    self.skipped = Some(why);
                    return self;
                }
            }
        }
        times.sort_by(f64::total_cmp);
        let wall = times[times.len() / 2];
        self.passes = times.len();
        self.steps_per_s = self.steps as f64 / wall;
        self.us_per_step = wall * 1e6 / self.steps as f64;
        self.real_time_factor = self.steps as f64 * dt / wall;
        self
    }
}

/// Times `sc`'s whole loop (nothing recorded) on `plant` over its duration: the median of at
/// least 5 passes and 0.5 s of timed wall, each pass from a fresh start.
pub fn bench(sc: &Scenario, plant: PlantKind) -> BenchRow {
    let steps = (sc.spec.duration / sc.dt()).round() as u64;
    let row = BenchRow::new(sc.name(), plant.name(), steps);
    row.time_passes(sc.dt(), || {
        let mut s = Stepper::new(sc, plant, None).map_err(|e| format!("{e:#}"))?;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            s.step().map_err(|e| e.to_string())?;
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}

/// The same-run reference for the rapier rows: the rapier cable world alone (the UAV, the
/// load and the cable joint with the default solver settings, stepping a trimmed hover at 1 ms)
/// with none of our force application, state reading, controller or disturbances.
pub fn bench_engine_reference(steps: u64) -> BenchRow {
    use crate::plant::{RapierOptions, RapierPlant};
    let p = crate::model::Params::paper();
    let (s0, input) = crate::sim::trimmed_hover(&p, 10.0);
    let row = BenchRow::new("(rapier cable world alone)", "rapier", steps);
    row.time_passes(1e-3, || {
        let mut plant = RapierPlant::new(p.clone(), s0, RapierOptions::default());
        // One full plant step sets the hover's forces (they persist in the engine).
        crate::plant::Plant::step(&mut plant, &input, 1e-3).map_err(|e| e.to_string())?;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            plant.engine_step_only();
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}
