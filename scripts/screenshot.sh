#!/usr/bin/env bash
# Renders uosl recordings in the real rerun viewer, headlessly, and saves PNG screenshots
# (not run by CI). The viewer is the same version as the SDK the recordings are written with
# (rerun-sdk 0.36.3 from PyPI, in its own venv); it runs under Xvfb with Mesa's software Vulkan
# driver. Needs: apt-get install xvfb mesa-vulkan-drivers.
#
#   scripts/screenshot.sh OUT_DIR SCENARIO [TIME_S ...] [-- uosl simulate/compare options]
#
# For each TIME_S the scenario is recorded up to that time (duration = TIME_S) with the viewer
# set to open at the end, so the screenshot shows the vehicle at that moment; the default
# times are 0.5 s (the start) and the middle of the scenario. Example, a 3-controller compare:
#   scripts/screenshot.sh /tmp/shots assets/scenarios/flight_L012.toml 2 12 -- \
#       compare --controllers proposed,backstepping,geometric
set -euo pipefail
out=${1:?usage: screenshot.sh OUT_DIR SCENARIO [TIME_S ...] [-- COMMAND OPTIONS]}
scenario=${2:?usage: screenshot.sh OUT_DIR SCENARIO [TIME_S ...] [-- COMMAND OPTIONS]}
shift 2
times=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do times+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
command=("${@:-simulate}")
[ ${#command[@]} -eq 0 ] && command=(simulate)
cd "$(dirname "$0")/.."
mkdir -p "$out"
venv=${RERUN_VENV:-$HOME/.cache/uosl-rerun-0.36.3}
if [ ! -x "$venv/bin/rerun" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet rerun-sdk==0.36.3
fi
if [ ${#times[@]} -eq 0 ]; then
  duration=$(sed -n 's/^duration *= *\([0-9.]*\).*/\1/p' "$scenario" | head -1)
  times=(0.5 "$(python3 -c "print(${duration:-10} / 2)")")
fi
cargo build --release --quiet
display=:97
Xvfb "$display" -screen 0 1600x1000x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 1
name=$(basename "$scenario" .toml)
for t in "${times[@]}"; do
  rrd="$out/$name-$t.rrd"
  target/release/uosl -q "${command[@]}" "$scenario" --set "duration=$t" \
    --set record.open_at_end=true --set record.plots=false --rrd "$rrd" --out "$out/$name-$t"
  # The viewer writes the screenshot and exits (its exit code is then 102).
  DISPLAY=$display WGPU_BACKEND=vulkan "$venv/bin/rerun" "$rrd" \
    --screenshot-to "$out/$name-$t.png" --window-size 1600x1000 >/dev/null 2>&1 || true
  echo "wrote $out/$name-$t.png"
done
