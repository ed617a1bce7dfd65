//! The paper's controller against the analytic model (the decoupler property and the inner
//! loop's Lyapunov function), and every bundled experiment with bounds on its metrics.

mod common;

use nalgebra::{SMatrix, SVector, Vector3};
use uosl::assemble::RunOptions;
use uosl::config::Scenario;
use uosl::drive::ControllerKind;
use uosl::environment::perfect_estimate;
use uosl::experiment::{run_to_dir, RunOutput};
use uosl::model::{self, Kinematics, State, Vector8};
use uosl::plant::PlantKind;
use uosl_controllers::cascade::inversions::swing_from_tension;
use uosl_controllers::cascade::CascadeOptions;
use uosl_controllers::{CascadeController, CascadeGains, Controller, Reference, Wrench};

fn sheet_state() -> State {
    let q = Vector8::from_column_slice(&[0.0, 0.0, -5.0, 0.05, -0.08, 0.3, 0.1, -0.15]);
    let qd = Vector8::from_column_slice(&[0.2, -0.1, 0.05, 0.1, -0.2, 0.05, 0.3, -0.2]);
    State::new(q, qd)
}

/// docs/controller.md 3 step 5: at η = η_d and η̈ = 0 the plant returns ξ̈ = ξ̈_d, σ̈ = σ̈_cmd and
/// F_t = F_td. The plant side is the full 8-DOF model: with η̈ fixed at 0 its ξ and σ rows form
/// a 5×5 system that the torque does not enter. Tolerance 1e-9 (the sheet saw 2e-12).
#[test]
fn decoupler_property_on_the_model() {
    let p = common::paper_params();
    let opts = CascadeOptions {
        max_swing: 1.4,
        max_tilt: 1.4,
        ..CascadeOptions::default()
    };
    let mut c = CascadeController::new(p.controller_model(), CascadeGains::default(), opts);
    let r = Reference {
        load_velocity: Vector3::new(0.07, -0.42, -0.03),
        yaw: 0.3,
        ..Reference::default()
    };
    let mut s = sheet_state();
    // η_d depends on the attitude only weakly (through R in R̈L and ψ): iterate to η = η_d.
    let mut cmd = c.update(&perfect_estimate(&s), &r, 1e-3);
    for _ in 0..60 {
        s.q.fixed_rows_mut::<3>(3).copy_from(&cmd.attitude_desired);
        cmd = c.update(&perfect_estimate(&s), &r, 1e-3);
    }
    assert!((s.attitude() - cmd.attitude_desired).norm() < 1e-13);
    assert!(!cmd.saturated);
    let k = Kinematics::new(&p, &s);
    let m = model::mass_matrix(&p, &k);
    let wrench = Wrench {
        collective: cmd.collective,
        torque: Vector3::zeros(),
    };
    let rhs = model::generalized_force(&p, &k, &wrench, &Default::default())
        - model::coriolis(&p, &k, &s)
        - model::gravity(&p, &k);
    let idx = [0, 1, 2, 6, 7];
    let a = SMatrix::<f64, 5, 5>::from_fn(|i, j| m[(idx[i], idx[j])]);
    let b = SVector::<f64, 5>::from_fn(|i, _| rhs[idx[i]]);
    let x = a.lu().solve(&b).unwrap();
    let mut qdd = Vector8::zeros();
    for (i, &j) in idx.iter().enumerate() {
        qdd[j] = x[i];
    }
    let hook_accel = qdd.fixed_rows::<3>(0) + k.hook_accel_bias;
    assert!(
        (hook_accel - cmd.hook_accel_desired).norm() < 1e-9,
        "{hook_accel} vs {}",
        cmd.hook_accel_desired
    );
    assert!((qdd.fixed_rows::<2>(6) - cmd.swing_accel_cmd).norm() < 1e-9);
    let ft = model::tension(&p, &k, &qdd, &Default::default());
    let (_, ftd) = swing_from_tension(&cmd.tension_desired);
    assert!((k.cable_direction.dot(&ft) - ftd).abs() < 1e-9);
}

