//! Running a scenario end to end: plant + driver + recorders + metrics, into a directory.
//! `uosl simulate` runs one; `uosl compare` runs one per controller and writes the report.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::assemble::{self, label, RunOptions};
use crate::config::Scenario;
use crate::metrics::contact::ContactLog;
use crate::metrics::{run_metrics, RunMetrics};
use crate::plant::PlantKind;
use crate::record::plots::PlotRun;
use crate::record::rrd::{RrdFile, RrdRecorder, RrdSettings};
use crate::record::{csv::CsvRecorder, ensure_dir, write_atomic, Recorder, Tee, Trajectory};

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

/// Where a run is also recorded for the rerun viewer.
pub struct RrdTarget<'a> {
    /// The file.
    pub file: &'a RrdFile,
    /// The run's root entity path.
    pub root: String,
    /// Rates.
    pub settings: RrdSettings,
}

/// Runs `run` (of `sc` on `plant`) to its end in memory: its samples and its metrics, labelled
/// `label`, with the contact metrics of a run with contact (which listen to every step).
pub fn run_in_memory(
    sc: &Scenario,
    plant: PlantKind,
    run: &mut crate::sim::Run,
    label: &str,
) -> Result<(Trajectory, RunMetrics), crate::sim::SimError> {
    let mut traj = Trajectory::default();
    let mut contact_log = assemble::has_contact(sc, plant).then(ContactLog::default);
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut traj];
    if let Some(c) = contact_log.as_mut() {
        recorders.push(c);
    }
    run.run(&mut Tee(recorders), &mut |_, _| {})?;
    let mut metrics = run_metrics(&traj.samples, &sc.metrics, label, plant.name());
    metrics.controller_model = assemble::model_record(sc);
    metrics.contact = contact_log.map(|c| c.metrics());
    Ok((traj, metrics))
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
    let mut run = assemble::run(sc, o)?;
    ensure_dir(dir)?;
    let columns = crate::record::columns::for_run(assemble::run_kind(sc, o.plant));
    let columns_written = columns.clone();
    let mut csv = CsvRecorder::create_with(&dir.join("trajectory.csv"), columns.clone())?;
    let mut traj = Trajectory::default();
    let mut rrd_rec = rrd.map(|r| rrd_recorder(sc, o.plant, &r));
    let mut contact_log = assemble::has_contact(sc, o.plant).then(ContactLog::default);
    let mut recorders: Vec<&mut dyn Recorder> = vec![&mut csv, &mut traj];
    if let Some(r) = rrd_rec.as_mut() {
        recorders.push(r);
    }
    if let Some(c) = contact_log.as_mut() {
        recorders.push(c);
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
    run.run(&mut tee, progress).with_context(what)?;
    drop(tee);
    csv.finish()?;
    if let Some(r) = rrd_rec {
        r.finish().context("recording the .rrd")?;
    }
    let metrics = write_metrics(
        sc,
        o.plant,
        &label,
        &traj.samples,
        &columns_written,
        contact_log.map(|c| c.metrics()),
        dir,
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
    let _ = writeln!(s, "# {}: {}\n", sc.name, sc.description);
    let _ = writeln!(
        s,
        "Plant: {}, dt = {} ms, {} s. Paper figures (where the paper reports one) beside ours.\n",
        plant.name(),
        sc.dt() * 1e3,
        sc.duration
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
    for (i, spec) in sc.metrics.iter().enumerate() {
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
        scenario: &sc.name,
        plant: plant.name(),
        runs: runs.iter().map(|r| &r.metrics).collect(),
    };
    write_atomic(
        &dir.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    Ok(s)
}

/// The scenario's metric windows for the figures, each labelled with the metric's name and the
/// paper's figures for it (the proposed controller's), where the paper reports them.
pub fn plot_windows(sc: &Scenario) -> Vec<crate::record::plots::Window> {
    sc.metrics
        .iter()
        .map(|m| {
            let signal = serde_json::to_value(m.signal)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let paper = m
                .paper
                .get("proposed")
                .map(|vals| {
                    vals.iter()
                        .map(|(k, v)| format!("{k} {v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .filter(|s| !s.is_empty());
            crate::record::plots::Window {
                t_start: m.t_start,
                t_end: m.t_end,
                signal,
                label: match paper {
                    Some(p) => format!("{} (paper: {p})", m.name),
                    None => m.name.clone(),
                },
            }
        })
        .collect()
}

/// Which of the paper's figures `sc` corresponds to: the roll bench (E2), attitude tracking with
/// the outer loops off (E1), or a flight (E3/E4); none in open loop.
pub fn paper_layout(sc: &Scenario) -> Option<crate::record::plots::PaperLayout> {
    use crate::record::plots::PaperLayout;
    let cl = sc.closed_loop()?;
    Some(if sc.plant.roll_bench {
        PaperLayout::RollBench
    } else if !cl.options.outer_loops {
        PaperLayout::Attitude
    } else {
        PaperLayout::Flight
    })
}

impl RunOutput {
    /// This run as the figures see it.
    pub fn plot_run(&self) -> PlotRun<'_> {
        PlotRun {
            label: &self.label,
            samples: &self.trajectory.samples,
        }
    }
}

/// A finished team run.
pub struct TeamOutput {
    /// Who drove it.
    pub label: String,
    /// Every sample.
    pub samples: Vec<crate::record::TeamSample>,
    /// Its metrics.
    pub metrics: crate::metrics::team::TeamMetrics,
}

/// Runs the team scenario `sc` and writes `dir/trajectory.csv` and `dir/metrics.json`
/// (docs/team.md 7).
///
/// With `rrd`, every vehicle is also recorded under its own root `vehicle{i}` of that file
/// (`team_roots`): its UAV, its cable to the shared load, the load, their trails.
pub fn run_team_to_dir(
    sc: &Scenario,
    o: &RunOptions,
    dir: &Path,
    rrd: Option<(&RrdFile, RrdSettings)>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<TeamOutput> {
    let mut run = assemble::team_run(sc, o)?;
    let label = run.driver.label();
    let mut recording = TeamRecording::new(sc, rrd)?;
    let what = || {
        format!(
            "simulating {} ({label} team on {})",
            sc.file.display(),
            o.plant.name()
        )
    };
    run.run(&mut |s| recording.record(s), progress)
        .with_context(what)?;
    recording.finish(sc, o.plant, &label, dir)
}

/// A team run's recorders as `uosl simulate` has them: its samples, and in an `.rrd` one scene
/// per vehicle.
pub struct TeamRecording {
    samples: Vec<crate::record::TeamSample>,
    scenes: Vec<RrdRecorder>,
}

impl TeamRecording {
    /// The recorders of the team scenario `sc`, its scenes into `rrd` when given.
    pub fn new(sc: &Scenario, rrd: Option<(&RrdFile, RrdSettings)>) -> Result<Self> {
        let team = sc.team.as_ref().context("a team scenario")?;
        let columns = crate::record::columns::for_run(crate::record::columns::RunKind {
            closed_loop: true,
            position_reference: sc.closed_loop().is_some_and(|c| c.position_reference()),
            ..Default::default()
        });
        let scenes = match rrd {
            Some((file, settings)) => team_roots(team.params.len())
                .iter()
                .zip(&team.params.vehicles)
                .enumerate()
                .map(|(i, (root, v))| {
                    let mut p = v.clone();
                    p.load_mass = team.params.load_mass;
                    // A rigid load is drawn as its shape, its cable to this vehicle's attachment.
                    if let Some((shape, rigid)) = &team.rigid_load {
                        p.shapes.load = *shape;
                        p.form.rigid_load = Some(crate::model::RigidLoad {
                            inertia: rigid.inertia,
                            attachment: rigid.attachments[i],
                        });
                    }
                    RrdRecorder::with_columns(file, root, &p, settings, columns.clone())
                })
                .collect(),
            None => Vec::new(),
        };
        Ok(Self {
            samples: Vec::new(),
            scenes,
        })
    }

    /// Takes one sample.
    pub fn record(&mut self, s: crate::record::TeamSample) -> Result<()> {
        for (i, scene) in self.scenes.iter_mut().enumerate() {
            scene.record(&s.vehicle(i))?;
        }
        self.samples.push(s);
        Ok(())
    }

    /// Finishes the scenes and writes `dir/trajectory.csv` and `dir/metrics.json` (labelled
    /// `label`).
    pub fn finish(
        self,
        sc: &Scenario,
        plant: PlantKind,
        label: &str,
        dir: &Path,
    ) -> Result<TeamOutput> {
        for scene in self.scenes {
            scene.finish().context("recording the .rrd")?;
        }
        let samples = self.samples;
        ensure_dir(dir)?;
        crate::record::write_team_csv(&dir.join("trajectory.csv"), &samples)?;
        let metrics = team_metrics_of(sc, plant, label, &samples);
        write_atomic(
            &dir.join("metrics.json"),
            serde_json::to_string_pretty(&metrics)?.as_bytes(),
        )?;
        Ok(TeamOutput {
            label: label.to_string(),
            samples,
            metrics,
        })
    }
}

/// The `.rrd` roots of a team of `n`: `vehicle0`, `vehicle1`, …
pub fn team_roots(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("vehicle{i}")).collect()
}

/// A private directory of a stepped run's `.rrd` until it is written where asked (removed
/// when dropped).
struct Scratch(PathBuf);

impl Scratch {
    /// A new empty directory under the system's temporary one.
    fn new() -> Result<Self> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "uosl-recording-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Self(dir))
    }

    /// The scenario's `.rrd` (its `[record]` settings) with these run roots, in here.
    fn rrd(&self, sc: &Scenario, roots: &[String]) -> Result<RrdFile> {
        RrdFile::create_at(
            &self.0.join("run.rrd"),
            &format!("uosl-{}", sc.name),
            roots,
            sc.record.open_at_end,
        )
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Finishes `file` and copies it to `dest` (through a partial file renamed into place, so a
/// failure leaves no half-written `.rrd`).
fn place_rrd(file: RrdFile, dest: &Path) -> Result<()> {
    let done = file.finish()?;
    let partial = crate::record::partial_path(dest)?;
    let copied = std::fs::copy(&done, &partial)
        .with_context(|| format!("cannot write {}", partial.display()))
        .and_then(|_| crate::record::rename_into_place(&partial, dest));
    if copied.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    copied
}

/// What `uosl simulate` records of a run, for a run stepped from outside (`uosl.Simulator`
/// with `record=True`, the ROS node's `--out`): its samples, its contact log where it has
/// contact, and its `.rrd` where the scenario asks for one (`[record] rrd`), written into a
/// private scratch directory until [`SteppedRecording::write`] places it. Hand it every step
/// ([`crate::sim::Run::step_recorded`]); it wants what the CLI's recorders want.
pub struct SteppedRecording {
    trajectory: Trajectory,
    contact: Option<ContactLog>,
    /// The recorder before its file: the recorder's worker sends into the file's stream.
    rrd: Option<(RrdRecorder, RrdFile)>,
    _scratch: Option<Scratch>,
}

impl SteppedRecording {
    /// The recorders of `sc` on `plant` as `uosl simulate` has them (its `.rrd` under the root
    /// `root`, the CLI's run label).
    pub fn new(sc: &Scenario, plant: PlantKind, root: &str) -> Result<Self> {
        let mut out = Self {
            trajectory: Trajectory::default(),
            contact: assemble::has_contact(sc, plant).then(ContactLog::default),
            rrd: None,
            _scratch: None,
        };
        if sc.record.rrd {
            let scratch = Scratch::new()?;
            let file = scratch.rrd(sc, &[root.to_string()])?;
            let target = RrdTarget {
                file: &file,
                root: root.to_string(),
                settings: assemble::rrd_settings(sc),
            };
            let recorder = rrd_recorder(sc, plant, &target);
            out.rrd = Some((recorder, file));
            out._scratch = Some(scratch);
        }
        Ok(out)
    }

    /// Writes the run into `dir` as [`run_recorded`] does: `trajectory.csv`, `metrics.json`
    /// (labelled `label`), the `.rrd` where asked (at `rrd`, as `uosl simulate --rrd` places
    /// it, else `dir/run.rrd`) and `plots/` where asked. Once: the `.rrd` is finished by the
    /// first call, and a second call writes none.
    pub fn write(
        &mut self,
        sc: &Scenario,
        plant: PlantKind,
        label: &str,
        dir: &Path,
        rrd: Option<&Path>,
    ) -> Result<()> {
        ensure_dir(dir)?;
        let columns = crate::record::columns::for_run(assemble::run_kind(sc, plant));
        let mut csv = CsvRecorder::create_with(&dir.join("trajectory.csv"), columns.clone())?;
        for s in &self.trajectory.samples {
            csv.record(s)?;
        }
        csv.finish()?;
        let samples = &self.trajectory.samples;
        let contact = self.contact.as_ref().map(ContactLog::metrics);
        write_metrics(sc, plant, label, samples, &columns, contact, dir)?;
        if let Some((recorder, file)) = self.rrd.take() {
            recorder.finish().context("recording the .rrd")?;
            place_rrd(file, rrd.unwrap_or(&dir.join("run.rrd")))?;
        }
        if sc.record.plots {
            crate::record::plots::write_run_plots(
                &dir.join("plots"),
                &[PlotRun { label, samples }],
                &plot_windows(sc),
                paper_layout(sc),
            )?;
        }
        Ok(())
    }
}

impl Recorder for SteppedRecording {
    fn record(&mut self, sample: &crate::record::Sample) -> Result<()> {
        self.trajectory.record(sample)?;
        if let Some(c) = self.contact.as_mut() {
            c.record(sample)?;
        }
        if let Some((r, _)) = self.rrd.as_mut() {
            r.record(sample)?;
        }
        Ok(())
    }

    fn wants(&self, step: u64, time: f64) -> bool {
        self.contact.as_ref().is_some_and(|c| c.wants(step, time))
            || self.rrd.as_ref().is_some_and(|(r, _)| r.wants(step, time))
    }
}

/// [`SteppedRecording`] for a team (`uosl.Simulator` of a team with `record=True`): what
/// `uosl simulate` writes of one.
pub struct SteppedTeamRecording {
    /// `None` once written.
    recording: Option<TeamRecording>,
    file: Option<RrdFile>,
    _scratch: Option<Scratch>,
}

impl SteppedTeamRecording {
    /// The recorders of the team scenario `sc` as `uosl simulate` has them.
    pub fn new(sc: &Scenario) -> Result<Self> {
        let team = sc.team.as_ref().context("a team scenario")?;
        let (file, scratch) = if sc.record.rrd {
            let scratch = Scratch::new()?;
            (
                Some(scratch.rrd(sc, &team_roots(team.params.len()))?),
                Some(scratch),
            )
        } else {
            (None, None)
        };
        let recording =
            TeamRecording::new(sc, file.as_ref().map(|f| (f, assemble::rrd_settings(sc))))?;
        Ok(Self {
            recording: Some(recording),
            file,
            _scratch: scratch,
        })
    }

    /// Takes one sample.
    pub fn record(&mut self, s: crate::record::TeamSample) -> Result<()> {
        self.recording
            .as_mut()
            .context("the recording was written")?
            .record(s)
    }

    /// Writes the run into `dir` as `uosl simulate` writes a team's: `trajectory.csv`,
    /// `metrics.json` (labelled `label`), the `.rrd` (at `rrd`, else `dir/run.rrd`) and
    /// `plots/` where asked. Once.
    pub fn write(
        &mut self,
        sc: &Scenario,
        plant: PlantKind,
        label: &str,
        dir: &Path,
        rrd: Option<&Path>,
    ) -> Result<()> {
        let recording = self.recording.take().context("the recording was written")?;
        let out = recording.finish(sc, plant, label, dir)?;
        if let Some(file) = self.file.take() {
            place_rrd(file, rrd.unwrap_or(&dir.join("run.rrd")))?;
        }
        if sc.record.plots {
            crate::record::plots::write_team_plots(&dir.join("plots"), &out.samples)?;
        }
        Ok(())
    }
}

/// The `.rrd` recorder of a run of `sc` on `plant` into `target`.
fn rrd_recorder(sc: &Scenario, plant: PlantKind, target: &RrdTarget<'_>) -> RrdRecorder {
    let columns = crate::record::columns::for_run(assemble::run_kind(sc, plant));
    RrdRecorder::with_columns(
        target.file,
        &target.root,
        &sc.params,
        target.settings,
        columns,
    )
    .with_wake(assemble::downwash(sc), &sc.params)
    .with_contact(assemble::has_contact(sc, plant).then(|| sc.terrain.clone()))
}

/// A run's metrics (with its controller model, its contact metrics if it has contact, and the
/// names of its CSV columns), written to `dir/metrics.json`.
fn write_metrics(
    sc: &Scenario,
    plant: PlantKind,
    label: &str,
    samples: &[crate::record::Sample],
    columns: &[&'static crate::record::columns::Column],
    contact: Option<crate::metrics::contact::ContactMetrics>,
    dir: &Path,
) -> Result<RunMetrics> {
    let mut metrics = run_metrics(samples, &sc.metrics, label, plant.name());
    metrics.controller_model = assemble::model_record(sc);
    metrics.contact = contact;
    metrics.columns = std::iter::once("t")
        .chain(columns.iter().map(|c| c.csv))
        .map(str::to_string)
        .collect();
    write_atomic(
        &dir.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?.as_bytes(),
    )?;
    Ok(metrics)
}

/// The team metrics of `samples` of `sc` on `plant`, driven by `label`, each vehicle's rotors
/// against its own limit.
pub fn team_metrics_of(
    sc: &Scenario,
    plant: PlantKind,
    label: &str,
    samples: &[crate::record::TeamSample],
) -> crate::metrics::team::TeamMetrics {
    let limits: Vec<f64> = sc
        .team
        .iter()
        .flat_map(|t| t.params.vehicles.iter().map(|v| v.max_rotor_thrust))
        .collect();
    crate::metrics::team::team_metrics(samples, label, plant.name(), &limits)
}
