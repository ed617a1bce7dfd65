//! Monte Carlo sweeps and grids over scenario fields, run in parallel (rayon), seeded and
//! shardable, with one row of metrics per run in `results.csv` and a `summary.md`.
//!
//! Determinism: every run's scenario (its varied fields and its seed) is a function of the
//! sweep file and the run index only, runs share nothing, and rows are written in index order,
//! so the same sweep gives the same bytes for any thread count, any sharding, and any number of
//! interruptions resumed with `--resume`.
//!
//! Jobs are generated lazily from their index (a sweep of a million runs allocates nothing up
//! front) and run in memory: only their rows are kept. Each finished row is appended to a
//! journal beside the output (`.NAME.sweep-journal/`), so a killed sweep continues where it
//! stopped.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assemble::{self, RunOptions};
use crate::config::{Scenario, Sweep, SweepMode, VaryKind};
use crate::drive::ControllerKind;
use crate::record::write_atomic;

/// One simulation of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// Run index (a draw or a grid point).
    pub run: usize,
    /// Controller.
    pub controller: Option<ControllerKind>,
    /// The run's seed.
    pub seed: u64,
    /// Field → value (TOML text), in `vary` order.
    pub values: Vec<(String, String)>,
}

/// One row of `results.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Run index.
    pub run: usize,
    /// Controller label.
    pub controller: String,
    /// Seed.
    pub seed: u64,
    /// Varied values (TOML text).
    pub values: Vec<(String, String)>,
    /// Finished within the bounds.
    pub success: bool,
    /// Why not (one line).
    pub reason: String,
    /// Metric name → value (`None`: undefined, e.g. a step that never settled).
    pub metrics: Vec<(String, Option<f64>)>,
}

fn fnum(x: f64) -> String {
    // Deterministic and compact: shortest round-trip form.
    format!("{x}")
}

/// The run seed of run `run` of a sweep seeded `seed`: every u64 is valid (it is set on the
/// scenario directly, never written back through the TOML).
pub fn run_seed(seed: u64, run: usize) -> u64 {
    seed.wrapping_add(1)
        .wrapping_mul(6364136223846793005)
        .wrapping_add(run as u64)
}

/// Number of runs (draws or grid points) of `sweep`, checked against its `max_jobs` before
/// anything is allocated.
pub fn points(sweep: &Sweep) -> Result<u64, String> {
    let n = match sweep.mode {
        SweepMode::Random => sweep.runs as u64,
        SweepMode::Grid => sweep
            .vary
            .iter()
            .try_fold(1u64, |n, v| match &v.kind {
                VaryKind::Values(vals) => n.checked_mul(vals.len() as u64),
                _ => Some(n),
            })
            .ok_or("the grid has more points than fit in 64 bits")?,
        SweepMode::OneAtATime => sweep.vary.iter().fold(1u64, |n, v| match &v.kind {
            VaryKind::Values(vals) => n.saturating_add(vals.len() as u64),
            _ => n,
        }),
    };
    let jobs = n.saturating_mul(sweep.controllers.len().max(1) as u64);
    if jobs > sweep.max_jobs {
        return Err(format!(
            "{n} runs × {} controllers = {jobs} simulations, more than max_jobs = {} (raise it in the sweep file if you mean it)",
            sweep.controllers.len().max(1),
            sweep.max_jobs
        ));
    }
    Ok(n)
}

/// Job `index` of `sweep` (in run-then-controller order), computed from the index alone.
pub fn job(sweep: &Sweep, index: u64) -> Job {
    let per_run = sweep.controllers.len().max(1) as u64;
    let run = (index / per_run) as usize;
    let controller = sweep.controllers.get((index % per_run) as usize).copied();
    let values = match sweep.mode {
        SweepMode::Random => {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                sweep.seed ^ (run as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            sweep
                .vary
                .iter()
                .map(|v| {
                    let text = match &v.kind {
                        VaryKind::Uniform([lo, hi]) => fnum(lo + (hi - lo) * rng.random::<f64>()),
                        VaryKind::Norm {
                            range: [lo, hi],
                            direction,
                        } => {
                            let n = nalgebra::Vector3::from(*direction).normalize()
                                * (lo + (hi - lo) * rng.random::<f64>());
                            format!("[{}, {}, {}]", fnum(n.x), fnum(n.y), fnum(n.z))
                        }
                        VaryKind::Values(vals) => vals[rng.random_range(0..vals.len())].clone(),
                    };
                    (v.field.clone(), text)
                })
                .collect()
        }
        SweepMode::Grid => {
            // The first varied field changes slowest, the last fastest.
            let mut rest = run;
            let mut values: Vec<(String, String)> = sweep
                .vary
                .iter()
                .rev()
                .map(|v| {
                    let VaryKind::Values(vals) = &v.kind else {
                        unreachable!("a grid varies values lists only (checked on load)")
                    };
                    let x = vals[rest % vals.len()].clone();
                    rest /= vals.len();
                    (v.field.clone(), x)
                })
                .collect();
            values.reverse();
            values
        }
        SweepMode::OneAtATime => {
            // Run 0 is the scenario as written; then each field's values in turn. A field at
            // the scenario's own value has an empty text (nothing is set).
            let mut at = run;
            sweep
                .vary
                .iter()
                .map(|v| {
                    let VaryKind::Values(vals) = &v.kind else {
                        unreachable!("a one-at-a-time sweep varies values lists only (checked)")
                    };
                    let text = match at {
                        0 => String::new(),
                        i if i <= vals.len() => {
                            at = 0;
                            vals[i - 1].clone()
                        }
                        i => {
                            at = i - vals.len();
                            String::new()
                        }
                    };
                    (v.field.clone(), text)
                })
                .collect()
        }
    };
    Job {
        run,
        controller,
        seed: run_seed(sweep.seed, run),
        values,
    }
}

/// `K/N` of `--shard`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N"))?;
        let (index, count): (usize, usize) = (
            k.trim()
                .parse()
                .map_err(|_| format!("`{k}` is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("`{n}` is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("`{s}`: need 0 <= K < N"));
        }
        Ok(Self { index, count })
    }
}

