//! Monte Carlo sweeps and grids over scenario fields, run in parallel (rayon), seeded and
//! shardable, with one row of metrics per run in `results.csv` and a `summary.md`.
//!
//! Determinism: every run's scenario (its varied fields and its `seed`) is a function of the
//! sweep file and the run index only, runs share nothing, and rows are written in index order,
//! so the same sweep gives the same bytes for any thread count and any sharding.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::assemble::RunOptions;
use crate::config::{Scenario, Sweep, SweepMode, VaryKind};
use crate::drive::ControllerKind;
use crate::experiment::run_to_dir;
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
#[derive(Clone, Debug, PartialEq)]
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
    /// Why not.
    pub reason: String,
    /// Metric name → value.
    pub metrics: Vec<(String, f64)>,
}

fn fnum(x: f64) -> String {
    // Deterministic and compact: shortest round-trip form.
    format!("{x}")
}

/// Every job of `sweep`, in order (run, then controller): a pure function of the sweep and the
/// run index, so any thread count and any sharding give the same jobs.
pub fn jobs(sweep: &Sweep) -> Vec<Job> {
    let s = sweep;
    {
        let points: Vec<Vec<(String, String)>> = match s.mode {
            SweepMode::Random => (0..s.runs)
                .map(|i| {
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                        s.seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
                    );
                    s.vary
                        .iter()
                        .map(|v| {
                            let text = match &v.kind {
                                VaryKind::Uniform([lo, hi]) => {
                                    fnum(lo + (hi - lo) * rng.random::<f64>())
                                }
                                VaryKind::Norm {
                                    range: [lo, hi],
                                    direction,
                                } => {
                                    let n = nalgebra::Vector3::from(*direction).normalize()
                                        * (lo + (hi - lo) * rng.random::<f64>());
                                    format!("[{}, {}, {}]", fnum(n.x), fnum(n.y), fnum(n.z))
                                }
                                VaryKind::Values(vals) => {
                                    vals[rng.random_range(0..vals.len())].clone()
                                }
                            };
                            (v.field.clone(), text)
                        })
                        .collect()
                })
                .collect(),
            SweepMode::Grid => {
                let mut pts: Vec<Vec<(String, String)>> = vec![Vec::new()];
                for v in &s.vary {
                    let vals: &[String] = match &v.kind {
                        VaryKind::Values(vals) => vals,
                        _ => &[],
                    };
                    pts = pts
                        .into_iter()
                        .flat_map(|p| {
                            vals.iter().map(move |x| {
                                let mut q = p.clone();
                                q.push((v.field.clone(), x.clone()));
                                q
                            })
                        })
                        .collect();
                }
                pts
            }
        };
        let controllers: Vec<Option<ControllerKind>> = if s.controllers.is_empty() {
            vec![None]
        } else {
            s.controllers.iter().copied().map(Some).collect()
        };
        let mut jobs = Vec::new();
        for (run, values) in points.into_iter().enumerate() {
            let seed = s
                .seed
                .wrapping_add(1)
                .wrapping_mul(6364136223846793005)
                .wrapping_add(run as u64);
            for c in &controllers {
                jobs.push(Job {
                    run,
                    controller: *c,
                    seed,
                    values: values.clone(),
                });
            }
        }
        jobs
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

/// Runs one job.
fn run_job(sweep: &Sweep, job: &Job) -> Row {
    let mut sets: Vec<(String, String)> = sweep.set.clone();
    sets.extend(job.values.iter().cloned());
    sets.push(("seed".into(), job.seed.to_string()));
    sets.push(("record.plots".into(), "false".into()));
    sets.push(("record.rrd".into(), "false".into()));
    let label = job
        .controller
        .map(|c| c.name().to_string())
        .unwrap_or_else(|| "scenario".into());
    let fail = |reason: String| Row {
        run: job.run,
        controller: label.clone(),
        seed: job.seed,
        values: job.values.clone(),
        success: false,
        reason,
        metrics: Vec::new(),
    };
    let sc = match Scenario::load_with(&sweep.scenario, &sets) {
        Ok(sc) => sc,
        Err(e) => return fail(format!("{e}")),
    };
    let mut o = RunOptions {
        controller: job.controller,
        ..RunOptions::of(&sc)
    };
    if let Some(p) = sweep.plant {
        o.plant = p;
    }
    let dir = std::env::temp_dir().join(format!(
        "uosl-sweep-{}-{}-{}-{label}",
        std::process::id(),
        sweep.name,
        job.run
    ));
    let out = run_to_dir(&sc, &o, &dir, &mut |_, _| {});
    let _ = std::fs::remove_dir_all(&dir);
    let out = match out {
        Ok(o) => o,
        Err(e) => return fail(format!("{e:#}").replace(['\n', ','], " ")),
    };
    let m = &out.metrics;
    let max_swing = out
        .trajectory
        .samples
        .iter()
        .map(|s| s.state.swing_angles().amax().to_degrees())
        .fold(0.0, f64::max);
    let mut metrics = vec![
        ("swing_rms_alpha_deg".to_string(), m.swing_rms_alpha_deg),
        ("swing_rms_beta_deg".to_string(), m.swing_rms_beta_deg),
        ("max_swing_deg".to_string(), max_swing),
        ("max_tilt_deg".to_string(), m.max_tilt_deg),
    ];
    for mv in &m.metrics {
        for (k, v) in &mv.values {
            metrics.push((format!("{}.{k}", mv.name.replace([' ', ','], "_")), *v));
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
        controller: out.label,
        seed: job.seed,
        values: job.values.clone(),
        success,
        reason,
        metrics,
    }
}

/// Runs the jobs of `shard` on `threads` threads; rows in job order.
pub fn run(
    sweep: &Sweep,
    shard: Option<Shard>,
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Row>> {
    // Fail early, with the file's own error, if the base scenario does not load.
    Scenario::load(&sweep.scenario)?;
    let jobs: Vec<Job> = jobs(sweep)
        .into_iter()
        .filter(|j| shard.is_none_or(|s| j.run % s.count == s.index))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .context("cannot start the thread pool")?;
    let rows = pool.install(|| {
        jobs.par_iter()
            .map(|j| {
                let r = run_job(sweep, j);
                progress();
                r
            })
            .collect::<Vec<Row>>()
    });
    Ok(rows)
}

/// `results.csv` text for `rows` (header from the first row's fields).
pub fn results_csv(rows: &[Row]) -> String {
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
    let quote = |s: &str| {
        if s.contains([',', '"']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let mut out = String::new();
    out.push_str("run,controller,seed");
    for f in &fields {
        out.push(',');
        out.push_str(&quote(f));
    }
    out.push_str(",success,reason");
    for n in &names {
        out.push(',');
        out.push_str(&quote(n));
    }
    out.push('\n');
    for r in rows {
        out.push_str(&format!("{},{},{}", r.run, r.controller, r.seed));
        for (_, v) in &r.values {
            out.push(',');
            out.push_str(&quote(v));
        }
        out.push_str(&format!(",{},{}", r.success, quote(&r.reason)));
        for n in &names {
            out.push(',');
            if let Some((_, v)) = r.metrics.iter().find(|(k, _)| k == n) {
                out.push_str(&fnum(*v));
            }
        }
        out.push('\n');
    }
    out
}

/// Parses a `results.csv` back into rows (for `sweep-merge`).
pub fn parse_results(file: &Path) -> Result<Vec<Row>> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut lines = text.lines();
    let header = split_csv(
        lines
            .next()
            .with_context(|| format!("{}: empty", file.display()))?,
    );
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
    for (ln, line) in lines.enumerate() {
        let c = split_csv(line);
        if c.len() != header.len() {
            bail!(
                "{}: line {}: {} fields, the header has {}",
                file.display(),
                ln + 2,
                c.len(),
                header.len()
            );
        }
        let num = |s: &str, what: &str| -> Result<u64> {
            s.parse().with_context(|| {
                format!(
                    "{}: line {}: `{s}` is not a valid {what}",
                    file.display(),
                    ln + 2
                )
            })
        };
        rows.push(Row {
            run: num(&c[0], "run")? as usize,
            controller: c[1].clone(),
            seed: num(&c[2], "seed")?,
            values: header[3..si]
                .iter()
                .cloned()
                .zip(c[3..si].iter().cloned())
                .collect(),
            success: c[si] == "true",
            reason: c[si + 1].clone(),
            metrics: header[si + 2..]
                .iter()
                .zip(&c[si + 2..])
                .filter(|(_, v)| !v.is_empty())
                .map(|(k, v)| {
                    Ok((
                        k.clone(),
                        v.parse::<f64>().with_context(|| {
                            format!("{}: line {}: `{v}`", file.display(), ln + 2)
                        })?,
                    ))
                })
                .collect::<Result<_>>()?,
        });
    }
    Ok(rows)
}

fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        match (ch, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Percentile (nearest rank) of sorted values.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i.min(sorted.len() - 1)]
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
        for (i, k) in keys.iter().enumerate() {
            let mut v: Vec<f64> = rs
                .iter()
                .filter_map(|r| r.metrics.iter().find(|(n, _)| n == k).map(|x| x.1))
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(f64::total_cmp);
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let (cn, n, rate) = if i == 0 {
                (
                    c.as_str(),
                    rs.len().to_string(),
                    format!("{:.1} %", 100.0 * ok as f64 / rs.len().max(1) as f64),
                )
            } else {
                ("", String::new(), String::new())
            };
            let _ = writeln!(
                s,
                "| {cn} | {n} | {rate} | {k} | {:.3} | {:.3} | {:.3} | {mean:.3} |",
                percentile(&v, 5.0),
                percentile(&v, 50.0),
                percentile(&v, 95.0)
            );
        }
    }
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
                            let y = r.metrics.iter().find(|(n, _)| n == "swing_rms_beta_deg")?.1;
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
    // One order for every way the rows were produced (threads, shards, merges).
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| (a.run, &a.controller).cmp(&(b.run, &b.controller)));
    let rows = &rows[..];
    write_atomic(&dir.join("results.csv"), results_csv(rows).as_bytes())?;
    let md = summary(name, rows, dir)?;
    write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    Ok(())
}

/// Joins shard outputs: rows sorted by run and controller; a run present twice is an error.
pub fn merge(files: &[PathBuf]) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for f in files {
        rows.extend(parse_results(f)?);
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
    Ok(rows)
}
