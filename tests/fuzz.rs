//! A fuzzer of our own (no cargo-fuzz needed): structured mutations of the bundled scenario,
//! vehicle and sweep files, arbitrary bytes, and absurd command-line values, each loaded by the
//! library and, when accepted, run on both plants in-process. For every input it asserts:
//!
//! - no panic (each case runs under `catch_unwind`);
//! - no hang: a run is bounded (the scenario's `[limits]`, and here at most `STEP_CAP` engine
//!   steps per run, so that thousands of cases fit in CI);
//! - a refused input is an error that names the file (and the field, for a field error);
//! - an accepted run that completes has no NaN or infinity anywhere in its samples.
//!
//! CI runs `CI_CASES` cases (about a minute in the dev profile). The long run:
//! `UOSL_FUZZ_CASES=100000 cargo test --release --test fuzz -- --ignored --nocapture`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use uosl::assemble::{self, RunOptions};
use uosl::config::{load_vehicle, ConfigError, Scenario, Sweep};
use uosl::plant::PlantKind;
use uosl::record::Trajectory;

mod common;

/// Cases of the CI-sized run.
const CI_CASES: u32 = 1500;
/// Engine steps a fuzzed run may take here (its duration is cut to fit).
const STEP_CAP: f64 = 1500.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bundled files, as TOML text: scenarios, the vehicle, the sweep.
fn bundled() -> (Vec<(String, String)>, String, String) {
    let mut scenarios: Vec<(String, String)> = std::fs::read_dir(root().join("assets/scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    scenarios.sort();
    let vehicle = std::fs::read_to_string(root().join("assets/vehicles/paper_quad.toml")).unwrap();
    let sweep = std::fs::read_to_string(root().join("assets/sweeps/offset_gusts.toml")).unwrap();
    (scenarios, vehicle, sweep)
}

/// One mutation: which node (by index into the document's nodes), what to do, which value.
#[derive(Clone, Debug)]
struct Mutation {
    node: usize,
    kind: u8,
    pick: usize,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (any::<usize>(), 0u8..10, any::<usize>()).prop_map(|(node, kind, pick)| Mutation {
        node,
        kind,
        pick,
    })
}

/// Every node of a TOML document, as a path of keys and indices (tables and arrays included).
fn nodes(v: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    out.push(path.clone());
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                nodes(x, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                nodes(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'a>(v: &'a mut toml::Value, path: &[String]) -> &'a mut toml::Value {
    path.iter().fold(v, |cur, k| match cur {
        toml::Value::Table(t) => t.get_mut(k).expect("listed key"),
        toml::Value::Array(a) => &mut a[k.parse::<usize>().expect("index")],
        other => other,
    })
}

/// Values a hostile or careless user writes.
fn wild_value(pick: usize) -> toml::Value {
    use toml::Value as V;
    let floats = [
        0.0,
        -0.0,
        -1.0,
        1e-300,
        -1e-300,
        1e308,
        -1e308,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e15,
        1e30,
        90.0,
        -90.0,
        89.999,
        1e-9,
        0.5,
        3.0,
    ];
    let ints = [0i64, -1, 1, 7, 42, i64::MAX, i64::MIN, 1 << 40, 1000];
    match pick % 7 {
        0 | 1 => V::Float(floats[pick / 7 % floats.len()]),
        2 => V::Integer(ints[pick / 7 % ints.len()]),
        3 => V::String(
            [
                "",
                "rope",
                "../../../x",
                "nan",
                "proposed",
                "\u{0}",
                "é",
                "literal",
            ][pick / 7 % 8]
                .into(),
        ),
        4 => V::Boolean(pick.is_multiple_of(2)),
        5 => V::Array(vec![
            V::Float(floats[pick / 7 % floats.len()]);
            pick / 7 % 5
        ]),
        _ => V::Table(toml::Table::new()),
    }
}

fn mutate(doc: &mut toml::Value, m: &Mutation) {
    let mut all = Vec::new();
    nodes(doc, &mut Vec::new(), &mut all);
    let path = all[m.node % all.len()].clone();
    let target = node_mut(doc, &path);
    match m.kind {
        // Replace the node with a wild value.
        0..=3 => *target = wild_value(m.pick),
        // Scale a number by a wild factor.
        4 => {
            let f = [1e6, -1.0, 1e-6, 0.0, 1e300, 10.0][m.pick % 6];
            match target {
                toml::Value::Float(x) => *x *= f,
                toml::Value::Integer(i) => *i = i.saturating_mul(f as i64),
                other => *other = wild_value(m.pick),
            }
        }
        // Remove a key, or empty an array.
        5 => match target {
            toml::Value::Table(t) if !t.is_empty() => {
                let k = t.keys().nth(m.pick % t.len()).unwrap().clone();
                t.remove(&k);
            }
            toml::Value::Array(a) => a.clear(),
            other => *other = wild_value(m.pick),
        },
        // Add an unknown or a known key with a wild value.
        6 => {
            if let toml::Value::Table(t) = target {
                let keys = [
                    "bogus",
                    "duration",
                    "dt",
                    "seed",
                    "controller",
                    "reference",
                    "wind",
                    "pushes",
                    "limits",
                    "engine_steps",
                    "sensors",
                ];
                t.insert(keys[m.pick % keys.len()].into(), wild_value(m.pick / 11));
            }
        }
        // Repeat an array's elements (long schedules, many pushes).
        7 => {
            if let toml::Value::Array(a) = target {
                let n = a.len();
                for i in 0..(m.pick % 40) {
                    if n > 0 {
                        let x = a[i % n].clone();
                        a.push(x);
                    }
                }
            }
        }
        // Nest the node deeper.
        8 => {
            let inner = std::mem::replace(target, toml::Value::Boolean(false));
            *target = toml::Value::Array(vec![inner]);
        }
        // Turn a number into a string of itself.
        _ => {
            let s = target.to_string();
            *target = toml::Value::String(s);
        }
    }
}

/// Counts of what the cases did, printed at the end.
#[derive(Default)]
struct Tally {
    cases: AtomicUsize,
    refused: AtomicUsize,
    runs_ok: AtomicUsize,
    runs_failed: AtomicUsize,
}

/// The error names `file`, or the vehicle file beside it (a scenario's error may be its
/// vehicle's).
fn assert_names_file(e: &ConfigError, file: &Path) {
    let msg = e.to_string();
    let vehicle = file.with_file_name("vehicle.toml");
    assert!(
        msg.contains(&*file.to_string_lossy()) || msg.contains(&*vehicle.to_string_lossy()),
        "the error does not name {}: {msg}",
        file.display()
    );
    if let ConfigError::Invalid { field, reason, .. } = e {
        assert!(!field.is_empty() && !reason.is_empty(), "{msg}");
    }
}

/// Loads the scenario at `file` and, when it is accepted, runs it on both plants (cut to
/// `STEP_CAP` engine steps), checking every promise of the module doc.
fn exercise_scenario(file: &Path, cli: (f64, f64), plots: bool, tally: &Tally) {
    let sc = match Scenario::load(file) {
        Err(e) => {
            assert_names_file(&e, file);
            tally.refused.fetch_add(1, Ordering::Relaxed);
            return;
        }
        Ok(sc) => sc,
    };
    // Absurd command-line values: refused with an error that names the option, never a panic.
    if let Err(e) = RunOptions::with_overrides(&sc, None, Some(cli.0), Some(cli.1)) {
        assert!(e.starts_with("--"), "{e}");
    }
    let mut sc = sc;
    let per_step = sc.plant.rapier.engine_steps.max(1) as f64;
    sc.duration = sc.duration.min(STEP_CAP / per_step * sc.dt()).max(sc.dt());
    for plant in PlantKind::ALL {
        let o = RunOptions {
            plant,
            ..RunOptions::of(&sc)
        };
        let mut run = match assemble::run(&sc, &o) {
            Ok(r) => r,
            Err(e) => {
                assert!(!e.to_string().is_empty());
                tally.refused.fetch_add(1, Ordering::Relaxed);
                continue;
            }
        };
        let mut traj = Trajectory::default();
        match run.run(&mut traj, &mut |_, _| {}) {
            Ok(()) => {
                tally.runs_ok.fetch_add(1, Ordering::Relaxed);
                for s in &traj.samples {
                    let finite = s.state.is_finite()
                        && s.load_position.iter().all(|x| x.is_finite())
                        && s.load_velocity.iter().all(|x| x.is_finite())
                        && s.cable_force.iter().all(|x| x.is_finite())
                        && s.rotor_thrusts.iter().all(|x| x.is_finite())
                        && s.energy.total().is_finite()
                        && s.input_work.is_finite();
                    assert!(
                        finite,
                        "{}: a completed run has a non-finite value at t = {}",
                        file.display(),
                        s.time
                    );
                }
                if plots {
                    let dir = file.with_extension("plots");
                    let run = uosl::record::plots::PlotRun {
                        label: "fuzz",
                        samples: &traj.samples,
                    };
                    uosl::record::plots::write_run_plots(
                        &dir,
                        &[run],
                        &uosl::experiment::plot_windows(&sc),
                        uosl::experiment::paper_layout(&sc),
                    )
                    .expect("plots");
                }
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("t = "), "a run error gives its time: {msg}");
                tally.runs_failed.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// One case: a mutated (or raw-bytes) scenario with a possibly mutated vehicle, or a mutated
/// sweep file.
#[derive(Clone, Debug)]
struct Case {
    base: usize,
    target: u8,
    mutations: Vec<Mutation>,
    bytes: Vec<u8>,
    cli: (f64, f64),
    plots: bool,
}

fn case() -> impl Strategy<Value = Case> {
    let wild = prop_oneof![
        Just(1e-3),
        Just(0.0),
        Just(-1.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-9),
        Just(1e300),
        Just(0.0015),
        Just(0.01),
    ];
    (
        any::<usize>(),
        0u8..8,
        prop::collection::vec(mutation(), 1..4),
        prop::collection::vec(any::<u8>(), 0..600),
        (wild.clone(), wild),
        prop::bool::weighted(0.05),
    )
        .prop_map(|(base, target, mutations, bytes, cli, plots)| Case {
            base,
            target,
            mutations,
            bytes,
            cli,
            plots,
        })
}

/// A TOML document as text (the document form; a value that cannot be a document, e.g. after
/// a mutation replaced the root, in its inline form).
fn document(v: &toml::Value) -> String {
    toml::to_string(v).unwrap_or_else(|_| v.to_string())
}

fn run_case(c: &Case, dir: &Path, n: usize, tally: &Tally) {
    let (scenarios, vehicle, sweep) = bundled();
    let case_dir = dir.join(format!("case-{n}"));
    std::fs::create_dir_all(&case_dir).unwrap();
    let (name, text) = &scenarios[c.base % scenarios.len()];
    let mut doc: toml::Value = toml::from_str(text).unwrap();
    if let toml::Value::Table(t) = &mut doc {
        t.insert("vehicle".into(), toml::Value::String("vehicle.toml".into()));
    }
    let mut veh: toml::Value = toml::from_str(&vehicle).unwrap();
    let scenario_file = case_dir.join(name);
    let vehicle_file = case_dir.join("vehicle.toml");
    match c.target {
        // The scenario, mutated.
        0..=3 => c.mutations.iter().for_each(|m| mutate(&mut doc, m)),
        // The vehicle, mutated.
        4 => c.mutations.iter().for_each(|m| mutate(&mut veh, m)),
        // Arbitrary bytes, or the scenario's own bytes cut and spliced with them.
        5 => {
            std::fs::write(&vehicle_file, &vehicle).unwrap();
            let raw = text.as_bytes();
            let cut = c.mutations[0].pick % (raw.len() + 1);
            let mut bytes = raw[..cut].to_vec();
            bytes.extend_from_slice(&c.bytes);
            if c.mutations[0].kind.is_multiple_of(2) {
                bytes = c.bytes.clone();
            }
            std::fs::write(&scenario_file, bytes).unwrap();
            exercise_scenario(&scenario_file, c.cli, false, tally);
            return;
        }
        // A sweep file, mutated: loaded and its jobs generated (not run).
        _ => {
            let mut sw: toml::Value = toml::from_str(&sweep).unwrap();
            c.mutations.iter().for_each(|m| mutate(&mut sw, m));
            if let toml::Value::Table(t) = &mut sw {
                let base = root().join("assets/scenarios/gust_step.toml");
                t.insert(
                    "scenario".into(),
                    toml::Value::String(base.display().to_string()),
                );
            }
            let file = case_dir.join("sweep.toml");
            std::fs::write(&file, document(&sw)).unwrap();
            match Sweep::load(&file) {
                Err(e) => {
                    assert_names_file(&e, &file);
                    tally.refused.fetch_add(1, Ordering::Relaxed);
                }
                Ok(s) => {
                    if let Ok(n) = uosl::sweep::points(&s) {
                        let jobs = n * s.controllers.len().max(1) as u64;
                        for i in [0, jobs / 2, jobs.saturating_sub(1)] {
                            if i < jobs {
                                let j = uosl::sweep::job(&s, i);
                                assert_eq!(j.values.len(), s.vary.len());
                            }
                        }
                    }
                }
            }
            return;
        }
    }
    std::fs::write(&scenario_file, document(&doc)).unwrap();
    std::fs::write(&vehicle_file, document(&veh)).unwrap();
    if c.target == 4 {
        match load_vehicle(&vehicle_file) {
            Err(e) => assert_names_file(&e, &vehicle_file),
            Ok(p) => assert!(p.uav_mass > 0.0 && p.cable_length > 0.0),
        }
    }
    exercise_scenario(&scenario_file, c.cli, c.plots, tally);
}

fn fuzz(cases: u32, name: &str) {
    let dir = common::tmpdir(name);
    let tally = Tally::default();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&case(), |c| {
        let n = tally.cases.fetch_add(1, Ordering::Relaxed);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_case(&c, &dir, n, &tally)
        }));
        let _ = std::fs::remove_dir_all(dir.join(format!("case-{n}")));
        match outcome {
            Ok(()) => Ok(()),
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Err(TestCaseError::fail(format!("panic: {msg}")))
            }
        }
    });
    // Back to the default hook, so that a failure below is printed.
    let _ = std::panic::take_hook();
    eprintln!(
        "fuzz: {} cases, {} inputs refused with a named error, {} runs completed (all finite), {} runs stopped with an error",
        tally.cases.load(Ordering::Relaxed),
        tally.refused.load(Ordering::Relaxed),
        tally.runs_ok.load(Ordering::Relaxed),
        tally.runs_failed.load(Ordering::Relaxed),
    );
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("fuzz case failed: {e}");
    }
    eprintln!("fuzz: 0 panics, 0 hangs, 0 completed runs with a non-finite value");
}

#[test]
fn fuzz_ci_sized() {
    // Panics are caught and reported as failures; silence the default hook's noise.
    std::panic::set_hook(Box::new(|_| {}));
    fuzz(CI_CASES, "fuzz-ci");
}

#[test]
#[ignore]
fn fuzz_long() {
    std::panic::set_hook(Box::new(|_| {}));
    let cases = std::env::var("UOSL_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    fuzz(cases, "fuzz-long");
}