/// Runs one job in memory: its scenario (the sweep's fields, the job's values, its seed), the
/// whole loop with nothing written, and its metrics. `keep` writes the run's trajectory and
/// metrics into that directory too.
/// Runs job `index` of `sweep` alone (what a distributed executor runs per task, e.g. the
/// Python package's `uosl.sweep`): the same row as [`run`] gives it.
pub fn run_one(sweep: &Sweep, index: u64) -> Row {
    run_job(sweep, &job(sweep, index), None, &AtomicU64::new(0))
}

fn run_job(sweep: &Sweep, job: &Job, keep: Option<&Path>, stepping_ns: &AtomicU64) -> Row {
    let mut sets: Vec<(String, String)> = sweep.set.clone();
    // An empty value is the scenario's own (a one-at-a-time sweep's other fields).
    sets.extend(job.values.iter().filter(|(_, v)| !v.is_empty()).cloned());
    let label = job
        .controller
        .map(|c| c.name().to_string())
        .unwrap_or_else(|| "scenario".into());
    // One line, whatever the error chain says: rows are CSV records.
    let one_line = |s: String| s.lines().map(str::trim).collect::<Vec<_>>().join("; ");
    let fail = |reason: String| Row {
        run: job.run,
        controller: label.clone(),
        seed: job.seed,
        values: job.values.clone(),
        success: false,
        reason: one_line(reason),
        metrics: Vec::new(),
    };
    let mut sc = match Scenario::load_with(&sweep.scenario, &sets) {
        Ok(sc) => sc,
        Err(e) => return fail(format!("{e}")),
    };
    sc.seed = job.seed;
    sc.record.plots = false;
    sc.record.rrd = false;
    let mut o = RunOptions {
        controller: job.controller,
        ..RunOptions::of(&sc)
    };
    if let Some(p) = sweep.plant {
        o.plant = p;
    }
    let label = assemble::label(&sc, o.controller);
    let result = match keep {
        Some(dir) => {
            let dir = dir.join(format!("{}-{label}", job.run));
            crate::experiment::run_to_dir(&sc, &o, &dir, &mut |_, _| {})
                .map(|out| (out.trajectory, out.metrics))
        }
        None => assemble::run(&sc, &o)
            .map_err(anyhow::Error::from)
            .and_then(|mut run| {
                let t0 = std::time::Instant::now();
                let out = crate::experiment::run_in_memory(&sc, o.plant, &mut run, &label)?;
                stepping_ns.fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
                Ok(out)
            }),
    };
    let (traj, m) = match result {
        Ok(x) => x,
        Err(e) => {
            return Row {
                controller: label.clone(),
                ..fail(format!("{e:#}"))
            }
        }
    };
    let max_swing = traj
        .samples
        .iter()
        .map(|s| s.state.swing_angles().amax().to_degrees())
        .fold(0.0, f64::max);
    let defined = |x: f64| x.is_finite().then_some(x);
    let mut metrics = vec![
        (
            "swing_rms_alpha_deg".to_string(),
            defined(m.swing_rms_alpha_deg),
        ),
        (
            "swing_rms_beta_deg".to_string(),
            defined(m.swing_rms_beta_deg),
        ),
        ("max_swing_deg".to_string(), defined(max_swing)),
        ("max_tilt_deg".to_string(), defined(m.max_tilt_deg)),
    ];
    for mv in &m.metrics {
        for (k, v) in &mv.values {
            metrics.push((
                format!("{}.{k}", mv.name.replace([' ', ','], "_")),
                defined(*v),
            ));
        }
    }
    // The paper's model's error against this run (docs/model_form.md 5): its paper twin
    // flown the same way, in memory.
    if sweep.against_paper_model {
        let twin = crate::model_form_study::paper_twin(&sc);
        let paper = assemble::run(&twin, &o)
            .map_err(anyhow::Error::from)
            .and_then(|mut run| {
                crate::experiment::run_in_memory(&twin, o.plant, &mut run, &label)
                    .map_err(anyhow::Error::from)
            });
        let e = paper
            .ok()
            .map(|(p, _)| crate::model_form_study::model_error(&traj, &p));
        for (k, v) in [
            ("load_position_m", e.map(|e| e.load_position_m)),
            ("swing_deg", e.map(|e| e.swing_deg)),
            ("first_1cm_s", e.and_then(|e| e.first_1cm_s)),
            ("first_1deg_s", e.and_then(|e| e.first_1deg_s)),
            ("swing_rms_ratio", e.map(|e| e.swing_rms_ratio)),
        ] {
            metrics.push((format!("model_error.{k}"), v.and_then(defined)));
        }
    }
    // A run with contact: its events (docs/contact.md 6).
    if let Some(c) = &m.contact {
        for (k, v) in [
            ("lift_off_time_s", c.lift_off_time_s),
            ("set_down_time_s", c.set_down_time_s),
            ("peak_lift_tension_n", c.peak_lift_tension_n),
            ("touchdown_speed_m_s", c.touchdown_speed_m_s),
            ("max_penetration_m", Some(c.max_penetration_m)),
        ] {
            metrics.push((format!("contact.{k}"), v.and_then(defined)));
        }
    }
    let (success, reason) = if max_swing > sweep.max_swing_deg {
        (
            false,
            format!("swing {max_swing:.1} deg > {}", sweep.max_swing_deg),
        )
    } else if m.max_tilt_deg > sweep.max_tilt_deg {
        (
            false,
            format!("tilt {:.1} deg > {}", m.max_tilt_deg, sweep.max_tilt_deg),
        )
    } else {
        (true, String::new())
    };
    Row {
        run: job.run,
        controller: label,
        seed: job.seed,
        values: job.values.clone(),
        success,
        reason,
        metrics,
    }
}

