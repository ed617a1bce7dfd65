#!/usr/bin/env bash
# Builds the Python package from ./python in its own virtual environment (everything from PyPI:
# maturin, numpy, pytest), installs it the way a user does (`pip install ./python`), and runs its
# tests. The venv lives in target/python-venv (removed with `cargo clean`).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet "maturin>=1.9,<2" "numpy>=1.23" "pytest>=7" "gymnasium>=1.1" "dask[distributed]>=2024.1"
# The CLI the tests compare against: the caller's build (UOSL_BIN, as `cargo test` passes it),
# or a release build.
if [ -z "${UOSL_BIN:-}" ]; then
  cargo build --release --quiet --bin uosl
  export UOSL_BIN=$PWD/target/release/uosl
fi
# The extension's lock pins the same versions as the root workspace's.
cp Cargo.lock python/Cargo.lock
echo "python-tests: building the extension (pip install ./python; the first build takes minutes)" >&2
"$venv/bin/pip" install --quiet ./python
"$venv/bin/python" -m pytest -q python/tests "$@"
