//! The `uosl` binary: outputs, bad input, determinism.

mod common;
use common::{tmpdir, uosl};

use std::path::{Path, PathBuf};
use std::process::Output;

/// `uosl simulate FILE --out DIR -q`.
fn simulate_into(file: &Path, out: &Path) -> Output {
    uosl(&[
        "simulate",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const HEADER: &str = "t,x_q,y_q,z_q,phi,theta,psi,alpha,beta,x_q_dot,y_q_dot,z_q_dot,phi_dot,theta_dot,psi_dot,alpha_dot,beta_dot,xp_x,xp_y,xp_z";

#[test]
fn simulate_writes_the_trajectory_with_the_contract_columns() {
    let out = tmpdir("sim");
    for plant in ["rapier", "analytic"] {
        let dir = out.join(plant);
        let o = uosl(&[
            "simulate",
            "assets/scenarios/open_loop_pulses.toml",
            "--plant",
            plant,
            "--out",
            dir.to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        let mut lines = csv.lines();
        assert!(lines.next().unwrap().starts_with(&format!("{HEADER},")));
        // 3 s at the default 0.01 s sample period: 301 rows.
        assert_eq!(lines.count(), 301);
        // No partial file is left behind.
        assert!(!std::fs::read_dir(&dir).unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial")));
    }
    // --sample and --dt are honoured.
    let dir = out.join("coarse");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_trim.toml",
        "--plant",
        "analytic",
        "--dt",
        "0.002",
        "--sample",
        "0.1",
        "--out",
        dir.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 31);
    // A sample period that is not a multiple of dt is refused.
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_trim.toml",
        "--dt",
        "0.003",
        "--sample",
        "0.01",
        "--out",
        dir.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--sample"), "{}", stderr(&o));
}

#[test]
fn same_scenario_gives_identical_bytes() {
    let out = tmpdir("det");
    let mut files = Vec::new();
    for i in 0..2 {
        let dir = out.join(i.to_string());
        let o = uosl(&[
            "simulate",
            "assets/scenarios/free_fall.toml",
            "--out",
            dir.to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success());
        files.push(std::fs::read(dir.join("trajectory.csv")).unwrap());
    }
    assert_eq!(files[0], files[1]);
}

/// Runs `uosl validate SCENARIO [--set ...]` into a fresh directory; its validation.json.
fn validate_json(test: &str, scenario: &str, sets: &[&str]) -> serde_json::Value {
    let out = tmpdir(test);
    let mut args = vec!["validate", scenario, "--out", out.to_str().unwrap(), "-q"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = uosl(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("validation.md").exists());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("over time"), "{stdout}");
    serde_json::from_str(&std::fs::read_to_string(out.join("validation.json")).unwrap()).unwrap()
}

#[test]
fn validate_writes_markdown_and_json() {
    let json = validate_json("val", "assets/scenarios/open_loop_pulses.toml", &[]);
    let pos = json["analytic_vs_reference"]["uav_position_m"]["max"]
        .as_f64()
        .unwrap();
    assert!(pos < 1e-6, "analytic at 1 ms vs converged: {pos}");
    assert_eq!(json["convergence"].as_array().unwrap().len(), 4);
}

/// A closed-loop scenario validates through the same assembly as simulate: both plants fly the
/// controller, the report has the window-by-window table, and a deterministic scenario gets its
/// converged reference (only the steps that divide the controller period: 1 and 0.5 ms).
#[test]
fn validate_flies_the_closed_loop_on_both_plants() {
    let json = validate_json(
        "val-cl",
        "assets/scenarios/hover_swing.toml",
        &["duration=1.0"],
    );
    assert_eq!(json["driver"], "proposed");
    assert_eq!(json["over_time"].as_array().unwrap().len(), 10);
    let conv: Vec<f64> = json["convergence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["dt"].as_f64().unwrap())
        .collect();
    assert_eq!(conv, [1e-3, 5e-4]);
    // The controller keeps the plants together: measured 5e-5 m, 4.5e-3° over 6 s.
    let d = &json["rapier_vs_analytic"];
    assert!(d["load_position_m"]["max"].as_f64().unwrap() < 1e-3, "{d}");
    assert!(d["rotor_thrusts_n"]["max"].as_f64().unwrap() > 0.0, "{d}");
    // With turbulence and sensor noise there is no converged reference, and the report says why.
    let json = validate_json(
        "val-gust",
        "assets/scenarios/gust_step.toml",
        &["duration=2.0"],
    );
    assert!(json["convergence"].is_null());
    assert!(json["no_reference_because"]
        .as_str()
        .unwrap()
        .contains("random"));
}

/// A scenario that one plant cannot run as written is an error, not a run with part of it
/// dropped: the roll bench on the analytic plant.
#[test]
fn validate_refuses_what_a_plant_cannot_run() {
    let out = tmpdir("val-bench");
    let o = uosl(&[
        "validate",
        "assets/scenarios/roll_bench.toml",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("plant.roll_bench") && e.contains("roll_bench.toml"),
        "{e}"
    );
    assert!(!out.join("validation.json").exists());
}

#[test]
fn model_prints_m_cqdot_g_with_negative_values() {
    let o = uosl(&[
        "model",
        "assets/vehicles/paper_quad.toml",
        "--q",
        "0,0,-5,0.05,-0.08,0.3,0.1,-0.15",
        "--qdot",
        "0.2,-0.1,0.05,0.1,-0.2,0.05,0.3,-0.2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v["M"].as_array().unwrap();
    assert_eq!(m.len(), 8);
    assert_eq!(m[0].as_array().unwrap().len(), 8);
    // docs/controller.md 7: M[6][1] = −6.567027e-02, G[2] = −13.59666, Cq̇[7] = 1.057895e-03.
    assert!((m[6][1].as_f64().unwrap() + 6.567027e-02).abs() < 1e-8);
    assert!((v["G"][2].as_f64().unwrap() + 13.59666).abs() < 1e-5);
    assert!((v["Cqdot"][7].as_f64().unwrap() - 1.057895e-03).abs() < 1e-9);
    // Text form works too.
    let o = uosl(&[
        "model",
        "assets/vehicles/paper_quad.toml",
        "--q",
        "-1,0,0,0,0,0,0,0",
    ]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("G(q)"));
    // Wrong count and singular states are errors, not panics.
    let o = uosl(&["model", "assets/vehicles/paper_quad.toml", "--q", "1,2,3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("expected 8"));
    let o = uosl(&[
        "model",
        "assets/vehicles/paper_quad.toml",
        "--q",
        "0,0,0,0,1.5707963267948966,0,0,0",
    ]);
    assert_eq!(o.status.code(), Some(1));
}

/// Writes a vehicle file with `field = value` replacing the paper value.
fn bad_vehicle(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/vehicles/paper_quad.toml"),
    )
    .unwrap();
    assert!(src.contains(from), "{from}");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, src.replacen(from, to, 1)).unwrap();
    p
}

fn scenario_with(dir: &Path, name: &str, vehicle: &Path, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "name = \"{name}\"\nvehicle = \"{}\"\n{body}",
            vehicle.display()
        ),
    )
    .unwrap();
    p
}

#[test]
fn invalid_vehicle_fields_are_named_errors() {
    let dir = tmpdir("badveh");
    let cases = [
        ("mass = 1.32", "mass = -1.0", "uav.mass", "must be > 0"),
        ("mass = 0.066", "mass = 0.0", "load.mass", "must be > 0"),
        (
            "cable_length = 1.0",
            "cable_length = -0.5",
            "load.cable_length",
            "must be > 0",
        ),
        (
            "inertia = [12.71e-3, 12.71e-3, 2.37e-3]",
            "inertia = [12.71e-3, nan, 2.37e-3]",
            "uav.inertia[1]",
            "finite",
        ),
        (
            "inertia = [12.71e-3, 12.71e-3, 2.37e-3]",
            "inertia = [1e-3, 1e-3, 5e-3]",
            "uav.inertia",
            "triangle",
        ),
        (
            "arm_length = 0.225",
            "arm_length = 0",
            "uav.arm_length",
            "must be > 0",
        ),
        (
            "suspension_point = [-0.12, 0.0, -0.05]",
            "suspension_point = [-0.12, inf, -0.05]",
            "load.suspension_point[1]",
            "finite",
        ),
        (
            "mass = 1.32",
            "mass = 1.32\nbogus = 3",
            "bogus",
            "unknown field",
        ),
        ("mass = 1.32", "mass = \"heavy\"", "mass", "invalid type"),
        ("torque_ratio = 0.016", "", "torque_ratio", "missing field"),
    ];
    for (i, (from, to, field, reason)) in cases.iter().enumerate() {
        let v = bad_vehicle(&dir, &format!("veh{i}"), from, to);
        // Through `model` (vehicle alone) and through a scenario that uses it.
        let o = uosl(&["model", v.to_str().unwrap(), "--q", "0,0,0,0,0,0,0,0"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "case {i}: {e}");
        assert!(
            e.contains(&format!("veh{i}.toml")) && e.contains(field) && e.contains(reason),
            "case {i}: {e}"
        );
        let s = scenario_with(
            &dir,
            &format!("sc{i}"),
            &v,
            "duration = 1.0\n[[inputs]]\nt_end = 1.0\ntrim = true\n",
        );
        let o = simulate_into(&s, &dir.join("o"));
        assert_eq!(o.status.code(), Some(1), "case {i}");
        assert!(
            stderr(&o).contains(&format!("veh{i}.toml")),
            "case {i}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn invalid_scenario_fields_are_named_errors() {
    let dir = tmpdir("badsc");
    let veh = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/vehicles/paper_quad.toml");
    let ok_inputs = "[[inputs]]\nt_end = 2.0\ntrim = true\n";
    let cases = [
        ("duration = -1.0\n", "duration", "must be > 0"),
        (
            "duration = 1.0\n[initial]\nattitude_deg = [0.0, 95.0, 0.0]\n",
            "initial.attitude_deg[1]",
            "outside (-90, 90)",
        ),
        (
            "duration = 1.0\n[initial]\nswing_deg = [90.0, 0.0]\n",
            "initial.swing_deg[0]",
            "outside",
        ),
        (
            "duration = 1.0\n[initial]\nposition = [0.0, nan, 0.0]\n",
            "initial.position[1]",
            "finite",
        ),
        ("duration = 1.0\n[plant]\ndt = 0.0\n", "plant.dt", "outside"),
        (
            "duration = 1.0\n[plant.rapier]\nsubsteps = 0\n",
            "plant.rapier.substeps",
            "1..=1000",
        ),
        (
            "duration = 1.0\n[plant.rapier]\ncable = \"chain\"\n",
            "cable",
            "unknown variant",
        ),
        (
            "duration = 1.0\n[output]\nsample = 0.0015\n",
            "output.sample",
            "multiple",
        ),
        (
            "duration = 1.0\n[vehicle_overrides]\nload_mass = -2.0\n",
            "vehicle_overrides.load_mass",
            "must be > 0",
        ),
        ("duration = 1.0\ngusts = 3\n", "gusts", "unknown field"),
    ];
    for (i, (body, field, reason)) in cases.iter().enumerate() {
        let s = scenario_with(&dir, &format!("sc{i}"), &veh, &format!("{body}{ok_inputs}"));
        let o = simulate_into(&s, &dir.join("o"));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "case {i}: {e}");
        assert!(
            e.contains(&format!("sc{i}.toml")) && e.contains(field) && e.contains(reason),
            "case {i}: {e}"
        );
    }
    // Input schedule errors.
    let sched = [
        (
            "[[inputs]]\nt_end = 0.5\ntrim = true\n",
            "inputs",
            "before the scenario's duration",
        ),
        (
            "[[inputs]]\nt_end = 0.5\ntrim = true\n[[inputs]]\nt_end = 0.4\ntrim = true\n",
            "inputs[1].t_end",
            "does not come after",
        ),
        (
            "[[inputs]]\nt_end = 1.0\nrotor_thrusts = [1.0, 1.0, 1.0, 1.0]\ntrim = true\n",
            "inputs[0].rotor_thrusts",
            "not both",
        ),
        (
            "[[inputs]]\nt_end = 1.0\nbody_torque = [0.0, 0.0, 0.0]\n",
            "inputs[0].collective_thrust",
            "missing",
        ),
        (
            "[[inputs]]\nt_end = 1.0\nrotor_thrusts = [1.0, nan, 1.0, 1.0]\n",
            "inputs[0].rotor_thrusts[1]",
            "finite",
        ),
    ];
    for (i, (inputs, field, reason)) in sched.iter().enumerate() {
        let s = scenario_with(
            &dir,
            &format!("in{i}"),
            &veh,
            &format!("duration = 1.0\n{inputs}"),
        );
        let o = simulate_into(&s, &dir.join("o"));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "case {i}: {e}");
        assert!(e.contains(field) && e.contains(reason), "case {i}: {e}");
    }
    // Missing files are named.
    let o = uosl(&["simulate", dir.join("nope.toml").to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.toml") && stderr(&o).contains("cannot read"));
}

#[test]
fn unwritable_output_is_a_clear_error() {
    let dir = tmpdir("unwritable");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "x").unwrap();
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_trim.toml",
        "--out",
        blocker.join("sub").to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot create output directory"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn diverging_analytic_run_is_an_error_and_leaves_no_csv() {
    let dir = tmpdir("diverge");
    let veh = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/vehicles/paper_quad.toml");
    // A huge pitch torque flips the UAV through θ = 90°, outside the analytic model's domain.
    let s = scenario_with(&dir, "flip", &veh, "duration = 2.0\n[[inputs]]\nt_end = 2.0\ncollective_thrust = 13.6\nbody_torque = [0.0, 2.0, 0.0]\n");
    let out = dir.join("o");
    let o = uosl(&[
        "simulate",
        s.to_str().unwrap(),
        "--plant",
        "analytic",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("domain"), "{}", stderr(&o));
    assert!(!out.join("trajectory.csv").exists());
    assert!(
        !out.exists()
            || !std::fs::read_dir(&out).unwrap().any(|e| e
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".partial"))
    );
}

#[test]
fn set_overrides_scenario_fields_and_is_validated() {
    let out = tmpdir("set");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--plant",
        "analytic",
        "--set",
        "duration=0.5",
        "--set",
        "controller.velocity_gain=literal",
        "--set",
        "vehicle_overrides.suspension_point=[-0.18, 0.0, -0.05]",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 51);
    // A bad value is named like a bad file field.
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "controller.velocity_gain=loose",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("hover_swing.toml") && stderr(&o).contains("loose"),
        "{}",
        stderr(&o)
    );
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "reference.7.t_start=1",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("reference.7.t_start") && stderr(&o).contains("past the array"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn compare_writes_report_and_metrics() {
    let out = tmpdir("compare");
    let o = uosl(&[
        "compare",
        "assets/scenarios/attitude_step.toml",
        "--controllers",
        "proposed,geometric",
        "--set",
        "duration=2.0",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("proposed (ours)")
            && report.contains("geometric (paper)")
            && report.contains("0.1395")
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 2);
    assert!(
        out.join("proposed/trajectory.csv").exists() && out.join("geometric/metrics.json").exists()
    );
    // An open-loop scenario cannot be compared.
    let o = uosl(&["compare", "assets/scenarios/hover_trim.toml", "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("closed-loop"));
}

/// `uosl bench --json`: one row per plant with the same-run engine reference; the rapier row
/// carries its ratio to it, the analytic row has none; a plant that refuses the scenario is a
/// row with the reason, not a failure. Timings are only checked to be sane (positive, finite,
/// consistent with each other): speed itself is for the criterion benches.
#[test]
fn bench_reports_both_plants_against_the_engine_reference() {
    let o = uosl(&[
        "bench",
        "--json",
        "-q",
        "assets/scenarios/hover_trim.toml",
        "assets/scenarios/roll_bench.toml",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("bench --json is JSON");
    let engine = &v["engine_reference"];
    let engine_us = engine["us_per_step"].as_f64().unwrap();
    assert!(engine_us > 0.0 && engine_us.is_finite(), "{engine}");
    assert!(engine["passes"].as_u64().unwrap() >= 5);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in &runs[..2] {
        assert_eq!(r["scenario"], "hover_trim");
        assert_eq!(r["steps"], 3000);
        assert!(r["passes"].as_u64().unwrap() >= 5);
        let us = r["us_per_step"].as_f64().unwrap();
        let rtf = r["real_time_factor"].as_f64().unwrap();
        // 3000 steps of 1 ms: real-time factor = 1 ms / (µs per step).
        assert!((rtf - 1e3 / us).abs() < 1e-9 * rtf, "{r}");
        assert!(r["skipped"].is_null(), "{r}");
    }
    assert!(runs[0]["vs_engine"].is_null());
    let ratio = runs[1]["vs_engine"].as_f64().unwrap();
    let rapier_us = runs[1]["us_per_step"].as_f64().unwrap();
    assert!((ratio - rapier_us / engine_us).abs() < 1e-12 * ratio);
    // The analytic plant refuses the roll bench: a row that says why.
    assert!(runs[2]["skipped"].as_str().unwrap().contains("roll_bench"));
    assert!(runs[3]["skipped"].is_null());
    // A missing scenario is a clear error.
    let o = uosl(&["bench", "-q", "nope.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.toml"), "{}", stderr(&o));
}

/// What a killed run left (a partial output directory, a partial `--rrd` file) is removed by the
/// next run beside it, and a directory uosl did not write is refused rather than overwritten.
#[test]
fn stale_partials_are_removed_and_foreign_directories_refused() {
    let dir = tmpdir("stale");
    // Above Linux's largest pid (4194304): no such process can exist.
    let dead = 4_194_305u32;
    let stale_dir = dir.join(format!(".run.partial-{dead}"));
    std::fs::create_dir_all(&stale_dir).unwrap();
    std::fs::write(stale_dir.join("trajectory.csv"), "t\n").unwrap();
    let stale_rrd = dir.join(format!(".hs.rrd.{dead}.partial"));
    std::fs::write(&stale_rrd, "x").unwrap();
    let out = dir.join("run");
    let rrd = dir.join("hs.rrd");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "duration=0.2",
        "--set",
        "record.plots=false",
        "--rrd",
        rrd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale_dir.exists() && !stale_rrd.exists());
    assert!(out.join("manifest.json").exists() && rrd.exists());
    // A non-empty directory without a manifest is not ours: refused, and left as it was.
    let foreign = dir.join("mine");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep me").unwrap();
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "duration=0.2",
        "--out",
        foreign.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not written by uosl"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "keep me"
    );
}