/// The journal of a sweep being written into `dest`: `.NAME.sweep-journal/` beside it, with the
/// sweep's identity, the finished rows (one JSON line each, appended as each job finishes) and
/// the kept runs. Numbers read back exactly (serde_json's `float_roundtrip`), so a resumed sweep
/// writes the same bytes.
pub struct Journal {
    dir: PathBuf,
    file: Mutex<std::fs::File>,
    /// Rows finished by earlier, interrupted invocations (with `--resume`).
    pub done: Vec<Row>,
    /// Journal lines left out on resume: cut short by a kill, unreadable, repeated, or not a
    /// row of one of this sweep's jobs in this shard.
    pub dropped: usize,
}

/// Reads a journal file whole: a regular file (a FIFO or a device would block or never end)
/// of at most `limit` bytes.
fn read_journal_file(file: &Path, limit: u64) -> Result<String> {
    match std::fs::symlink_metadata(file) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(String::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", file.display())),
        Ok(m) if !m.is_file() => bail!(
            "{}: the journal file is {}, not one uosl wrote; remove the journal to start again",
            file.display(),
            crate::record::file_kind(&m.file_type())
        ),
        Ok(m) if m.len() > limit => bail!(
            "{}: {} bytes, more than a journal of this sweep can hold ({limit})",
            file.display(),
            m.len()
        ),
        Ok(_) => {}
    }
    std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))
}

/// The identity of `sweep` (and `shard`): a SHA-256 digest of what its runs read and do, by
/// content rather than by path: the sweep's settings (every field but the scenario's path), the
/// base scenario as loaded (its settings, its vehicle's parameters, the values of every CSV
/// series it reads: the loaded scenario's full description with the file's path left out),
/// each base scenario with one string-valued varied value set (a varied file name reaches that
/// file's content), and the shard. Two spellings of one path give the same identity; a change
/// in any input file's content gives another.
pub fn identity(sweep: &Sweep, shard: Option<Shard>) -> Result<String> {
    use sha2::{Digest, Sha256};
    use std::fmt::Write;
    let described = |sc: Scenario| {
        let mut sc = sc;
        sc.file = PathBuf::new();
        format!("{sc:?}")
    };
    let mut h = Sha256::new();
    let settings = Sweep {
        file: PathBuf::new(),
        scenario: PathBuf::new(),
        ..sweep.clone()
    };
    h.update(format!("uosl sweep identity 2\n{settings:?}\n").as_bytes());
    h.update(described(base_scenario(sweep)?).as_bytes());
    let mut strings = 0;
    for v in &sweep.vary {
        if let VaryKind::Values(values) = &v.kind {
            for text in values
                .iter()
                .filter(|t| t.starts_with('"') || t.starts_with('\''))
            {
                strings += 1;
                if strings > MAX_IDENTITY_LOADS {
                    break;
                }
                let edit = [(v.field.clone(), text.clone())];
                // A value that does not load makes its runs fail, as recorded in their rows.
                if let Ok(sc) = Scenario::load_with(&sweep.scenario, &edit) {
                    h.update(format!("\n{}={}\n", v.field, text).as_bytes());
                    h.update(described(sc).as_bytes());
                }
            }
        }
    }
    h.update(format!("\nshard {shard:?}").as_bytes());
    let mut hex = String::new();
    for b in h.finalize() {
        let _ = write!(hex, "{b:02x}");
    }
    Ok(hex)
}

/// The sweep's base scenario, loaded, and checked against the sweep: a sweep that names
/// controllers needs a closed-loop scenario (an open-loop one would ignore them and give every
/// controller the same rows).
pub fn base_scenario(sweep: &Sweep) -> Result<Scenario> {
    let sc = Scenario::load(&sweep.scenario)?;
    if !sweep.controllers.is_empty() && sc.closed_loop().is_none() {
        bail!(
            "{}: field `controllers`: the sweep names controllers, but its scenario {} is open loop (it has no [controller]); remove `controllers` or sweep a closed-loop scenario",
            sweep.file.display(),
            sweep.scenario.display()
        );
    }
    Ok(sc)
}

/// Most string-valued varied values loaded for a sweep's [`identity`].
const MAX_IDENTITY_LOADS: usize = 256;

/// True when `row` is the row of one of `sweep`'s jobs in `shard`: a run index the sweep has,
/// in the shard, a controller the sweep runs (any label when it runs the scenario's own), and
/// that job's seed and varied values.
pub fn is_row_of(sweep: &Sweep, shard: Option<Shard>, row: &Row) -> bool {
    let Ok(runs) = points(sweep) else {
        return false;
    };
    if row.run as u64 >= runs || shard.is_some_and(|s| row.run % s.count != s.index) {
        return false;
    }
    let per_run = sweep.controllers.len().max(1) as u64;
    let slot = if sweep.controllers.is_empty() {
        Some(0)
    } else {
        sweep
            .controllers
            .iter()
            .position(|c| c.name() == row.controller)
    };
    let Some(slot) = slot else { return false };
    let j = job(sweep, row.run as u64 * per_run + slot as u64);
    j.seed == row.seed && j.values == row.values
}

/// What makes a row unique within a sweep: its run, and its controller when the sweep names
/// them (a sweep of the scenario's own controller has one row per run).
fn row_key(sweep: &Sweep, row: &Row) -> (usize, String) {
    if sweep.controllers.is_empty() {
        (row.run, String::new())
    } else {
        (row.run, row.controller.clone())
    }
}

impl Journal {
    /// The journal directory for output `dest`.
    pub fn dir_for(dest: &Path) -> PathBuf {
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        dest.with_file_name(format!(".{name}.sweep-journal"))
    }

