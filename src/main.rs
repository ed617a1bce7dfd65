//! `uosl`: the command-line interface. It parses, calls the library and prints.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use clap::builder::{PossibleValuesParser, TypedValueParser};

use uosl::assemble::{self, RunOptions};
use uosl::config::{load_vehicle, Scenario, Sweep};
use uosl::drive::ControllerKind;
use uosl::experiment::{run_recorded, write_report, RrdTarget, RunOutput};
use uosl::model::{self, Kinematics, State, Vector8};
use uosl::plant::PlantKind;
use uosl::record::output::{slug, OutputDir};
use uosl::record::rrd::RrdFile;
use uosl::record::write_atomic;

/// `--plant`: the plant names, mapped onto the library's `PlantKind`.
fn plant_parser() -> impl TypedValueParser<Value = PlantKind> {
    PossibleValuesParser::new(PlantKind::ALL.map(|k| k.name()))
        .map(|s| s.parse::<PlantKind>().expect("a possible value"))
}

/// `--controllers`: the registry's names, mapped onto `ControllerKind`.
fn controller_parser() -> impl TypedValueParser<Value = ControllerKind> {
    PossibleValuesParser::new(ControllerKind::all().map(|k| k.name()))
        .map(|s| s.parse::<ControllerKind>().expect("a possible value"))
}

