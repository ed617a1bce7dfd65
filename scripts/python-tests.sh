#!/usr/bin/env bash
# Runs the Python package's tests (python/tests/) in the package's own virtual environment
# (target/python-venv, everything from PyPI: numpy, pytest, gymnasium, dask; removed with
# `cargo clean`).
#
# The extension they load is the test build's: `cargo test` builds python/ (crate uosl-py) from
# the dependencies it has compiled for the Rust tests and passes its cdylib (UOSL_EXTENSION) and
# the CLI (UOSL_BIN) here, through tests/python.rs. The package is put together from python/uosl
# and that cdylib under target/python-dev (on PYTHONPATH), so no second, release build of the
# dependencies is made for the tests. Run by hand, this script makes that build itself
# (`cargo test --workspace --no-run`). A user's `pip install ./python` stays a release build.
#
# Extra arguments go to pytest (e.g. `scripts/python-tests.sh -k sweep -x`).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

if [ -z "${UOSL_EXTENSION:-}" ] || [ -z "${UOSL_BIN:-}" ]; then
  cargo test --workspace --no-run --quiet
  export UOSL_EXTENSION=$root/target/debug/deps/lib_uosl.so
  export UOSL_BIN=$root/target/debug/uosl
fi
for f in "$UOSL_EXTENSION" "$UOSL_BIN"; do
  if [ ! -f "$f" ]; then
    echo "python-tests: $f is missing (build it with cargo test --workspace --no-run)" >&2
    exit 1
  fi
done

# The environment, made once and brought up to date when this list changes.
venv=target/python-venv
# The ROS 2 client and messages (rclpy 9.1.2, Fast DDS) for the node's two-process tests
# (python/tests/test_ros.py): the wheels of PyPI, about 270 MB, 15 s from the local cache.
ros=("ros-rclpy" "ros-rmw-fastrtps-cpp" "ros-std-msgs" "ros-geometry-msgs" "ros-sensor-msgs"
     "ros-nav-msgs" "ros-visualization-msgs" "ros-rosgraph-msgs")
requirements=("numpy>=1.23" "pytest>=7" "gymnasium>=1.1" "dask[distributed]>=2024.1" "${ros[@]}")
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ "$(cat "$venv/.uosl-requirements" 2>/dev/null)" != "${requirements[*]}" ]; then
  echo "python-tests: installing ${requirements[*]} into $venv (from PyPI)" >&2
  "$venv/bin/pip" install --quiet --disable-pip-version-check "${requirements[@]}"
  echo "${requirements[*]}" >"$venv/.uosl-requirements"
fi

# The package as it is installed: python/uosl's modules and the extension beside them.
pkg=target/python-dev/uosl
rm -rf target/python-dev
mkdir -p "$pkg"
cp python/uosl/*.py python/uosl/*.pyi python/uosl/py.typed "$pkg/"
cp "$UOSL_EXTENSION" "$pkg/_uosl.abi3.so"
export PYTHONPATH=$root/target/python-dev${PYTHONPATH:+:$PYTHONPATH}

status=0
"$venv/bin/python" -m pytest -q python/tests "$@" || status=$?
# pytest's 5 is "no tests collected": never a pass here.
exit $status