    /// Opens the journal of `sweep` (with `shard`) into `dest`. A journal left by an
    /// interrupted sweep is continued with `resume`, and refused without it, or when it belongs
    /// to another sweep: its identity ([`identity`]) is a digest of the content of everything
    /// the sweep's runs read, so a changed scenario, vehicle or CSV file is another sweep, and
    /// the same files reached by another spelling of a path are the same one. Of its rows, only
    /// those of this sweep's jobs in this shard, each once, are kept ([`Journal::dropped`]
    /// counts the others). The caller holds the output's lock (`OutputDir`), so no other
    /// process writes this journal meanwhile.
    pub fn open(dest: &Path, sweep: &Sweep, shard: Option<Shard>, resume: bool) -> Result<Self> {
        let dir = Self::dir_for(dest);
        let identity = identity(sweep, shard)?;
        let id_file = dir.join("sweep.id");
        let rows_file = dir.join("rows.jsonl");
        let mut done = Vec::new();
        let mut dropped = 0;
        let found = std::fs::symlink_metadata(&dir).ok();
        if let Some(meta) = found {
            if !meta.is_dir() {
                bail!(
                    "{}: the sweep's journal path is {}, not a directory uosl wrote; remove it or choose another --out",
                    dir.display(),
                    crate::record::file_kind(&meta.file_type())
                );
            }
            if !resume {
                bail!(
                    "{}: an interrupted sweep left its journal here; continue it with --resume, or remove that directory to start again",
                    dir.display()
                );
            }
            let id = read_journal_file(&id_file, 1 << 10)?;
            if id != identity {
                bail!(
                    "{}: this journal belongs to a different sweep (or shard), or one whose scenario, vehicle or data files have changed since; remove it or choose another --out",
                    dir.display()
                );
            }
            let text = read_journal_file(&rows_file, crate::config::MAX_RESULTS_BYTES)?;
            let mut seen = std::collections::BTreeSet::new();
            // A kill may cut the last line short: only whole lines count.
            for line in text.split_inclusive('\n').filter(|l| l.ends_with('\n')) {
                match serde_json::from_str::<Row>(line) {
                    Ok(row)
                        if is_row_of(sweep, shard, &row) && seen.insert(row_key(sweep, &row)) =>
                    {
                        done.push(row)
                    }
                    _ => dropped += 1,
                }
            }
        } else {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            write_atomic(&id_file, identity.as_bytes())?;
        }
        // Rewrite the rows file from the whole lines only, so appends start on a clean line.
        let mut body = String::new();
        for r in &done {
            body.push_str(&serde_json::to_string(r)?);
            body.push('\n');
        }
        write_atomic(&rows_file, body.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&rows_file)
            .with_context(|| format!("cannot open {}", rows_file.display()))?;
        Ok(Self {
            dir,
            file: Mutex::new(file),
            done,
            dropped,
        })
    }

    /// Where kept runs go.
    pub fn runs_dir(&self) -> PathBuf {
        self.dir.join("runs")
    }

    fn append(&self, row: &Row) -> Result<()> {
        let mut line = serde_json::to_string(row)?;
        line.push('\n');
        let mut f = self.file.lock().expect("journal lock");
        // One write per row: a kill leaves at most a partial last line, which resume drops.
        f.write_all(line.as_bytes())
            .with_context(|| format!("cannot write the journal in {}", self.dir.display()))
    }

    /// Removes the journal once the outputs are complete.
    pub fn close(self) -> Result<()> {
        drop(self.file);
        std::fs::remove_dir_all(&self.dir)
            .with_context(|| format!("cannot remove {}", self.dir.display()))
    }
}

/// What [`run`] measured.
#[derive(Clone, Copy, Debug)]
pub struct SweepTiming {
    /// Simulations run by this invocation (not counting resumed rows).
    pub simulations: u64,
    /// Wall time [s].
    pub wall_s: f64,
    /// Time spent stepping simulations, summed over the threads [s].
    pub stepping_s: f64,
}

/// Runs the jobs of `shard` not yet in `journal` on `threads` threads, appending each row to
/// the journal; returns every row (earlier and new) in job order.
pub fn run(
    sweep: &Sweep,
    shard: Option<Shard>,
    threads: usize,
    journal: &Journal,
    keep_runs: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<Row>, SweepTiming)> {
    // Fail early, with the file's own error, if the base scenario does not load.
    base_scenario(sweep)?;
    let n_runs = points(sweep).map_err(|e| anyhow::anyhow!("{}", e))?;
    let total = n_runs * sweep.controllers.len().max(1) as u64;
    let done: std::collections::BTreeSet<(usize, String)> = journal
        .done
        .iter()
        .map(|r| (r.run, r.controller.clone()))
        .collect();
    let label_of = |j: &Job| j.controller.map(|c| c.name().to_string());
    let keep = keep_runs.then(|| journal.runs_dir());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .context("cannot start the thread pool")?;
    let stepping_ns = AtomicU64::new(0);
    let start = std::time::Instant::now();
    let new_rows: Vec<Row> = pool.install(|| {
        (0..total)
            .into_par_iter()
            .filter(|i| {
                let run = (i / sweep.controllers.len().max(1) as u64) as usize;
                shard.is_none_or(|s| run % s.count == s.index)
            })
            .filter_map(|i| {
                let j = job(sweep, i);
                // A resumed row is known by run and controller (the scenario's own label is
                // known only once it ran; those rows match on the run alone).
                let finished = match label_of(&j) {
                    Some(l) => done.contains(&(j.run, l)),
                    None => done.iter().any(|(r, _)| *r == j.run),
                };
                if finished {
                    progress();
                    return None;
                }
                let row = run_job(sweep, &j, keep.as_deref(), &stepping_ns);
                let appended = journal.append(&row);
                progress();
                Some(appended.map(|_| row))
            })
            .collect::<Result<Vec<Row>>>()
    })?;
    let timing = SweepTiming {
        simulations: new_rows.len() as u64,
        wall_s: start.elapsed().as_secs_f64(),
        stepping_s: stepping_ns.load(Ordering::Relaxed) as f64 * 1e-9,
    };
    let mut rows = journal.done.clone();
    rows.extend(new_rows);
    Ok((rows, timing))
}

