//! Helpers shared by the integration tests that run the binary.
#![allow(dead_code)]

pub mod dual;

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `uosl` with `args` from the package root.
pub fn uosl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uosl"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs")
}

/// A fresh temporary directory for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uosl-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bundled vehicle (`assets/vehicles/paper_quad.toml`: the paper's Table I and the assumed
/// values of docs/parameters.md 5.4), read through the library's own loader. The vehicle file is
/// the one copy of Table I; tests read it rather than repeat its numbers.
pub fn paper_params() -> uosl::model::Params {
    uosl::config::load_vehicle(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/vehicles/paper_quad.toml"),
    )
    .expect("the bundled vehicle file loads")
}

/// A bundled scenario, loaded and validated.
pub fn scenario(name: &str) -> uosl::config::Scenario {
    uosl::config::Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("assets/scenarios/{name}.toml")),
    )
    .expect("bundled scenario loads")
}

/// A built-in controller by name.
pub fn controller(name: &str) -> uosl::drive::ControllerKind {
    uosl::drive::ControllerKind::from_name(name).expect("a built-in controller")
}

/// Every recorded sample of `sc` run on `plant`, in memory (the run must complete).
pub fn fly(
    sc: &uosl::config::Scenario,
    plant: uosl::plant::PlantKind,
) -> Vec<uosl::record::Sample> {
    let o = uosl::assemble::RunOptions {
        plant,
        ..uosl::assemble::RunOptions::of(sc)
    };
    let mut run = uosl::assemble::run(sc, &o).expect("assembles");
    let mut t = uosl::record::Trajectory::default();
    run.run(&mut t, &mut |_, _| {}).expect("runs");
    t.samples
}
