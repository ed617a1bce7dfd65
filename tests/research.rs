//! The research configuration (docs/controller.md 9-10, docs/disturbances.md 7): gains by name,
//! the controller's own model, the paper's printed forms, position references and
//! trajectories, recorded disturbances, and the step-metric convention. Each is checked against
//! an independent expectation: a closed form, the model's own matrices, or another way of
//! producing the same input.

mod common;

use std::path::{Path, PathBuf};

use common::{fly, paper_params, tmpdir, uosl};
use nalgebra::{Vector2, Vector3};
use uosl::assemble;
use uosl::config::Scenario;
use uosl::drive::{LoadPathSettings, LoadTrajectory, PathKind};
use uosl::model::{Kinematics, State, Vector8};
use uosl::plant::PlantKind;
use uosl::record::Sample;
use uosl_controllers::cascade::{CableTorque, OuterCTerm, SwingLoopC};
use uosl_controllers::{
    CascadeController, CascadeGains, CascadeOptions, Controller, Estimate, MixerInverse, Reference,
    Wrench,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Writes a scenario file into `dir` with the bundled vehicle, returns its path.
fn write_scenario(dir: &Path, name: &str, body: &str) -> PathBuf {
    let vehicle = root().join("assets/vehicles/paper_quad.toml");
    let text = format!(
        "name = \"{name}\"\nvehicle = \"{}\"\n{body}",
        vehicle.display()
    );
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(&f, text).unwrap();
    f
}

fn load_with(f: &Path, sets: &[(&str, &str)]) -> Scenario {
    let sets: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::load_with(f, &sets).unwrap_or_else(|e| panic!("{e}"))
}

/// Settling time [s] of `x(t)` into ±10 % of its step from `x0` to `target`, from `t0`.
fn settling(
    samples: &[Sample],
    x: impl Fn(&Sample) -> f64,
    (t0, t1): (f64, f64),
    target: f64,
) -> f64 {
    let xs: Vec<(f64, f64)> = samples
        .iter()
        .filter(|s| s.time >= t0 - 1e-9 && s.time <= t1 + 1e-9)
        .map(|s| (s.time, x(s)))
        .collect();
    let band = 0.1 * (target - xs[0].1).abs();
    let last_out = xs
        .iter()
        .rposition(|(_, v)| (v - target).abs() > band)
        .expect("starts outside the band");
    xs[last_out + 1].0 - t0
}

const ATTITUDE_STEP: &str = r#"
duration = 1.5
[initial]
position = [0.0, 0.0, -10.0]
[plant]
kind = "analytic"
dt = 0.001
[output]
sample = 0.001
[controller]
kind = "proposed"
outer_loops = false
[[reference]]
t_start = 0.0
[[reference]]
t_start = 0.1
attitude_deg = [5.0, 0.0, 0.0]
"#;

/// Doubling the attitude loop's gains doubles its natural frequency (poles −k ± j, so
/// `ω_n = √(k² + 1) ≈ k`) and halves its settling time: the inner loop is an exact
/// feedback linearisation, so the roll error is the second-order response of Theorem 1. 10 %
/// allows for the load's coupling and the 1 ms sampling of the settling instant.
#[test]
fn doubling_the_attitude_gains_halves_the_settling_time() {
    let dir = tmpdir("gains-settling");
    let f = write_scenario(&dir, "attitude_step", ATTITUDE_STEP);
    let phi = |s: &Sample| s.state.q[3];
    let target = 5f64.to_radians();
    let base = settling(
        &fly(&load_with(&f, &[]), PlantKind::Analytic),
        phi,
        (0.1, 1.5),
        target,
    );
    let fast = load_with(
        &f,
        &[
            ("controller.gains.k_eta", "[27.2, 27.2, 10.4]"),
            ("controller.gains.kp_eta", "[27.2, 27.2, 10.4]"),
        ],
    );
    let fast = settling(&fly(&fast, PlantKind::Analytic), phi, (0.1, 1.5), target);
    let ratio = fast / base;
    assert!(
        (ratio - 0.5).abs() < 0.05,
        "settling {base:.4} s -> {fast:.4} s, ratio {ratio:.3}"
    );
}

/// Gains in the file are checked by name, length and sign, with the file and field in the
/// message; `--set` reaches them, and a set gain changes the flight.
#[test]
fn gains_are_checked_and_reach_the_controller() {
    let f = root().join("assets/scenarios/hover_swing.toml");
    let bad = [
        ("controller.gains.k_nope", "1.0", "has no gain `k_nope`"),
        (
            "controller.gains.k_xi_p",
            "[1.0, 1.0]",
            "expected 3 component",
        ),
        (
            "controller.gains.k_sigma",
            "[3.2, -1.0]",
            "must be finite and > 0",
        ),
        ("controller.gains.k_eta", "\"fast\"", "a number or an array"),
        ("controller.gains.warp.k", "1.0", "no controller `warp`"),
        (
            "controller.gains.geometric.k_xi_p",
            "[1, 1, 1]",
            "has no gain `k_xi_p`",
        ),
        (
            "controller.model.load_mass",
            "-0.1",
            "controller.model.load_mass",
        ),
    ];
    for (k, v, want) in bad {
        let e = Scenario::load_with(&f, &[(k.into(), v.into())])
            .expect_err(k)
            .to_string();
        assert!(e.contains("hover_swing.toml"), "{e}");
        assert!(e.contains(want), "{k}: {e}");
    }
    // Integral gains may be zero; loop gains may not.
    let ok = Scenario::load_with(
        &f,
        &[("controller.gains.pid.velocity_i".into(), "[0, 0, 0]".into())],
    );
    assert!(ok.is_ok(), "{:?}", ok.err());
    let base = fly(&load_with(&f, &[]), PlantKind::Analytic);
    let tuned = fly(
        &load_with(&f, &[("controller.gains.k_xi_p", "[1.2, 1.2, 1.0]")]),
        PlantKind::Analytic,
    );
    let last = |s: &[Sample]| s.last().unwrap().state.q;
    assert_ne!(last(&base), last(&tuned), "the gain must change the flight");
    // The same gain written as the controller's own sub-table is the same flight.
    let table = fly(
        &load_with(
            &f,
            &[("controller.gains.proposed.k_xi_p", "[1.2, 1.2, 1.0]")],
        ),
        PlantKind::Analytic,
    );
    assert_eq!(last(&tuned), last(&table));
}

/// Defaults written out explicitly are today's flight, bit for bit: the paper's gains and the
/// true vehicle as the believed model.
#[test]
fn default_gains_and_believed_truth_change_nothing() {
    let f = root().join("assets/scenarios/gust_step.toml");
    let base = fly(&load_with(&f, &[]), PlantKind::Analytic);
    let explicit = fly(
        &load_with(
            &f,
            &[
                ("controller.gains.k_eta", "[13.6, 13.6, 5.2]"),
                ("controller.gains.k_xi_p", "[1.4, 1.4, 4.0]"),
                ("controller.model.load_mass", "0.066"),
                ("controller.model.suspension_point", "[-0.12, 0.0, -0.05]"),
                ("controller.model.cable_length", "1.0"),
            ],
        ),
        PlantKind::Analytic,
    );
    assert_eq!(base.len(), explicit.len());
    for (a, b) in base.iter().zip(&explicit) {
        assert_eq!(a.state, b.state, "t = {}", a.time);
        assert_eq!(a.rotor_thrusts, b.rotor_thrusts);
    }
}

/// The controller flies what it believes, the plant the truth: a wrong believed hook offset
/// moves the cable torque the controller cancels by exactly `(L_b − L) × R_i^b F_t` at the same
/// estimate, and is recorded in metrics.json beside the truth.
#[test]
fn the_believed_model_is_the_controllers_alone() {
    let f = root().join("assets/scenarios/hover_swing.toml");
    let sc = load_with(&f, &[("controller.model.suspension_point", "[0, 0, 0]")]);
    let believed = assemble::controller_model(&sc);
    assert_eq!(believed.suspension_point, Vector3::zeros());
    assert_eq!(sc.params.suspension_point, Vector3::new(-0.12, 0.0, -0.05));
    let record = assemble::model_record(&sc).expect("recorded when told something else");
    assert_eq!(record.believed.suspension_point, [0.0; 3]);
    assert_eq!(record.truth.suspension_point, [-0.12, 0.0, -0.05]);
    assert!(assemble::model_record(&load_with(&f, &[])).is_none());
    // metrics.json has it only when the table says something.
    let dir = tmpdir("believed-json");
    let out = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--plant",
        "analytic",
        "--set",
        "controller.model.load_mass=0.1",
        "--out",
        dir.join("a").to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = std::fs::read_to_string(dir.join("a/metrics.json")).unwrap();
    assert!(json.contains("\"controller_model\"") && json.contains("\"load_mass\": 0.1"));
}

/// A hovering estimate with swing and rates, for the printed-form checks.
fn estimate() -> Estimate {
    Estimate {
        uav_velocity: Vector3::new(0.3, -0.2, 0.1),
        uav_position: Vector3::new(0.0, 0.0, -10.0),
        attitude: Vector3::new(0.2, -0.15, 0.6),
        attitude_rates: Vector3::new(0.8, -0.6, 1.1),
        swing_angles: Vector2::new(0.25, -0.3),
        swing_rates: Vector2::new(0.9, -1.2),
        cable_distance: None,
    }
}

fn command(o: CascadeOptions) -> uosl_controllers::Command {
    let p = paper_params();
    let mut c = CascadeController::new(p.controller_model(), CascadeGains::default(), o);
    let r = Reference {
        load_velocity: Vector3::new(0.5, 0.2, 0.0),
        ..Default::default()
    };
    c.update(&estimate(), &r, 1e-3)
}

/// The model's `C(q, q̇) q̇` at the estimate's state (docs/model.md 2.4).
fn model_coriolis() -> Vector8 {
    let p = paper_params();
    let e = estimate();
    let mut q = Vector8::zeros();
    let mut qd = Vector8::zeros();
    q.fixed_rows_mut::<3>(0).copy_from(&e.uav_position);
    q.fixed_rows_mut::<3>(3).copy_from(&e.attitude);
    q.fixed_rows_mut::<2>(6).copy_from(&e.swing_angles);
    qd.fixed_rows_mut::<3>(0).copy_from(&e.uav_velocity);
    qd.fixed_rows_mut::<3>(3).copy_from(&e.attitude_rates);
    qd.fixed_rows_mut::<2>(6).copy_from(&e.swing_rates);
    let s = State::new(q, qd);
    uosl::model::dynamics::coriolis(&p, &Kinematics::new(&p, &s), &s)
}

/// F19 as printed adds the model's own `C_ξ q̇` (rows 0-2 of the model's Coriolis vector) to
/// the desired tension, to round-off (1e-12 N against terms of 0.1 N).
#[test]
fn printed_outer_c_term_is_the_models_c_xi() {
    let corrected = command(CascadeOptions::default());
    let paper = command(CascadeOptions {
        outer_c_term: OuterCTerm::Paper,
        ..Default::default()
    });
    let c = model_coriolis();
    let d = paper.tension_desired - corrected.tension_desired;
    let want = Vector3::new(c[0], c[1], c[2]);
    assert!(want.norm() > 0.01, "a test with a visible term: {want}");
    assert!((d - want).norm() < 1e-12, "{d} vs {want}");
}

/// F12 as printed cancels the model's whole swing row `C_σ q̇` instead of the swing block's
/// `C̃_σ q̃̇ = m_p l² [sα cα β̇², −2 sα cα α̇ β̇]`: the virtual input moves by
/// `M_σ1⁻¹ (C_σ q̇ − C̃_σ q̃̇)`, `M_σ1 = m_p l² diag(1, cos²α)`, to round-off.
#[test]
fn printed_swing_loop_c_is_the_models_c_sigma() {
    let p = paper_params();
    let e = estimate();
    let corrected = command(CascadeOptions::default());
    let paper = command(CascadeOptions {
        swing_loop_c: SwingLoopC::Paper,
        ..Default::default()
    });
    let c = model_coriolis();
    let (mp, l) = (p.load_mass, p.cable_length);
    let (sa, ca) = e.swing_angles.x.sin_cos();
    let (ad, bd) = (e.swing_rates.x, e.swing_rates.y);
    let c_tilde = Vector2::new(
        mp * l * l * sa * ca * bd * bd,
        -2.0 * mp * l * l * sa * ca * ad * bd,
    );
    let extra = Vector2::new(c[6], c[7]) - c_tilde;
    let want = Vector2::new(extra.x / (mp * l * l), extra.y / (mp * l * l * ca * ca));
    let d = paper.swing_accel_virtual - corrected.swing_accel_virtual;
    assert!(want.norm() > 0.05, "a visible term: {want}");
    assert!((d - want).norm() < 1e-9, "{d} vs {want}");
}

/// F6 as printed rotates the inertial cable force the wrong way; in the paper's attitude step
/// (E1, 10°/30°) the yaw, commanded to 0, runs away (past 45°) while the corrected controller
/// holds it within 0.1°.
#[test]
fn printed_cable_torque_lets_yaw_run_away() {
    let f = root().join("assets/scenarios/attitude_step.toml");
    let max_yaw = |sc: &Scenario| {
        fly(sc, PlantKind::Rapier)
            .iter()
            .map(|s| s.state.q[5].abs().to_degrees())
            .fold(0.0, f64::max)
    };
    let corrected = max_yaw(&load_with(&f, &[]));
    let paper = max_yaw(&load_with(&f, &[("controller.cable_torque", "paper")]));
    assert!(corrected < 0.1, "corrected yaw {corrected}°");
    assert!(paper > 45.0, "printed F6 yaw only {paper}°");
    // The printed rotation is the transpose of the corrected one: the two agree at zero
    // attitude, which is why the typo hides in hover.
    let level = Estimate {
        attitude: Vector3::zeros(),
        attitude_rates: Vector3::zeros(),
        ..estimate()
    };
    let p = paper_params();
    let torque = |form| {
        let mut c = CascadeController::new(
            p.controller_model(),
            CascadeGains::default(),
            CascadeOptions {
                cable_torque: form,
                ..Default::default()
            },
        );
        c.update(&level, &Reference::default(), 1e-3).cable_torque
    };
    assert_eq!(torque(CableTorque::Corrected), torque(CableTorque::Paper));
}

/// F22 as printed: the thrusts it gives realise a collective and a yaw torque `1/l_r` = 4.44×
/// too large for `l_r = 0.225 m`, and the right roll and pitch torques (the allocation
/// matrix, applied to its thrusts, is the independent check).
#[test]
fn printed_mixer_is_off_by_one_over_the_arm() {
    let p = paper_params();
    let m = p.mixer().with_inverse(MixerInverse::Paper);
    let w = Wrench {
        collective: -13.6,
        torque: Vector3::new(0.1, -0.05, 0.02),
    };
    let got = p.mixer().wrench(&m.thrusts(&w));
    let k = 1.0 / p.arm_length;
    assert!((k - 4.444).abs() < 1e-3);
    assert!((got.collective - w.collective * k).abs() < 1e-12);
    assert!((got.torque.z - w.torque.z * k).abs() < 1e-12);
    assert!((got.torque.x - w.torque.x).abs() < 1e-12);
    assert!((got.torque.y - w.torque.y).abs() < 1e-12);
}

/// A position hold brings the load back to its point after a push: 5 cm/s of impulse on the
/// load moves it by more than 5 cm, and 12 s later it is back within 2 cm.
#[test]
fn a_position_hold_returns_the_load_after_a_push() {
    let dir = tmpdir("position-hold");
    let f = write_scenario(
        &dir,
        "hold",
        r#"
duration = 14.0
[initial]
position = [0.0, 0.0, -10.0]
[plant]
kind = "analytic"
[controller]
kind = "proposed"
[[reference]]
t_start = 0.0
load_position = [-0.12, 0.0, -9.05]
[[pushes]]
t = 1.0
impulse = [0.0, 0.05, 0.0]
duration_s = 0.1
"#,
    );
    let s = fly(&load_with(&f, &[]), PlantKind::Analytic);
    let err = |s: &Sample| s.load_position_error().expect("a position reference");
    assert!(err(&s[0]) < 1e-9, "starts on its point: {}", err(&s[0]));
    let peak = s.iter().map(err).fold(0.0, f64::max);
    assert!(peak > 0.05, "the push moves the load: {peak}");
    let end = err(s.last().unwrap());
    assert!(end < 0.02, "back within 2 cm: {end} m (peak {peak} m)");
}

/// A force pulse from a CSV file is the same input as the same `[[pushes]]` pulse: the
/// trajectories agree to round-off (both deliver each step's exact share of the impulse).
#[test]
fn a_csv_force_equals_a_push() {
    let dir = tmpdir("csv-push");
    std::fs::write(
        dir.join("pulse.csv"),
        "t,fx,fy,fz\n1.0,0,0,0\n1.0,0.5,-0.25,0\n1.2,0.5,-0.25,0\n1.2,0,0,0\n",
    )
    .unwrap();
    let common = r#"
duration = 4.0
[initial]
position = [0.0, 0.0, -10.0]
swing_deg = [5.0, 0.0]
[plant]
kind = "analytic"
[controller]
kind = "proposed"
"#;
    let push = write_scenario(
        &dir,
        "push",
        &format!("{common}[[pushes]]\nt = 1.0\nimpulse = [0.1, -0.05, 0.0]\nduration_s = 0.2\n"),
    );
    let csv = write_scenario(
        &dir,
        "csv",
        &format!("{common}[[disturbances.force_file]]\nfile = \"pulse.csv\"\nbody = \"load\"\n"),
    );
    let a = fly(&load_with(&push, &[]), PlantKind::Analytic);
    let b = fly(&load_with(&csv, &[]), PlantKind::Analytic);
    let grid = |s: &[Sample]| s.iter().filter(|x| x.on_grid).copied().collect::<Vec<_>>();
    let (a, b) = (grid(&a), grid(&b));
    assert_eq!(a.len(), b.len());
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(&b) {
        worst = worst.max((x.state.q - y.state.q).amax());
        worst = worst.max((x.state.qdot - y.state.qdot).amax());
    }
    let moved = (a.last().unwrap().state.q - a[0].state.q).amax();
    assert!(moved > 1e-3, "the pulse acts: {moved}");
    assert!(worst < 1e-9, "CSV force vs push: {worst:e}");
}

/// A recorded wind replaces the wind model and reaches the drag; bad time series are errors
/// naming the file and the line.
#[test]
fn recorded_series_run_and_bad_ones_name_the_line() {
    let sc = common::scenario("recorded_gust");
    let s = fly(&sc, PlantKind::Analytic);
    let at = |t: f64| s.iter().find(|x| x.time >= t - 1e-9).unwrap();
    // gust_wind.csv: 4 m/s from the north at 4.5 s (the 1-cosine gust's peak).
    assert!(
        (at(4.5).air.wind.x - 4.0).abs() < 1e-9,
        "{}",
        at(4.5).air.wind
    );
    // load_force.csv: 0.4 N east between 2 and 2.2 s, plus the load's drag.
    assert!((at(2.1).external.load_force.y - 0.4).abs() < 1e-2);
    let dir = tmpdir("bad-series");
    let cases = [
        (
            "t,fx,fy,fz\n0,0,0,0\n2,1,1,1\n1,0,0,0\n",
            ":4:",
            "before the previous row",
        ),
        (
            "t,fx,fy,fz\n0,0,0,0\n1,NaN,0,0\n",
            ":3:",
            "not a finite number",
        ),
        ("t,fx,fy\n0,0,0\n1,0,0\n", ":1:", "missing column `fz`"),
        (
            "t,fx,fy,fz,fw\n0,0,0,0,0\n1,0,0,0,0\n",
            ":1:",
            "unknown column `fw`",
        ),
        ("t,fx,fy,fz\n-1,0,0,0\n1,0,0,0\n", ":2:", "negative"),
        (
            "t,fx,fy,fz\n0,0,0,0\n1,0,x,0\n",
            ":3:",
            "`fy` = `x` is not a number",
        ),
        ("t,fx,fy,fz\n0,0,0,0\n1,0,0\n", ":3:", "not a valid CSV row"),
        (
            "t,fx,fy,fz,tx\n0,0,0,0,0\n1,0,0,0,0\n",
            ":1:",
            "give all of the columns tx, ty, tz",
        ),
    ];
    for (i, (csv, line, why)) in cases.iter().enumerate() {
        let name = format!("bad{i}.csv");
        std::fs::write(dir.join(&name), csv).unwrap();
        let f = write_scenario(
            &dir,
            &format!("s{i}"),
            &format!(
                "duration = 1.0\n[controller]\n[[disturbances.force_file]]\nfile = \"{name}\"\nbody = \"uav\"\n"
            ),
        );
        let e = Scenario::load(&f).expect_err(why).to_string();
        // The scenario's field first, then the data file's line.
        assert!(e.contains(&format!("s{i}.toml")), "case {i}: {e}");
        assert!(
            e.contains("disturbances.force_file[0].file"),
            "case {i}: {e}"
        );
        assert!(e.contains(&format!("{name}{line}")), "case {i}: {e}");
        assert!(e.contains(why), "case {i}: {e}");
    }
    // The CLI exits non-zero with the same message.
    let f = dir.join("s0.toml");
    let out = uosl(&[
        "simulate",
        f.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad0.csv:4:"));
}

/// The minimum-snap path: one leg is the closed-form rest-to-rest septic
/// `35s⁴ − 84s⁵ + 70s⁶ − 20s⁷`; through several waypoints it passes each at its time, is
/// continuous to the 6th derivative (checked by finite differences of the 2nd across each
/// knot) and has less snap than stopping at every waypoint (its optimality, against the one
/// other path with the same end conditions).
#[test]
fn min_snap_paths_are_right() {
    let one = LoadTrajectory::new(&LoadPathSettings::Waypoints {
        points: vec![Vector3::zeros(), Vector3::new(2.0, -1.0, 0.5)],
        times: vec![1.0, 3.0],
        kind: PathKind::MinSnap,
    })
    .unwrap();
    for k in 0..=20 {
        let s = k as f64 / 20.0;
        let blend = s.powi(4) * (35.0 - 84.0 * s + 70.0 * s * s - 20.0 * s.powi(3));
        let p = one.at(1.0 + 2.0 * s).position;
        assert!(
            (p - Vector3::new(2.0, -1.0, 0.5) * blend).norm() < 1e-12,
            "{s}: {p}"
        );
    }
    let points: Vec<Vector3<f64>> = [
        [0.0, 0.0, 0.0],
        [4.0, 0.0, 0.0],
        [4.0, 4.0, -1.0],
        [0.0, 5.0, 0.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p))
    .collect();
    let times = vec![0.0, 3.0, 7.0, 9.0];
    let path = |kind| {
        LoadTrajectory::new(&LoadPathSettings::Waypoints {
            points: points.clone(),
            times: times.clone(),
            kind,
        })
        .unwrap()
    };
    let snap = path(PathKind::MinSnap);
    for (p, t) in points.iter().zip(&times) {
        assert!((snap.at(*t).position - p).norm() < 1e-9);
    }
    for t in [3.0, 7.0] {
        let h = 1e-4;
        let (a, b) = (snap.at(t - h).acceleration, snap.at(t + h).acceleration);
        assert!(
            (a - b).norm() < 1e-2,
            "acceleration jumps at {t}: {a} vs {b}"
        );
        let (v0, v1) = (snap.at(t - h).velocity, snap.at(t + h).velocity);
        assert!((v0 - v1).norm() < 1e-3);
    }
    // ∫‖snap‖² by fourth differences of the position (h = 2 ms).
    let cost = |p: &LoadTrajectory| {
        let h = 2e-3;
        let n = ((times[3] - times[0]) / h) as usize;
        (2..n - 2)
            .map(|i| {
                let t = times[0] + i as f64 * h;
                let d4 = p.at(t - 2.0 * h).position - p.at(t - h).position * 4.0
                    + p.at(t).position * 6.0
                    - p.at(t + h).position * 4.0
                    + p.at(t + 2.0 * h).position;
                (d4 / h.powi(4)).norm_squared() * h
            })
            .sum::<f64>()
    };
    let (a, b) = (cost(&snap), cost(&path(PathKind::Stops)));
    assert!(a < b, "min snap {a} vs stops {b}");
}

/// The bundled square: the load follows it within 45 cm (1.1 m/s legs behind a velocity loop of
/// 0.7 s time constant), ends within 5 cm of its point, and the desired path is in the CSV.
#[test]
fn the_waypoint_square_is_flown() {
    let sc = common::scenario("waypoints");
    let a = fly(&sc, PlantKind::Analytic);
    let max_err = a
        .iter()
        .filter_map(Sample::load_position_error)
        .fold(0.0, f64::max);
    assert!(max_err < 0.45, "max error {max_err} m");
    let end = a.last().unwrap();
    assert!(end.load_position_error().unwrap() < 0.05);
    let dir = tmpdir("waypoints-csv");
    let out = uosl(&[
        "simulate",
        "assets/scenarios/waypoints.toml",
        "--plant",
        "analytic",
        "--rrd",
        dir.join("w.rrd").to_str().unwrap(),
        "--out",
        dir.join("w").to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("w/trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(",xp_x_d,xp_y_d,xp_z_d,load_pos_err"),
        "{header}"
    );
}

/// Step metrics measure the band against the step (python-control's `step_info`): a step from
/// 1.5 back to 0 settles, and a step from rest is unchanged.
#[test]
fn a_step_back_to_zero_settles() {
    use uosl::metrics::{compute, MetricDef, MetricKind, Signal};
    let dir = tmpdir("step-back");
    let f = write_scenario(
        &dir,
        "back",
        r#"
duration = 12.0
[initial]
position = [0.0, 0.0, -10.0]
[plant]
kind = "analytic"
[controller]
kind = "proposed"
[[reference]]
t_start = 0.0
load_velocity = [0.0, 1.5, 0.0]
[[reference]]
t_start = 6.0
load_velocity = [0.0, 0.0, 0.0]
"#,
    );
    let s = fly(&load_with(&f, &[]), PlantKind::Analytic);
    let def = |t_start: f64, t_end: f64, target: f64| MetricDef {
        name: "step".into(),
        kind: MetricKind::Step,
        signal: Signal::LoadVy,
        t_start,
        t_end,
        target,
        band: 0.1,
        paper: Default::default(),
    };
    let back = compute(&s, &def(6.0, 12.0, 0.0));
    let t = back.values["settling_s"];
    assert!(
        t.is_finite() && t > 0.5 && t < 6.0,
        "step back settles: {t}"
    );
    let up = compute(&s, &def(0.0, 6.0, 1.5));
    let t_up = up.values["settling_s"];
    // From rest (x₀ = 0) the band is 10 % of the target, as before.
    let by_hand = settling(&s, |x| x.load_velocity.y, (0.0, 6.0), 1.5);
    assert!((t_up - by_hand).abs() < 1e-12, "{t_up} vs {by_hand}");
}

/// docs/controller.md's gains table and the code agree both ways: every gain of every
/// controller is documented, and every documented name is a gain of that controller.
#[test]
fn every_gain_is_documented() {
    use uosl::drive::ControllerKind;
    let doc = std::fs::read_to_string(root().join("docs/controller.md")).unwrap();
    for k in ControllerKind::all() {
        for g in k.gains() {
            assert!(
                doc.contains(&format!("| `{}` |", g.name)),
                "{k}: gain `{}` is not in docs/controller.md",
                g.name
            );
        }
    }
    let mut rows = 0;
    for line in doc.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 4 || !cells[2].starts_with('`') {
            continue;
        }
        let name = cells[2].trim_matches('`');
        let kinds: Vec<ControllerKind> = match cells[1] {
            "every controller" => ControllerKind::all().collect(),
            c => match ControllerKind::from_name(c) {
                Some(k) => vec![k],
                None => continue,
            },
        };
        for k in kinds {
            assert!(
                k.gains().any(|g| g.name == name),
                "docs/controller.md lists `{name}` for {k}, which has no such gain"
            );
        }
        rows += 1;
    }
    assert!(rows >= 18, "the table was found ({rows} rows)");
}

/// `compare` gives each controller its own gains table: a geometric gain changes the geometric
/// run only.
#[test]
fn compare_applies_each_controllers_gains() {
    let dir = tmpdir("compare-gains");
    let run = |name: &str, sets: &[&str]| {
        let out_dir = dir.join(name);
        let mut args = vec![
            "compare",
            "assets/scenarios/hover_swing.toml",
            "--controllers",
            "proposed,geometric",
            "--plant",
            "analytic",
            "--set",
            "record.plots=false",
            "--out",
            out_dir.to_str().unwrap(),
            "-q",
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        let out = uosl(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let read = |c: &str| std::fs::read(out_dir.join(c).join("trajectory.csv")).unwrap();
        (read("proposed"), read("geometric"))
    };
    let (p0, g0) = run("base", &[]);
    let (p1, g1) = run("tuned", &["controller.gains.geometric.k_v=[3.0, 3.0, 6.0]"]);
    assert_eq!(p0, p1, "the proposed run has its own (default) gains");
    assert_ne!(g0, g1, "the geometric run takes its table");
}

/// The minimum-snap path against an independent formulation: the quadratic programme itself,
/// `min Σ ∫‖ξ⁽⁴⁾‖² dt` over septic legs with only what finiteness needs imposed (positions at
/// every knot, continuity of derivatives 1-3, rest at both ends), solved through its KKT
/// system. Its optimum makes derivatives 4-6 continuous by itself; the closed form imposes
/// them. The two must be the same path (1e-6 m, the conditioning of a 4-leg KKT system).
#[test]
fn min_snap_matches_the_quadratic_programme() {
    use nalgebra::{DMatrix, DVector};
    let xs = [-0.12, 3.88, 3.88, -0.12, -0.12];
    let times = [0.0, 6.0, 12.0, 18.0, 24.0];
    let n = xs.len() - 1;
    let fall = |m: usize, j: usize| -> f64 { ((m + 1 - j)..=m).map(|k| k as f64).product() };
    let d = |m: usize, j: usize, s: f64| {
        if j > m {
            0.0
        } else {
            fall(m, j) * s.powi((m - j) as i32)
        }
    };
    let dur: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let size = 8 * n;
    let mut h = DMatrix::<f64>::zeros(size, size);
    for (i, t) in dur.iter().enumerate() {
        for a in 4..8 {
            for b in 4..8 {
                h[(8 * i + a, 8 * i + b)] =
                    fall(a, 4) * fall(b, 4) / (a + b - 7) as f64 / t.powi(7);
            }
        }
    }
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    for i in 0..n {
        rows.push(((0..8).map(|m| (8 * i + m, d(m, 0, 0.0))).collect(), xs[i]));
        rows.push((
            (0..8).map(|m| (8 * i + m, d(m, 0, 1.0))).collect(),
            xs[i + 1],
        ));
    }
    for j in 1..=3 {
        rows.push(((0..8).map(|m| (m, d(m, j, 0.0))).collect(), 0.0));
        rows.push((
            (0..8).map(|m| (8 * (n - 1) + m, d(m, j, 1.0))).collect(),
            0.0,
        ));
        for k in 1..n {
            let mut r: Vec<(usize, f64)> = (0..8)
                .map(|m| (8 * (k - 1) + m, d(m, j, 1.0) / dur[k - 1].powi(j as i32)))
                .collect();
            r.extend((0..8).map(|m| (8 * k + m, -d(m, j, 0.0) / dur[k].powi(j as i32))));
            rows.push((r, 0.0));
        }
    }
    let nc = rows.len();
    let mut kkt = DMatrix::<f64>::zeros(size + nc, size + nc);
    let mut rhs = DVector::<f64>::zeros(size + nc);
    kkt.view_mut((0, 0), (size, size)).copy_from(&(h * 2.0));
    for (ri, (r, b)) in rows.iter().enumerate() {
        for &(col, v) in r {
            kkt[(size + ri, col)] = v;
            kkt[(col, size + ri)] = v;
        }
        rhs[size + ri] = *b;
    }
    let sol = kkt.lu().solve(&rhs).expect("the KKT system is regular");
    let path = LoadTrajectory::new(&LoadPathSettings::Waypoints {
        points: xs.iter().map(|&x| Vector3::new(x, 0.0, 0.0)).collect(),
        times: times.to_vec(),
        kind: PathKind::MinSnap,
    })
    .unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..=480 {
        let t = k as f64 * 0.05;
        let i = ((t / 6.0) as usize).min(n - 1);
        let s = (t - times[i]) / dur[i];
        let qp: f64 = (0..8).map(|m| sol[8 * i + m] * d(m, 0, s)).sum();
        worst = worst.max((path.at(t).position.x - qp).abs());
    }
    assert!(worst < 1e-6, "closed form vs QP: {worst:e} m");
}

/// A trajectory from a CSV file: positions interpolated linearly, the velocity columns used when
/// given; the load follows it; a bad row is the scenario field's error naming the file and line.
#[test]
fn a_csv_trajectory_is_flown_and_checked() {
    let dir = tmpdir("csv-path");
    let mut csv = String::from("# a 2 m move north in 8 s, then hold\nt,x,y,z,vx,vy,vz\n");
    for k in 0..=80 {
        let t = k as f64 * 0.1;
        let s = t / 8.0;
        let blend = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let rate = 30.0 * s * s * (1.0 - s) * (1.0 - s) / 8.0;
        csv.push_str(&format!(
            "{t},{},0,-9.05,{},0,0\n",
            -0.12 + 2.0 * blend,
            2.0 * rate
        ));
    }
    std::fs::write(dir.join("path.csv"), &csv).unwrap();
    let f = write_scenario(
        &dir,
        "csvpath",
        "duration = 14.0\n[initial]\nposition = [0.0, 0.0, -10.0]\n[plant]\nkind = \"analytic\"\n[controller]\n[trajectory]\nfile = \"path.csv\"\n",
    );
    let s = fly(&load_with(&f, &[]), PlantKind::Analytic);
    let mid = s.iter().find(|x| x.time >= 4.0 - 1e-9).unwrap();
    let r = mid.reference.unwrap();
    assert!(
        (r.load_position.unwrap().x - 0.88).abs() < 1e-9,
        "{:?}",
        r.load_position
    );
    assert!((r.load_velocity.x - 2.0 * 30.0 / 16.0 / 8.0).abs() < 1e-9);
    let end = s.last().unwrap();
    assert!(
        (end.load_position.x - 1.88).abs() < 0.05,
        "{}",
        end.load_position
    );
    std::fs::write(dir.join("bad.csv"), "t,x,y,z\n0,0,0,0\n1,NaN,0,0\n").unwrap();
    let bad = write_scenario(
        &dir,
        "badpath",
        "duration = 1.0\n[controller]\n[trajectory]\nfile = \"bad.csv\"\n",
    );
    let e = Scenario::load(&bad).unwrap_err().to_string();
    assert!(
        e.contains("badpath.toml") && e.contains("trajectory.file") && e.contains("bad.csv:3:"),
        "{e}"
    );
}

/// A vehicle file alone (what `uosl.controllers.Proposed("vehicle.toml")` is built for) is the
/// scenario written out by hand with that vehicle, a 1 s duration and the default
/// `[controller]`: the same flight bit for bit, on either plant, with set fields reaching it and
/// bad ones naming the vehicle file. A scenario file given to the same loader is loaded as such.
#[test]
fn a_vehicle_file_alone_is_the_default_closed_loop_around_it() {
    let vehicle = root().join("assets/vehicles/paper_quad.toml");
    let dir = tmpdir("around_vehicle");
    let written = write_scenario(&dir, "paper_quad", "duration = 1.0\n[controller]\n");
    let gain = [(
        "controller.gains.k_xi_p".to_string(),
        "[1.2, 1.2, 1.0]".to_string(),
    )];
    for sets in [&[][..], &gain[..]] {
        let around = Scenario::load_scenario_or_vehicle(&vehicle, sets).expect("a vehicle file");
        let by_hand = Scenario::load_with(&written, sets).unwrap();
        assert_eq!(around.name, "paper_quad");
        assert_eq!(around.duration, 1.0);
        for plant in [PlantKind::Analytic, PlantKind::Rapier] {
            let (a, b) = (fly(&around, plant), fly(&by_hand, plant));
            assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.state, y.state, "{plant:?} t = {}", x.time);
                assert_eq!(x.rotor_thrusts, y.rotor_thrusts);
            }
            // The hover holds: the load, hanging at rest under the trimmed vehicle, stays where
            // it started to round-off (measured: 1e-16 m analytic, 3e-13 m rapier, in 1 s).
            let start = a[0].load_position;
            let drift = a
                .iter()
                .map(|s| (s.load_position - start).norm())
                .fold(0.0, f64::max);
            assert!(drift < 1e-9, "{plant:?}: the load moved {drift} m");
        }
    }
    let e = Scenario::load_scenario_or_vehicle(
        &vehicle,
        &[("controller.gains.k_nope".into(), "1.0".into())],
    )
    .expect_err("no such gain")
    .to_string();
    assert!(e.contains("paper_quad.toml") && e.contains("k_nope"), "{e}");
    let sc = root().join("assets/scenarios/hover_swing.toml");
    let as_scenario = Scenario::load_scenario_or_vehicle(&sc, &[]).unwrap();
    assert_eq!(
        format!("{as_scenario:?}"),
        format!("{:?}", Scenario::load(&sc).unwrap())
    );
}