/// The header of `results.csv` for `rows`: run, controller, seed, the varied fields, success,
/// reason, then every metric in order of first appearance.
fn header(rows: &[Row]) -> (Vec<String>, Vec<String>) {
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        for (k, _) in &r.metrics {
            if !names.contains(k) {
                names.push(k.clone());
            }
        }
    }
    let fields: Vec<String> = rows
        .first()
        .map(|r| r.values.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    (fields, names)
}

/// `results.csv` text for `rows` (CSV written by the `csv` crate; an undefined metric is an
/// empty field).
pub fn results_csv(rows: &[Row]) -> Result<String> {
    let (fields, names) = header(rows);
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    let mut head = vec!["run".to_string(), "controller".into(), "seed".into()];
    head.extend(fields.iter().cloned());
    head.extend(["success".to_string(), "reason".into()]);
    head.extend(names.iter().cloned());
    w.write_record(&head)?;
    for r in rows {
        let mut rec = vec![r.run.to_string(), r.controller.clone(), r.seed.to_string()];
        rec.extend(r.values.iter().map(|(_, v)| v.clone()));
        rec.extend([r.success.to_string(), r.reason.clone()]);
        for n in &names {
            rec.push(
                r.metrics
                    .iter()
                    .find(|(k, _)| k == n)
                    .and_then(|(_, v)| *v)
                    .map(fnum)
                    .unwrap_or_default(),
            );
        }
        w.write_record(&rec)?;
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// Parses a `results.csv` back into rows (for `sweep-merge`), with its header.
pub fn parse_results(file: &Path) -> Result<(Vec<String>, Vec<Row>)> {
    let text = crate::config::read_results(file)?;
    let mut rd = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .with_context(|| format!("{}: not a CSV file", file.display()))?
        .iter()
        .map(String::from)
        .collect();
    let si = header
        .iter()
        .position(|h| h == "success")
        .with_context(|| format!("{}: no `success` column", file.display()))?;
    if header.len() < 3
        || header[0] != "run"
        || header[1] != "controller"
        || header[2] != "seed"
        || si + 1 >= header.len()
        || header[si + 1] != "reason"
    {
        bail!("{}: not a uosl results.csv", file.display());
    }
    let mut rows = Vec::new();
    for (ln, rec) in rd.records().enumerate() {
        let at = || format!("{}: line {}", file.display(), ln + 2);
        let c = rec.with_context(at)?;
        if c.len() != header.len() {
            bail!(
                "{}: {} fields, the header has {}",
                at(),
                c.len(),
                header.len()
            );
        }
        let num = |s: &str, what: &str| -> Result<u64> {
            s.parse()
                .with_context(|| format!("{}: `{s}` is not a valid {what}", at()))
        };
        let success = match &c[si] {
            "true" => true,
            "false" => false,
            other => bail!("{}: success is `{other}`, not true or false", at()),
        };
        rows.push(Row {
            run: num(&c[0], "run")? as usize,
            controller: c[1].to_string(),
            seed: num(&c[2], "seed")?,
            values: header[3..si]
                .iter()
                .cloned()
                .zip(c.iter().skip(3).take(si - 3).map(String::from))
                .collect(),
            success,
            reason: c[si + 1].to_string(),
            // Every metric column, an empty field as undefined, so that a merge writes the
            // same header as the whole sweep.
            metrics: header[si + 2..]
                .iter()
                .zip(c.iter().skip(si + 2))
                .map(|(k, v)| {
                    if v.is_empty() {
                        return Ok((k.clone(), None));
                    }
                    let x = v
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .with_context(|| {
                            format!(
                                "{}: {k} is `{}`, not a finite number (an undefined metric is an empty field)",
                                at(),
                                crate::config::excerpt(v)
                            )
                        })?;
                    Ok((k.clone(), Some(x)))
                })
                .collect::<Result<_>>()?,
        });
    }
    Ok((header, rows))
}

/// Percentile (nearest rank) of sorted values; `None` of none.
fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    Some(sorted[i.min(sorted.len() - 1)])
}

/// A table cell of a statistic: three decimals, or `—` where there was nothing to take it of.
fn cell(x: Option<f64>) -> String {
    match x {
        Some(x) => format!("{x:.3}"),
        None => "—".into(),
    }
}

/// `summary.md`: per controller, success rate and percentiles of the main metrics, plus a
/// figure of swing RMS against the first varied field.
pub fn summary(name: &str, rows: &[Row], dir: &Path) -> Result<String> {
    use std::fmt::Write;
    let mut s = String::new();
    let runs = rows
        .iter()
        .map(|r| r.run)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let _ = writeln!(
        s,
        "# Sweep {name}\n\n{} simulations ({runs} runs × controllers).\n",
        rows.len()
    );
    let mut controllers: Vec<String> = Vec::new();
    for r in rows {
        if !controllers.contains(&r.controller) {
            controllers.push(r.controller.clone());
        }
    }
    let keys = [
        "swing_rms_alpha_deg",
        "swing_rms_beta_deg",
        "max_swing_deg",
        "max_tilt_deg",
    ];
    let _ = writeln!(
        s,
        "| controller | runs | success rate | metric | p5 | p50 | p95 | mean |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for c in &controllers {
        let rs: Vec<&Row> = rows.iter().filter(|r| &r.controller == c).collect();
        let ok = rs.iter().filter(|r| r.success).count();
        let rate = format!("{:.1} %", 100.0 * ok as f64 / rs.len().max(1) as f64);
        let values: Vec<Vec<f64>> = keys
            .iter()
            .map(|k| {
                let mut v: Vec<f64> = rs
                    .iter()
                    .filter_map(|r| r.metrics.iter().find(|(n, _)| n == k).and_then(|x| x.1))
                    .filter(|x| x.is_finite())
                    .collect();
                v.sort_by(f64::total_cmp);
                v
            })
            .collect();
        if ok == 0 && values.iter().all(Vec::is_empty) {
            // Every run failed before it had metrics: there is no statistic to give.
            let _ = writeln!(
                s,
                "| {c} | {} | {rate} | no successful run | — | — | — | — |",
                rs.len()
            );
            continue;
        }
        for (i, (k, v)) in keys.iter().zip(&values).enumerate() {
            let mean = (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
            let (cn, n, rate) = if i == 0 {
                (c.as_str(), rs.len().to_string(), rate.as_str())
            } else {
                ("", String::new(), "")
            };
            let _ = writeln!(
                s,
                "| {cn} | {n} | {rate} | {k} | {} | {} | {} | {} |",
                cell(percentile(v, 5.0)),
                cell(percentile(v, 50.0)),
                cell(percentile(v, 95.0)),
                cell(mean)
            );
        }
    }
    by_value(&mut s, rows, &controllers);
    model_error_section(&mut s, rows, &controllers, dir);
    let failures: Vec<&Row> = rows.iter().filter(|r| !r.success).collect();
    if !failures.is_empty() {
        let _ = writeln!(s, "\nFailures (first 20):\n");
        for r in failures.iter().take(20) {
            let _ = writeln!(s, "- run {} {}: {}", r.run, r.controller, r.reason);
        }
    }
    if let Some(field) = rows
        .first()
        .and_then(|r| r.values.first())
        .map(|v| v.0.clone())
    {
        let path = dir.join("summary.png");
        crate::record::plots::scatter(
            &path,
            &format!("Swing RMS β vs {field}"),
            &field,
            "swing RMS β [deg]",
            &controllers
                .iter()
                .map(|c| {
                    let pts: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|r| &r.controller == c && r.success)
                        .filter_map(|r| {
                            let x = scalar_of(&r.values[0].1)?;
                            let y = r
                                .metrics
                                .iter()
                                .find(|(n, _)| n == "swing_rms_beta_deg")?
                                .1?;
                            Some((x, y))
                        })
                        .collect();
                    (c.clone(), pts)
                })
                .collect::<Vec<_>>(),
        )?;
        let _ = writeln!(s, "\n![swing RMS](summary.png)");
    }
    Ok(s)
}

/// Most distinct values a varied field may have to get its own table in `summary.md`.
const MAX_TABLE_VALUES: usize = 24;

/// For each varied field with few distinct values (a grid): per value and controller, the
/// success rate and the medians of swing RMS β and of the first step metric's RMSE over every
/// run at that value (all other fields varying), so the table shows how each controller
/// degrades along that field.
fn by_value(s: &mut String, rows: &[Row], controllers: &[String]) {
    use std::fmt::Write;
    let Some(first) = rows.first() else { return };
    let step_rmse = first
        .metrics
        .iter()
        .map(|(n, _)| n.clone())
        .find(|n| n.ends_with(".rmse"));
    for (fi, (field, _)) in first.values.iter().enumerate() {
        let mut values: Vec<String> = Vec::new();
        for r in rows {
            if let Some((_, v)) = r.values.get(fi) {
                if !values.contains(v) {
                    values.push(v.clone());
                }
            }
        }
        if values.len() < 2 || values.len() > MAX_TABLE_VALUES {
            continue;
        }
        values.sort_by(|a, b| match (scalar_of(a), scalar_of(b)) {
            (Some(x), Some(y)) => x.total_cmp(&y),
            _ => a.cmp(b),
        });
        let _ = writeln!(s, "\n## By `{field}`\n");
        let _ = write!(s, "| {field} |");
        let mut rule = String::from("|---|");
        for c in controllers {
            let _ = write!(s, " {c}: success | {c}: swing RMS β p50 [deg] |");
            rule.push_str("---|---|");
            if let Some(m) = &step_rmse {
                let _ = write!(s, " {c}: {m} p50 |");
                rule.push_str("---|");
            }
        }
        let _ = writeln!(s, "\n{rule}");
        for v in &values {
            let _ = write!(s, "| {v} |");
            for c in controllers {
                let at = at_value(rows, fi, v, c);
                let ok = at.iter().filter(|r| r.success).count();
                let median = |name: &str| {
                    let mut x: Vec<f64> = at
                        .iter()
                        .filter(|r| r.success)
                        .filter_map(|r| r.metrics.iter().find(|(n, _)| n == name)?.1)
                        .filter(|x| x.is_finite())
                        .collect();
                    x.sort_by(f64::total_cmp);
                    percentile(&x, 50.0)
                };
                let _ = write!(
                    s,
                    " {:.0} % | {} |",
                    100.0 * ok as f64 / at.len().max(1) as f64,
                    cell(median("swing_rms_beta_deg"))
                );
                if let Some(m) = &step_rmse {
                    let _ = write!(s, " {} |", cell(median(m)));
                }
            }
            s.push('\n');
        }
    }
}

/// The rows of controller `c` with field `fi` at `v`. The scenario's own value (the empty text
/// of a one-at-a-time sweep) is the run with every field at its own: the other rows with this
/// field at its own vary another one.
fn at_value<'a>(rows: &'a [Row], fi: usize, v: &str, c: &str) -> Vec<&'a Row> {
    rows.iter()
        .filter(|r| r.controller == c && r.values.get(fi).map(|x| x.1.as_str()) == Some(v))
        .filter(|r| !v.is_empty() || r.values.iter().all(|x| x.1.is_empty()))
        .collect()
}

