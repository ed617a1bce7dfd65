//! The Python package (python/): scripts/python-tests.sh runs its pytest suite in its own
//! virtual environment (packages from PyPI) against this test build's extension and `uosl`
//! binary. The extension is the cdylib of the crate uosl-py, which this package names as a
//! dev-dependency so that every test build builds it, fresh, from the same compiled
//! dependencies as the Rust tests (beside this test's executable, in `target/<profile>/deps/`).
//! Part of `cargo test`, so `.ci/run` runs it.

use std::path::PathBuf;
use std::process::Command;

/// The extension built with this test: `lib_uosl.so` in the directory of this executable.
fn extension() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's executable");
    let dir = exe.parent().expect("the executable's directory");
    let so = dir.join(if cfg!(target_os = "macos") {
        "lib_uosl.dylib"
    } else {
        "lib_uosl.so"
    });
    assert!(
        so.is_file(),
        "{} is missing: the test build makes it (uosl-py is a dev-dependency)",
        so.display()
    );
    so
}

#[test]
fn python_package_tests() {
    let root = env!("CARGO_MANIFEST_DIR");
    let status = Command::new("bash")
        .arg("scripts/python-tests.sh")
        .env("UOSL_BIN", env!("CARGO_BIN_EXE_uosl"))
        .env("UOSL_EXTENSION", extension())
        .current_dir(root)
        .status()
        .expect("runs bash");
    assert!(
        status.success(),
        "scripts/python-tests.sh failed ({status}): see its output above"
    );
}