fn load(name: &str) -> Scenario {
    let path = format!(
        "{}/assets/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scenario::load(std::path::Path::new(&path)).unwrap()
}

fn run(sc: &Scenario, plant: PlantKind, controller: Option<ControllerKind>) -> RunOutput {
    let dir = std::env::temp_dir().join(format!(
        "uosl-ctl-{}-{}-{:?}-{:?}",
        std::process::id(),
        sc.name,
        plant,
        controller
    ));
    let o = RunOptions {
        plant,
        controller,
        ..RunOptions::of(sc)
    };
    run_to_dir(sc, &o, &dir, &mut |_, _| {}).unwrap()
}

fn metric(r: &RunOutput, name: &str, value: &str) -> f64 {
    let m = r
        .metrics
        .metrics
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no metric {name}"));
    m.values[value]
}

/// Theorem 1: on the analytic model (exact inversion) V = ½|e_η|² + ½|e_pη|² never grows
/// along a constant-reference attitude step. Sampled every step at 1 kHz control: the
/// zero-order hold may add round-off-sized increases only (tolerance 1e-9 V(0)).
#[test]
fn inner_loop_lyapunov_function_decreases() {
    let mut sc = load("attitude_step");
    let uosl::config::Drive::ClosedLoop(cl) = &mut sc.drive else {
        panic!("attitude_step is closed loop")
    };
    for seg in &mut cl.reference {
        seg.ramp = 0.0; // a raw step: V(0) > 0 and η̇_d = η̈_d = 0
    }
    let o = RunOptions {
        plant: PlantKind::Analytic,
        sample: sc.dt(),
        ..RunOptions::of(&sc)
    };
    let dir = std::env::temp_dir().join(format!("uosl-lyap-{}", std::process::id()));
    let out = run_to_dir(&sc, &o, &dir, &mut |_, _| {}).unwrap();
    let k = CascadeGains::default().k_eta;
    let v: Vec<f64> = out
        .trajectory
        .samples
        .iter()
        .filter(|s| s.time >= 0.5)
        .map(|s| {
            let eta_d = s.command.unwrap().attitude_desired;
            let e = eta_d - s.state.attitude();
            let ep = -s.state.attitude_rates() + k.component_mul(&e);
            0.5 * (e.norm_squared() + ep.norm_squared())
        })
        .collect();
    let v0 = v[0];
    assert!(
        v0 > 0.1,
        "the step must start far from equilibrium: V0 = {v0}"
    );
    for (i, w) in v.windows(2).enumerate() {
        assert!(
            w[1] <= w[0] + 1e-9 * v0,
            "V grew at sample {i}: {} -> {}",
            w[0],
            w[1]
        );
    }
    // Converged to the floor the 1 kHz zero-order hold leaves while the free load swings
    // (measured 1.0e-8 V0 after 4.5 s): bound 1e-6.
    assert!(*v.last().unwrap() < 1e-6 * v0);
}

#[test]
fn e1_attitude_step_proposed_beats_geometric() {
    let sc = load("attitude_step");
    let p = run(&sc, PlantKind::Rapier, Some(ControllerKind::PROPOSED));
    let g = run(
        &sc,
        PlantKind::Rapier,
        Some(common::controller("geometric")),
    );
    for axis in ["roll error", "pitch error", "yaw error"] {
        let (rp, rg) = (metric(&p, axis, "rms"), metric(&g, axis, "rms"));
        // Measured 0.0004-0.005° (proposed) vs 0.08-0.17° (geometric, the paper's order of
        // magnitude). Bounds: proposed below the paper's own 0.05-0.14°, and below geometric.
        assert!(rp < 0.05, "{axis}: proposed {rp}°");
        assert!(rp < rg, "{axis}: proposed {rp}° vs geometric {rg}°");
        assert!(rg < 1.0, "{axis}: geometric {rg}° (it must still track)");
    }
}

#[test]
fn e3_e4_flight_metrics_within_bounds() {
    for (name, l) in [("flight_L012", 0.12), ("flight_L018", 0.18)] {
        let sc = load(name);
        let p = run(&sc, PlantKind::Rapier, Some(ControllerKind::PROPOSED));
        for step in ["east velocity step", "north velocity step"] {
            // Paper: 2.2-3.0 s and 11-20 %; our SIM (docs/controller.md 8): 3.2 s, ~20 %. Bounds
            // leave room for both: settling 1.5-4.5 s, overshoot below 35 %.
            let ts = metric(&p, step, "settling_s");
            let os = metric(&p, step, "overshoot_pct");
            assert!((1.5..4.5).contains(&ts), "{name} {step}: settling {ts} s");
            assert!(os < 35.0, "{name} {step}: overshoot {os} %");
        }
        // Swing RMS over the flight: paper 1.5-2.4°; bound 3°.
        assert!(
            metric(&p, "swing alpha", "rms") < 3.0 && metric(&p, "swing beta", "rms") < 3.0,
            "{name} L={l}"
        );
        // Hover-phase tension estimate within 5 % of the plant's true tension and of m_p g.
        let mg = sc.params.load_mass * sc.params.gravity;
        let est = metric(&p, "tension estimate, hover", "mean");
        let truth = metric(&p, "true tension, hover", "mean");
        assert!(
            (est - truth).abs() < 0.05 * truth && (est - mg).abs() < 0.05 * mg,
            "{name}: {est} vs {truth}, {mg}"
        );
        assert!(metric(&p, "tension estimate error, hover", "rms") < 0.05 * mg);
        // BS, ignoring the offset, swings the load more (the paper: "fails to maintain
        // stable flight"; here it stays flying, see the closing note).
        let b = run(
            &sc,
            PlantKind::Rapier,
            Some(common::controller("backstepping")),
        );
        assert!(
            b.metrics.swing_rms_beta_deg > 1.5 * p.metrics.swing_rms_beta_deg,
            "{name}"
        );
    }
}

#[test]
fn e2_roll_bench_proposed_reduces_the_oscillation() {
    let sc = load("roll_bench");
    let r = run(&sc, PlantKind::Rapier, None);
    assert_eq!(r.label, "backstepping_then_proposed");
    // BS ignores the offset: a static roll error from the load's torque (measured 1.85°;
    // bound 1-5°, the paper saw 4.58° on its bench).
    let bias = metric(&r, "BS, static load", "mean");
    assert!((1.0..5.0).contains(&bias), "BS static error {bias}°");
    // The paper's claim: the proposed controller oscillates less about the mean while the load
    // swings (paper: std 0.54° vs 0.75°).
    let (bs, pr) = (
        metric(&r, "BS, swinging", "std"),
        metric(&r, "proposed, swinging", "std"),
    );
    assert!(pr < bs, "proposed std {pr}° vs BS {bs}°");
    assert!(metric(&r, "proposed, swinging", "mean").abs() < 0.1);
    // The load really swings in both phases (the bench cannot damp it).
    assert!(
        metric(&r, "swing while BS", "max_osc") > 5.0
            && metric(&r, "swing while proposed", "max_osc") > 5.0
    );
    // The analytic model refuses the bench.
    assert!(uosl::assemble::plant(&sc, PlantKind::Analytic).is_err());
    // ... and so does validate, rather than run the scenario with the bench dropped.
    assert!(uosl::validate::validate(&sc, &mut |_| {}).is_err());
}