/// How a varied value is shown: the scenario's own for the empty text.
fn shown(v: &str) -> &str {
    if v.is_empty() {
        "(the scenario's)"
    } else {
        v
    }
}

/// The median of metric `name` over `rows` (finite values only).
fn median_of(rows: &[&Row], name: &str) -> Option<f64> {
    let mut x: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.metrics.iter().find(|(n, _)| n == name)?.1)
        .filter(|x| x.is_finite())
        .collect();
    x.sort_by(f64::total_cmp);
    percentile(&x, 50.0)
}

/// The paper's model against the richer world, per varied field, value and controller
/// (docs/model_form.md 5): the largest load-position and swing differences from each run's
/// paper twin, the swing RMS ratio, and per field the first value at which the model's error
/// passes 1 cm or 1°.
fn model_error_section(s: &mut String, rows: &[Row], controllers: &[String], dir: &Path) {
    use std::fmt::Write;
    let Some(first) = rows.first() else { return };
    if !first
        .metrics
        .iter()
        .any(|(n, _)| n == "model_error.load_position_m")
    {
        return;
    }
    let _ = writeln!(
        s,
        "
## The paper's model against the richer world

Each run against its paper twin (the same run with the paper's model of its vehicle: a point load with all the suspended mass at its centre of mass, on an inextensible massless cable at its static length), flown the same way: the largest load-position difference [cm], the largest swing difference [deg], and the run's swing RMS over its twin's (above 1: the richer load swings more; its swing is damped less)."
    );
    let mut figure = Vec::new();
    for (fi, (field, _)) in first.values.iter().enumerate() {
        let mut values: Vec<String> = vec![String::new()];
        for r in rows {
            if let Some((_, v)) = r.values.get(fi) {
                if !values.contains(v) {
                    values.push(v.clone());
                }
            }
        }
        if values.len() > MAX_TABLE_VALUES {
            continue;
        }
        values[1..].sort_by(|a, b| match (scalar_of(a), scalar_of(b)) {
            (Some(x), Some(y)) => x.total_cmp(&y),
            _ => a.cmp(b),
        });
        let _ = writeln!(
            s,
            "
### `{field}`
"
        );
        let _ = write!(s, "| {field} |");
        let mut rule = String::from("|---|");
        for c in controllers {
            let _ = write!(
                s,
                " {c}: load [cm] | {c}: swing [deg] | {c}: swing RMS ratio |"
            );
            rule.push_str("---|---|---|");
        }
        let _ = writeln!(
            s,
            "
{rule}"
        );
        let mut passes: Vec<(String, Option<String>, Option<String>)> = Vec::new();
        for c in controllers {
            passes.push((c.clone(), None, None));
        }
        for v in &values {
            let _ = write!(s, "| {} |", shown(v));
            for (ci, c) in controllers.iter().enumerate() {
                let at = at_value(rows, fi, v, c);
                let load = median_of(&at, "model_error.load_position_m");
                let swing = median_of(&at, "model_error.swing_deg");
                let ratio = median_of(&at, "model_error.swing_rms_ratio");
                let _ = write!(
                    s,
                    " {} | {} | {} |",
                    cell(load.map(|x| x * 100.0)),
                    cell(swing),
                    cell(ratio)
                );
                let p = &mut passes[ci];
                if load.is_some_and(|x| x > crate::model_form_study::POSITION_BOUND_M) {
                    p.1.get_or_insert_with(|| shown(v).to_string());
                }
                if swing.is_some_and(|x| x > crate::model_form_study::SWING_BOUND_RAD.to_degrees())
                {
                    p.2.get_or_insert_with(|| shown(v).to_string());
                }
            }
            s.push('\n');
        }
        let _ = writeln!(s);
        figure.push(crate::record::plots::StudyPanel {
            title: field
                .rsplit('.')
                .take(2)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect::<Vec<_>>()
                .join("."),
            x_label: field.rsplit('.').next().unwrap_or(field).to_string(),
            log_x: {
                let xs: Vec<f64> = values.iter().filter_map(|v| first_number(v)).collect();
                xs.iter().all(|x| *x > 0.0)
                    && xs.iter().cloned().fold(0.0, f64::max)
                        > 50.0 * xs.iter().cloned().fold(f64::INFINITY, f64::min)
            },
            sets: controllers
                .iter()
                .map(|c| {
                    let pts = values
                        .iter()
                        .filter_map(|v| {
                            let x = first_number(v)?;
                            let y = median_of(
                                &at_value(rows, fi, v, c),
                                "model_error.load_position_m",
                            )?;
                            Some((x, y * 100.0))
                        })
                        .collect();
                    (c.clone(), pts)
                })
                .collect(),
        });
        for (c, cm, deg) in &passes {
            let _ = writeln!(
                s,
                "- {c}: passes 1 cm {}, 1° {}.",
                cm.as_ref()
                    .map_or("at no value".into(), |v| format!("from {v}")),
                deg.as_ref()
                    .map_or("at no value".into(), |v| format!("from {v}"))
            );
        }
    }
    if !figure.is_empty() {
        let path = dir.join("model_error.png");
        match crate::record::plots::panels(
            &path,
            "The paper's model against the richer world: largest load-position difference (median)",
            "load position [cm]",
            crate::model_form_study::POSITION_BOUND_M * 100.0,
            &figure,
        ) {
            Ok(()) => {
                let _ = writeln!(s, "\n![model error](model_error.png)");
            }
            Err(e) => {
                let _ = writeln!(s, "\n(no figure: {e:#})");
            }
        }
    }
}

/// The first number of a varied value: the value itself, or a vector's first component (a
/// cube's edge, an attachment's offset along x); `None` for the scenario's own.
fn first_number(text: &str) -> Option<f64> {
    if let Ok(x) = text.parse::<f64>() {
        return Some(x);
    }
    let inner = text.trim().strip_prefix('[')?;
    inner.split([',', ']']).next()?.trim().parse().ok()
}

/// A number from a varied value: the value itself, or a vector's norm.
fn scalar_of(text: &str) -> Option<f64> {
    if let Ok(x) = text.parse::<f64>() {
        return Some(x);
    }
    let inner = text.trim().strip_prefix('[')?.strip_suffix(']')?;
    let v: Vec<f64> = inner
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .ok()?;
    Some(v.iter().map(|x| x * x).sum::<f64>().sqrt())
}

/// Writes `results.csv` and `summary.md` (+ `summary.png`) into `dir`.
pub fn write_outputs(name: &str, rows: &[Row], dir: &Path) -> Result<()> {
    crate::record::ensure_dir(dir)?;
    // One order for every way the rows were produced (threads, shards, merges, resumes).
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| (a.run, &a.controller).cmp(&(b.run, &b.controller)));
    let rows = &rows[..];
    write_atomic(&dir.join("results.csv"), results_csv(rows)?.as_bytes())?;
    let md = summary(name, rows, dir)?;
    write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    Ok(())
}

