//! The paper's controller in closed loop on both plants.

use uosl::assemble::RunOptions;
use uosl::config::Scenario;
use uosl::experiment::run_to_dir;
use uosl::plant::PlantKind;
use uosl::record::Trajectory;

fn run(name: &str, kind: PlantKind) -> (Scenario, Trajectory) {
    let path = format!(
        "{}/assets/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let sc = Scenario::load(std::path::Path::new(&path)).unwrap();
    static RUN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("uosl-cl-{}-{n}", std::process::id()));
    let o = RunOptions {
        plant: kind,
        ..RunOptions::of(&sc)
    };
    let out = run_to_dir(&sc, &o, &dir, &mut |_, _| {}).unwrap();
    (sc, out.trajectory)
}

#[test]
fn hover_with_initial_swing_settles_on_both_plants() {
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let (sc, t) = run("hover_swing", kind);
        let p = &sc.params;
        let mg = p.load_mass * p.gravity;
        // Issue bound: |σ| < 0.5° from 5 s on (measured 0.12° at 5 s, 0.12° at 6 s).
        for s in t.samples.iter().filter(|s| s.time >= 5.0) {
            let sw = s.state.swing_angles().amax().to_degrees();
            assert!(sw < 0.5, "{kind:?}: |σ| = {sw}° at {} s", s.time);
        }
        // In the settled hover the estimate, the plant's true tension and m_p g agree within
        // 5 % (the acceptance bound; measured < 0.1 %).
        for s in t.samples.iter().filter(|s| s.time >= 4.0) {
            let est = s
                .command
                .unwrap()
                .tension_scalar(&s.state.swing_angles())
                .unwrap();
            let truth = s.tension();
            assert!(
                (est - truth).abs() < 0.05 * mg,
                "{kind:?} t={}: est {est}, true {truth}",
                s.time
            );
            assert!(
                (est + mg).abs() < 0.05 * mg,
                "{kind:?} t={}: est {est}",
                s.time
            );
        }
        // The swing really started at 10°.
        assert!(t.samples[0].state.swing_angles().amax().to_degrees() > 9.9);
    }
}

#[test]
fn both_plants_agree_in_closed_loop() {
    let (_, a) = run("hover_swing", PlantKind::Analytic);
    let (_, r) = run("hover_swing", PlantKind::Rapier);
    let d = uosl::validate::compare(&a, &r);
    // The controller damps the plant difference instead of letting it grow: measured ~1e-4.
    assert!(
        d.max_angle().to_degrees() < 0.05 && d.max_position() < 5e-3,
        "{d:?}"
    );
}
