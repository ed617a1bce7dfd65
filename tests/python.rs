//! The Python package (python/, issue in progress): scripts/python-tests.sh builds it in its own
//! virtual environment from PyPI (`pip install ./python`, the user's command) and runs its
//! pytest suite against this build's `uosl` binary. Part of `cargo test`, so `.ci/run` runs it.

use std::process::Command;

#[test]
fn python_package_tests() {
    let root = env!("CARGO_MANIFEST_DIR");
    let status = Command::new("bash")
        .arg("scripts/python-tests.sh")
        .env("UOSL_BIN", env!("CARGO_BIN_EXE_uosl"))
        .current_dir(root)
        .status()
        .expect("runs bash");
    assert!(
        status.success(),
        "scripts/python-tests.sh failed ({status}): see its output above"
    );
}