/// The file of a sweep's output that says which sweep and shard its rows are of.
pub const PROVENANCE_FILE: &str = "sweep.json";

/// What `sweep.json` records: the sweep's [`identity`] (without the shard), the shard, and how
/// many jobs the output holds, so that `sweep-merge` joins only every shard of one sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// [`identity`] of the whole sweep (`shard` = `None`).
    pub sweep: String,
    /// `[K, N]`: shard K of N; absent for a whole sweep (or a merge).
    pub shard: Option<[usize; 2]>,
    /// Jobs (rows) the output holds.
    pub jobs: u64,
}

impl Provenance {
    /// The provenance of `sweep`'s output for `shard`.
    pub fn of(sweep: &Sweep, shard: Option<Shard>) -> Result<Self> {
        Ok(Self {
            sweep: identity(sweep, None)?,
            shard: shard.map(|s| [s.index, s.count]),
            jobs: shard_jobs(sweep, shard)?,
        })
    }

    /// Writes `sweep.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_atomic(
            &dir.join(PROVENANCE_FILE),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )?;
        Ok(())
    }

    /// Reads the `sweep.json` beside `results`.
    fn read_beside(results: &Path) -> Result<Self> {
        let dir = results.parent().unwrap_or(Path::new("."));
        let file = dir.join(PROVENANCE_FILE);
        let text = read_journal_file(&file, 1 << 16)?;
        if text.is_empty() {
            bail!(
                "{}: missing; {} is not the output of a uosl sweep that records its sweep and shard (run the shard again)",
                file.display(),
                results.display()
            );
        }
        serde_json::from_str(&text)
            .with_context(|| format!("{}: not a uosl sweep.json", file.display()))
    }
}