/// Co-simulator for a quadrotor UAV with an off-center slung load: the paper's analytic model
/// against the rapier3d rigid-body engine.
#[derive(Parser)]
#[command(name = "uosl", version, about)]
struct Cli {
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// What `simulate` and `compare` share: scenario edits, recording and the output directory.
#[derive(Args)]
struct RunArgs {
    /// Set a scenario field before running, `KEY=VALUE` with a dotted key, e.g.
    /// `--set controller.velocity_gain=literal` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_set)]
    set: Vec<(String, String)>,
    /// Also record the run(s) to FILE for the rerun viewer (or `[record] rrd = true`: DIR/run.rrd).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Output directory (default: out/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario on one plant and write DIR/trajectory.csv and DIR/metrics.json.
    Simulate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Plant to run (default: the scenario's `plant.kind`).
        #[arg(long, value_parser = plant_parser())]
        plant: Option<PlantKind>,
        /// Step [s] (default: the scenario's `plant.dt`).
        #[arg(long)]
        dt: Option<f64>,
        /// Sample period of the CSV [s] (default: the scenario's `output.sample`, 0.01).
        #[arg(long)]
        sample: Option<f64>,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Run a closed-loop scenario once per controller; write report.md (the paper's Table II
    /// layout, the paper's figures beside ours), metrics.json, and each run under DIR/<name>/.
    Compare {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Controllers, comma-separated (default: the scenario's own, with its switch).
        #[arg(long, value_delimiter = ',', value_parser = controller_parser())]
        controllers: Option<Vec<ControllerKind>>,
        /// Plant (default: the scenario's `plant.kind`).
        #[arg(long, value_parser = plant_parser())]
        plant: Option<PlantKind>,
        /// Instead, fly the proposed controller corrected, with each printed form of the paper
        /// alone and with all of them (docs/controller.md 10); write report.md and
        /// variants.json.
        #[arg(long, conflicts_with = "controllers")]
        variants: bool,
        /// Instead, fly the scenario without downwash, with the top-hat wake, with the merged
        /// turbulent jet, and with the jet on a load of half the drag area (the paper's shell);
        /// write report.md, downwash.json and downwash.png (docs/disturbances.md 4.7).
        #[arg(long, conflicts_with_all = ["controllers", "variants"])]
        downwash: bool,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Run a sweep (a grid, random draws or one field at a time over scenario fields) in parallel; write
    /// DIR/results.csv (one row per run) and DIR/summary.md (+ summary.png).
    Sweep {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run only shard K of N (runs with index % N == K), for batch schedulers.
        #[arg(long, value_name = "K/N")]
        shard: Option<uosl::sweep::Shard>,
        /// Output directory (default: out/sweep-<name>, or .../shard-K-of-N).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue a sweep that was interrupted (its journal is beside the output directory);
        /// the result is byte-identical to an uninterrupted sweep.
        #[arg(long)]
        resume: bool,
        /// Also write each run's trajectory.csv and metrics.json under DIR/runs/.
        #[arg(long)]
        keep_runs: bool,
    },
    /// Join shard outputs (results.csv files or their directories) into one results.csv and
    /// summary.md.
    SweepMerge {
        /// Shard results.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Name for the summary.
        #[arg(long, default_value = "merged")]
        name: String,
    },
    /// Time the bundled scenarios (or SCENARIO) on both plants: steps per second and real-time
    /// factor of the whole loop, nothing recorded (release build for meaningful numbers).
    Bench {
        /// Scenario files (default: every file in assets/scenarios).
        scenarios: Vec<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run both plants on the same scenario (its inputs, or its controller with the same
    /// references, disturbances and seeds); report their differences, over the run and window by
    /// window, energy drift and a dt-convergence table (printed, and written as validation.md
    /// and validation.json).
    Validate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Set a scenario field before validating, `KEY=VALUE` (repeatable), as for simulate.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_set)]
        set: Vec<(String, String)>,
        /// Output directory (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print M(q), C(q,q̇)q̇ and G(q) at a state (for checking the derivation).
    Model {
        /// Vehicle file (TOML).
        vehicle: PathBuf,
        /// q = x_q,y_q,z_q,phi,theta,psi,alpha,beta [m, rad].
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// q̇ [m/s, rad/s], 8 values (default zeros).
        #[arg(long, allow_hyphen_values = true)]
        qdot: Option<String>,
        /// Print JSON: {"M": 8×8 row-major, "Cqdot": [8], "G": [8]}.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate {
            scenario,
            plant,
            dt,
            sample,
            run,
        } => simulate(
            &Scenario::load_with(&scenario, &run.set)?,
            plant,
            dt,
            sample,
            run.rrd,
            run.out,
            cli.quiet,
        ),
        Command::Compare {
            scenario,
            plant,
            downwash: true,
            run,
            ..
        } => compare_downwash(
            &Scenario::load_with(&scenario, &run.set)?,
            plant,
            run.out,
            cli.quiet,
        ),
        Command::Compare {
            scenario,
            plant,
            variants: true,
            run,
            ..
        } => compare_variants(
            &Scenario::load_with(&scenario, &run.set)?,
            plant,
            run.out,
            cli.quiet,
        ),
        Command::Compare {
            scenario,
            controllers,
            plant,
            run,
            ..
        } => compare(
            &Scenario::load_with(&scenario, &run.set)?,
            controllers,
            plant,
            run.rrd,
            run.out,
            cli.quiet,
        ),
        Command::Sweep {
            sweep,
            threads,
            shard,
            out,
            resume,
            keep_runs,
        } => sweep_cmd(
            &sweep,
            SweepArgs {
                threads,
                shard,
                out,
                resume,
                keep_runs,
            },
            cli.quiet,
        ),
        Command::SweepMerge { inputs, out, name } => {
            let files: Vec<PathBuf> = inputs
                .into_iter()
                .map(|p| if p.is_dir() { p.join("results.csv") } else { p })
                .collect();
            let (rows, provenance) = uosl::sweep::merge(&files)?;
            let dir = OutputDir::create(&out)?;
            uosl::sweep::write_outputs(&name, &rows, dir.path())?;
            provenance.write(dir.path())?;
            let input = files.first().cloned().unwrap_or_default();
            dir.finish("sweep-merge", &input)?;
            if !cli.quiet {
                println!(
                    "merged {} rows into {}/results.csv and summary.md",
                    rows.len(),
                    out.display()
                );
            }
            Ok(())
        }
        Command::Bench { scenarios, json } => bench_cmd(scenarios, json, cli.quiet),
        Command::Validate { scenario, set, out } => {
            validate(&Scenario::load_with(&scenario, &set)?, out, cli.quiet)
        }
        Command::Model {
            vehicle,
            q,
            qdot,
            json,
        } => model_cmd(&vehicle, &q, qdot.as_deref(), json),
    }
}

/// `--out`, or `out/<the scenario's name as a safe path component>`.
fn out_dir(out: Option<PathBuf>, scenario: &Scenario) -> PathBuf {
    out.unwrap_or_else(|| Path::new("out").join(slug(&scenario.name)))
}

fn progress_bar(quiet: bool, len: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

fn run_options(
    sc: &Scenario,
    plant: Option<PlantKind>,
    dt: Option<f64>,
    sample: Option<f64>,
) -> Result<RunOptions> {
    RunOptions::with_overrides(sc, plant, dt, sample).map_err(anyhow::Error::msg)
}

fn run_one(
    sc: &Scenario,
    o: &RunOptions,
    dir: &Path,
    rrd: Option<RrdTarget<'_>>,
    quiet: bool,
) -> Result<RunOutput> {
    let steps = (sc.duration / o.dt).round() as u64;
    let bar = progress_bar(quiet || steps < 20_000, steps);
    bar.set_message(format!(
        "{} ({}) on {}",
        sc.name,
        assemble::label(sc, o.controller),
        o.plant.name()
    ));
    let out = run_recorded(sc, o, dir, rrd, &mut |k, _| bar.set_position(k));
    bar.finish_and_clear();
    out
}

/// The `.rrd` path: `--rrd FILE`, else `run.rrd` in the output when the scenario asks for one.
/// A `--rrd` inside the output directory is written into its temporary copy, so it is renamed
/// into place with the rest; one that would collide with the command's own files, or replace
/// anything but a regular file, is refused before any work (`OutputDir::place_file`).
fn rrd_path(sc: &Scenario, rrd: Option<PathBuf>, out: &OutputDir) -> Result<Option<PathBuf>> {
    match rrd {
        Some(p) => out.place_file(&p, "--rrd", "rrd").map(Some),
        None => Ok(sc.record.rrd.then(|| out.path().join("run.rrd"))),
    }
}

#[allow(clippy::too_many_arguments)]
fn simulate(
    sc: &Scenario,
    plant: Option<PlantKind>,
    dt: Option<f64>,
    sample: Option<f64>,
    rrd: Option<PathBuf>,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<()> {
    let o = run_options(sc, plant, dt, sample)?;
    let out = OutputDir::create(&out_dir(out, sc))?;
    let dir = out.path().to_path_buf();
    if let Some(team) = &sc.team {
        let roots = uosl::experiment::team_roots(team.params.len());
        let file = match rrd_path(sc, rrd, &out)? {
            Some(p) => Some(RrdFile::create_at(
                &p,
                &format!("uosl-{}", sc.name),
                &roots,
                sc.record.open_at_end,
            )?),
            None => None,
        };
        let steps = (sc.duration / o.dt).round() as u64;
        let bar = progress_bar(quiet || steps < 20_000, steps);
        bar.set_message(format!("{} (team) on {}", sc.name, o.plant.name()));
        let target = file.as_ref().map(|f| (f, assemble::rrd_settings(sc)));
        let run = uosl::experiment::run_team_to_dir(sc, &o, &dir, target, &mut |k, _| {
            bar.set_position(k)
        })?;
        bar.finish_and_clear();
        if sc.record.plots {
            uosl::record::plots::write_team_plots(&dir.join("plots"), &run.samples)?;
        }
        let rrd_written = file.map(|f| f.finish()).transpose()?;
        let dest = out.finish("simulate", &sc.file)?;
        if !quiet {
            println!("wrote {}/trajectory.csv, metrics.json", dest.display());
            if let Some(p) = rrd_written {
                println!("wrote {}", moved(&p, &dir, &dest).display());
            }
        }
        return Ok(());
    }
    let root = assemble::label(sc, o.controller);
    let file = match rrd_path(sc, rrd, &out)? {
        Some(p) => Some(RrdFile::create_at(
            &p,
            &format!("uosl-{}", sc.name),
            std::slice::from_ref(&root),
            sc.record.open_at_end,
        )?),
        None => None,
    };
    let target = file.as_ref().map(|f| RrdTarget {
        file: f,
        root: root.clone(),
        settings: assemble::rrd_settings(sc),
    });
    let run = run_one(sc, &o, &dir, target, quiet)?;
    if sc.record.plots {
        uosl::record::plots::write_run_plots(
            &dir.join("plots"),
            &[run.plot_run()],
            &uosl::experiment::plot_windows(sc),
            uosl::experiment::paper_layout(sc),
        )?;
    }
    let rrd_written = file.map(|f| f.finish()).transpose()?;
    drop(run);
    let dest = out.finish("simulate", &sc.file)?;
    if !quiet {
        println!("wrote {}/trajectory.csv, metrics.json", dest.display());
        if let Some(p) = rrd_written {
            println!("wrote {}", moved(&p, &dir, &dest).display());
        }
    }
    Ok(())
}

/// Where `p`, written under the temporary `tmp`, is once `tmp` is renamed to `dest`.
fn moved(p: &Path, tmp: &Path, dest: &Path) -> PathBuf {
    match p.strip_prefix(tmp) {
        Ok(inside) => dest.join(inside),
        Err(_) => p.to_path_buf(),
    }
}

fn compare(
    sc: &Scenario,
    controllers: Option<Vec<ControllerKind>>,
    plant: Option<PlantKind>,
    rrd: Option<PathBuf>,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<()> {
    if sc.closed_loop().is_none() {
        bail!(
            "{}: compare needs a closed-loop scenario (a [controller] table)",
            sc.file.display()
        );
    }
    let o = run_options(sc, plant, None, None)?;
    let out = OutputDir::create(&out_dir(out, sc))?;
    let dir = out.path().to_path_buf();
    let kinds: Vec<Option<ControllerKind>> = match controllers {
        Some(list) => list.into_iter().map(Some).collect(),
        None => vec![None],
    };
    let roots: Vec<String> = kinds.iter().map(|k| assemble::label(sc, *k)).collect();
    let file = match rrd_path(sc, rrd, &out)? {
        Some(p) => Some(RrdFile::create_at(
            &p,
            &format!("uosl-{}-compare", sc.name),
            &roots,
            sc.record.open_at_end,
        )?),
        None => None,
    };
    let mut runs = Vec::new();
    for (k, root) in kinds.iter().zip(&roots) {
        let ro = RunOptions {
            controller: *k,
            ..o
        };
        let target = file.as_ref().map(|f| RrdTarget {
            file: f,
            root: root.clone(),
            settings: assemble::rrd_settings(sc),
        });
        runs.push(run_one(sc, &ro, &dir.join(root), target, quiet)?);
    }
    let md = write_report(sc, o.plant, &runs, &dir)?;
    if sc.record.plots {
        let plots: Vec<_> = runs.iter().map(RunOutput::plot_run).collect();
        uosl::record::plots::write_run_plots(
            &dir.join("plots"),
            &plots,
            &uosl::experiment::plot_windows(sc),
            uosl::experiment::paper_layout(sc),
        )?;
    }
    let rrd_written = file.map(|f| f.finish()).transpose()?;
    let dest = out.finish("compare", &sc.file)?;
    print!("{md}");
    if !quiet {
        println!("\nwrote {}/report.md and metrics.json", dest.display());
        if let Some(p) = rrd_written {
            println!("wrote {}", moved(&p, &dir, &dest).display());
        }
    }
    Ok(())
}

fn compare_variants(
    sc: &Scenario,
    plant: Option<PlantKind>,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<()> {
    use uosl::variants::{report, run_variants, FailureLimits};
    let o = run_options(sc, plant, None, None)?;
    let out = OutputDir::create(&out_dir(out, sc))?;
    let dir = out.path().to_path_buf();
    let limits = FailureLimits::of(sc);
    let bar = progress_bar(quiet, 1);
    let outcomes = run_variants(sc, &o, &limits, &mut |i, n| {
        bar.set_length(n as u64);
        bar.set_position(i as u64);
    })?;
    bar.finish_and_clear();
    let md = report(sc, o.plant.name(), &limits, &outcomes);
    uosl::record::write_atomic(&dir.join("report.md"), md.as_bytes())?;
    uosl::record::write_atomic(
        &dir.join("variants.json"),
        serde_json::to_string_pretty(&outcomes)?.as_bytes(),
    )?;
    let dest = out.finish("compare --variants", &sc.file)?;
    print!("{md}");
    if !quiet {
        println!("\nwrote {}/report.md and variants.json", dest.display());
    }
    Ok(())
}

fn compare_downwash(
    sc: &Scenario,
    plant: Option<PlantKind>,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<()> {
    use uosl::wake_study::{figure, report, run_study, CASES};
    if sc.closed_loop().is_none() {
        bail!(
            "{}: compare --downwash needs a closed-loop scenario (a [controller] table), so \
             that each case is flown, not replayed",
            sc.file.display()
        );
    }
    let o = run_options(sc, plant, None, None)?;
    let out = OutputDir::create(&out_dir(out, sc))?;
    let dir = out.path().to_path_buf();
    let bar = progress_bar(quiet, CASES.len() as u64);
    let study = run_study(sc, &o, &mut |i, _| bar.set_position(i as u64))?;
    bar.finish_and_clear();
    let md = report(&study);
    figure(&study, &dir.join("downwash.png"))?;
    uosl::record::write_atomic(&dir.join("report.md"), md.as_bytes())?;
    uosl::record::write_atomic(
        &dir.join("downwash.json"),
        serde_json::to_string_pretty(&study)?.as_bytes(),
    )?;
    let dest = out.finish("compare --downwash", &sc.file)?;
    print!("{md}");
    if !quiet {
        println!(
            "\nwrote {}/report.md, downwash.json and downwash.png",
            dest.display()
        );
    }
    Ok(())
}

/// `uosl sweep`'s options.
struct SweepArgs {
    threads: Option<usize>,
    shard: Option<uosl::sweep::Shard>,
    out: Option<PathBuf>,
    resume: bool,
    keep_runs: bool,
}

fn sweep_cmd(file: &Path, a: SweepArgs, quiet: bool) -> Result<()> {
    let sweep = Sweep::load(file)?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        bail!("--threads: must be at least 1");
    }
    let shard = a.shard;
    let dest = a.out.unwrap_or_else(|| {
        let base = Path::new("out").join(format!("sweep-{}", slug(&sweep.name)));
        match shard {
            Some(s) => base.join(format!("shard-{}-of-{}", s.index, s.count)),
            None => base,
        }
    });
    let total = uosl::sweep::shard_jobs(&sweep, shard)
        .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let provenance = uosl::sweep::Provenance::of(&sweep, shard)?;
    // Refuse a destination that is not ours (or that another process is writing) before any
    // work; the output holds its lock until the journal is gone.
    let out = OutputDir::create(&dest)?;
    let journal = uosl::sweep::Journal::open(&dest, &sweep, shard, a.resume)?;
    let bar = progress_bar(quiet, total);
    bar.set_message(format!("sweep {} on {threads} threads", sweep.name));
    let (rows, timing) = uosl::sweep::run(&sweep, shard, threads, &journal, a.keep_runs, &|| {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    uosl::sweep::write_outputs(&sweep.name, &rows, out.path())?;
    provenance.write(out.path())?;
    if a.keep_runs && journal.runs_dir().exists() {
        std::fs::rename(journal.runs_dir(), out.path().join("runs"))
            .context("cannot move the kept runs into the output")?;
    }
    let (dest, lock) = out.finish_locked("sweep", file)?;
    journal.close()?;
    drop(lock);
    if !quiet {
        let busy = timing.stepping_s / (timing.wall_s * threads as f64).max(1e-12);
        println!(
            "{} simulations ({} run now) in {:.2} s on {threads} threads ({:.1} simulations/s); stepping {:.2} s, {:.1} % of the threads' time; wrote {}/results.csv and summary.md",
            rows.len(),
            timing.simulations,
            timing.wall_s,
            timing.simulations as f64 / timing.wall_s.max(1e-12),
            timing.stepping_s,
            100.0 * busy,
            dest.display()
        );
    }
    Ok(())
}

fn bench_cmd(scenarios: Vec<PathBuf>, json: bool, quiet: bool) -> Result<()> {
    let files = if scenarios.is_empty() {
        let dir = Path::new("assets/scenarios");
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| {
                format!(
                    "cannot list {} (run from the project root, or name scenarios)",
                    dir.display()
                )
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        v.sort();
        v
    } else {
        scenarios
    };
    let scenarios = files
        .iter()
        .map(|f| Scenario::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    let bar = progress_bar(quiet, 2 * scenarios.len() as u64 + 1);
    bar.set_message("bench");
    // The bare world of the first scenario's vehicle (the bundled ones share paper_quad).
    let engine = match scenarios.first() {
        Some(sc) => uosl::bench::engine_reference(&sc.params, 10_000),
        None => bail!("no scenario to bench"),
    };
    bar.inc(1);
    let mut rows = Vec::new();
    for sc in &scenarios {
        for plant in [PlantKind::Analytic, PlantKind::Rapier] {
            let mut row = uosl::bench::bench(sc, plant);
            if plant == PlantKind::Rapier && row.skipped.is_none() {
                row.vs_engine = Some(row.us_per_step / engine.us_per_step);
            }
            rows.push(row);
            bar.inc(1);
        }
    }
    // The downwash stage alone, with each wake model, for the first scenario with downwash.
    let stage = scenarios
        .iter()
        .find(|sc| sc.disturbances.downwash)
        .map(uosl::bench::downwash_stage)
        .unwrap_or_default();
    // Contact against the same mission in free air, for the first scenario with surfaces.
    let contact = scenarios
        .iter()
        .find(|sc| !sc.terrain.is_empty() && uosl::assemble::has_contact(sc, PlantKind::Rapier))
        .map(uosl::bench::contact_cost)
        .unwrap_or_default();
    // The cable's segments, for the first scenario whose vehicle has a model form.
    let cable = scenarios
        .iter()
        .find(|sc| !sc.params.form.is_paper())
        .map(uosl::bench::cable_cost)
        .unwrap_or_default();
    // Teams of 1, 2, 4 and 8, for the first team scenario.
    let team = scenarios
        .iter()
        .find(|sc| sc.team.is_some())
        .map(uosl::bench::team_cost)
        .unwrap_or_default();
    bar.finish_and_clear();
    if json {
        let out = serde_json::json!({
            "engine_reference": engine,
            "runs": rows,
            "downwash_stage": stage,
            "contact_cost": contact,
            "cable_cost": cable,
            "team_cost": team,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "Same-run reference, the rapier cable world alone: {:.2} µs/step (median of {} passes of {} steps).\n",
        engine.us_per_step, engine.passes, engine.steps
    );
    println!("| scenario | plant | steps | passes | steps/s | µs/step | × world alone | real-time factor |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        match &r.skipped {
            Some(why) => println!(
                "| {} | {} | {} | – | – | – | – | {} |",
                r.scenario,
                r.plant,
                r.steps,
                why.lines().next().unwrap_or("")
            ),
            None => println!(
                "| {} | {} | {} | {} | {:.0} | {:.2} | {} | {:.0} |",
                r.scenario,
                r.plant,
                r.steps,
                r.passes,
                r.steps_per_s,
                r.us_per_step,
                r.vs_engine.map_or("–".into(), |x| format!("{x:.2}")),
                r.real_time_factor
            ),
        }
    }
    if let Some(none) = stage.first() {
        println!(
            "\nThe disturbance stage alone (pushes, wind, drag, downwash), hovering, per step; the \
             extra over no downwash is what the wake model costs a closed-loop step:\n"
        );
        println!("| stage | calls | passes | µs/step | extra over no downwash [µs] |");
        println!("|---|---|---|---|---|");
        for r in &stage {
            println!(
                "| {} | {} | {} | {:.3} | {:.3} |",
                r.scenario,
                r.steps,
                r.passes,
                r.us_per_step,
                r.us_per_step - none.us_per_step
            );
        }
    }
    if let [with, free] = contact.as_slice() {
        if with.skipped.is_none() {
            println!(
                "\nContact on rapier (colliders, contact solve and readout), the mission with its \
                 surfaces against the same mission in free air, interleaved over {} rounds:\n",
                with.passes
            );
            println!("| run | steps | µs/step | × free air |");
            println!("|---|---|---|---|");
            for r in [with, free] {
                println!(
                    "| {} | {} | {:.2} | {} |",
                    r.scenario,
                    r.steps,
                    r.us_per_step,
                    r.vs_engine.map_or("1".into(), |x| format!("{x:.2}"))
                );
            }
        }
    }
    if let Some(first) = cable.first().filter(|r| r.skipped.is_none()) {
        println!(
            "\nThe cable's segments on rapier (docs/model_form.md 7), the same 5 s with the cable \
             massless and in 1 to 32 segments, interleaved over {} rounds:\n",
            first.passes
        );
        println!("| run | steps | µs/step | × massless | µs per segment over massless |");
        println!("|---|---|---|---|---|");
        for (i, r) in cable.iter().enumerate() {
            let per = match i {
                0 => "–".to_string(),
                _ => format!(
                    "{:.2}",
                    (r.us_per_step - first.us_per_step) / uosl::bench::CABLE_SEGMENTS[i - 1] as f64
                ),
            };
            println!(
                "| {} | {} | {:.2} | {} | {per} |",
                r.scenario,
                r.steps,
                r.us_per_step,
                r.vs_engine.map_or("1".into(), |x| format!("{x:.2}"))
            );
        }
    }
    if let Some(first) = team.first().filter(|r| r.skipped.is_none()) {
        println!(
            "\nTeams of 1 to 8 vehicles (docs/team.md 7.3), 3 s of hover, interleaved over {} \
             rounds; a team of one flies today's one-vehicle plant:\n",
            first.passes
        );
        println!("| run | plant | µs/step | × today's plant | real-time factor |");
        println!("|---|---|---|---|---|");
        for r in &team {
            println!(
                "| {} | {} | {:.2} | {} | {:.0} |",
                r.scenario,
                r.plant,
                r.us_per_step,
                r.vs_engine.map_or("–".into(), |x| format!("{x:.2}")),
                r.real_time_factor
            );
        }
    }
    Ok(())
}

fn validate(sc: &Scenario, out: Option<PathBuf>, quiet: bool) -> Result<()> {
    let file = &sc.file;
    let out = OutputDir::create(&out_dir(out, sc))?;
    let dir = out.path().to_path_buf();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    // The report as markdown and JSON, whichever kind the scenario has.
    let (md, json) = if sc.team.is_some() {
        let report = uosl::validate::validate_team(sc, &mut |m| bar.set_message(m.to_string()))
            .with_context(|| format!("validating {}", file.display()))?;
        (report.to_markdown(), serde_json::to_string_pretty(&report)?)
    } else {
        let report = uosl::validate::validate(sc, &mut |m| bar.set_message(m.to_string()))
            .with_context(|| format!("validating {}", file.display()))?;
        (report.to_markdown(), serde_json::to_string_pretty(&report)?)
    };
    bar.finish_and_clear();
    print!("{md}");
    write_atomic(&dir.join("validation.md"), md.as_bytes())?;
    write_atomic(&dir.join("validation.json"), json.as_bytes())?;
    let dest = out.finish("validate", &sc.file)?;
    if !quiet {
        println!(
            "\nwrote {}/validation.md and validation.json",
            dest.display()
        );
    }
    Ok(())
}

/// `KEY=VALUE` for `--set`.
fn parse_set(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
    Ok((k.trim().to_string(), v.trim().to_string()))
}

fn parse_vec8(what: &str, s: &str) -> Result<Vector8> {
    let vals: Vec<f64> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: `{t}` is not a number"))
        })
        .collect::<Result<_>>()?;
    if vals.len() != 8 {
        bail!(
            "{what}: expected 8 comma-separated values, got {}",
            vals.len()
        );
    }
    if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
        bail!("{what}: {v} is not finite");
    }
    Ok(Vector8::from_column_slice(&vals))
}

fn model_cmd(vehicle: &Path, q: &str, qdot: Option<&str>, json: bool) -> Result<()> {
    let p = load_vehicle(vehicle)?;
    let q = parse_vec8("--q", q)?;
    let qd = match qdot {
        Some(s) => parse_vec8("--qdot", s)?,
        None => Vector8::zeros(),
    };
    if q[4].cos() < 1e-6 || q[6].cos() < 1e-6 {
        bail!("--q: theta and alpha must be within (-pi/2, pi/2): the model is singular at ±90°");
    }
    let s = State::new(q, qd);
    let k = Kinematics::new(&p, &s);
    let m = model::mass_matrix(&p, &k);
    let c = model::coriolis(&p, &k, &s);
    let g = model::gravity(&p, &k);
    if json {
        let rows: Vec<Vec<f64>> = (0..8)
            .map(|i| (0..8).map(|j| m[(i, j)]).collect())
            .collect();
        let v = serde_json::json!({
            "M": rows,
            "Cqdot": c.as_slice(),
            "G": g.as_slice(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("M(q) =");
        for i in 0..8 {
            let row: Vec<String> = (0..8).map(|j| format!("{:>14.6e}", m[(i, j)])).collect();
            println!("  {}", row.join(" "));
        }
        let fmt = |v: &Vector8| {
            v.iter()
                .map(|x| format!("{x:.9e}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("C(q,qdot) qdot = [{}]", fmt(&c));
        println!("G(q) = [{}]", fmt(&g));
    }
    Ok(())
}