/// Jobs of `sweep` in `shard` (all of them without one): its runs in the shard × controllers.
pub fn shard_jobs(sweep: &Sweep, shard: Option<Shard>) -> Result<u64> {
    let runs = points(sweep).map_err(|e| anyhow::anyhow!("{}", e))?;
    let in_shard = match shard {
        Some(s) => runs / s.count as u64 + u64::from((s.index as u64) < runs % s.count as u64),
        None => runs,
    };
    Ok(in_shard * sweep.controllers.len().max(1) as u64)
}

/// Joins shard outputs: every shard of one sweep, once each (their `sweep.json` name the same
/// sweep and shard count, and together every shard index), each holding all its jobs' rows;
/// every file has the same header (the same varied fields and metrics) and only finite numbers;
/// rows sorted by run and controller; a run present twice is an error. Returns the rows and
/// the merged output's provenance (the whole sweep).
pub fn merge(files: &[PathBuf]) -> Result<(Vec<Row>, Provenance)> {
    if files.is_empty() {
        bail!("sweep-merge: no inputs");
    }
    let mut rows = Vec::new();
    let mut first: Option<(PathBuf, Vec<String>)> = None;
    let mut sweep_of: Option<(PathBuf, Provenance)> = None;
    let mut shards = std::collections::BTreeMap::new();
    let mut jobs = 0;
    for f in files {
        let p = Provenance::read_beside(f)?;
        if let Some((f0, p0)) = &sweep_of {
            if p0.sweep != p.sweep {
                bail!(
                    "{}: its rows are of another sweep than those of {} (their sweep.json differ): a merge joins the shards of one sweep",
                    f.display(),
                    f0.display()
                );
            }
            if p0.shard.map(|s| s[1]) != p.shard.map(|s| s[1]) {
                bail!(
                    "{}: its shard ({}) is not of the split of {} ({}): a merge joins the K/N shards of one N",
                    f.display(),
                    shard_text(p.shard),
                    f0.display(),
                    shard_text(p0.shard)
                );
            }
        } else {
            sweep_of = Some((f.clone(), p.clone()));
        }
        let key = p.shard.map_or(0, |s| s[0]);
        if let Some(other) = shards.insert(key, f.clone()) {
            bail!(
                "{} and {}: both are shard {}",
                other.display(),
                f.display(),
                shard_text(p.shard)
            );
        }
        let (header, r) = parse_results(f)?;
        if r.len() as u64 != p.jobs {
            bail!(
                "{}: {} rows, its sweep.json says the shard has {} jobs",
                f.display(),
                r.len(),
                p.jobs
            );
        }
        jobs += p.jobs;
        match &first {
            None => first = Some((f.clone(), header)),
            Some((f0, h0)) if *h0 != header => bail!(
                "{}: its columns ({}) differ from those of {} ({}): shards of one sweep have the same header",
                f.display(),
                header.join(","),
                f0.display(),
                h0.join(",")
            ),
            Some(_) => {}
        }
        rows.extend(r);
    }
    let (f0, p0) = sweep_of.expect("at least one input");
    if let Some([_, count]) = p0.shard {
        let missing: Vec<String> = (0..count)
            .filter(|k| !shards.contains_key(k))
            .map(|k| format!("{k}/{count}"))
            .collect();
        if !missing.is_empty() {
            bail!(
                "the sweep of {} has {count} shards; missing: {} (a merge needs every shard)",
                f0.display(),
                missing.join(", ")
            );
        }
    }
    rows.sort_by(|a, b| (a.run, &a.controller).cmp(&(b.run, &b.controller)));
    for w in rows.windows(2) {
        if w[0].run == w[1].run && w[0].controller == w[1].controller {
            bail!(
                "run {} ({}) appears in more than one shard",
                w[0].run,
                w[0].controller
            );
        }
    }
    let merged = Provenance {
        sweep: p0.sweep,
        shard: None,
        jobs,
    };
    Ok((rows, merged))
}

fn shard_text(shard: Option<[usize; 2]>) -> String {
    match shard {
        Some([k, n]) => format!("{k}/{n}"),
        None => "the whole sweep".into(),
    }
}
