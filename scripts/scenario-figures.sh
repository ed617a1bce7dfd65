#!/usr/bin/env bash
# Prints the figures the README quotes for every bundled scenario, from the program itself:
# the largest swing |α|, |β| and tilt, the yaw excursion and the final time, on the scenario's
# own plant (and the analytic one). Regenerate the README's numbers with it:
#   scripts/scenario-figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '| scenario | plant | duration [s] | max swing [deg] | max tilt [deg] | yaw range [deg] |\n|---|---|---|---|---|---|\n'
for sc in assets/scenarios/*.toml; do
  name=$(basename "$sc" .toml)
  for plant in rapier analytic; do
    out="$work/$name-$plant"
    if target/release/uosl -q simulate "$sc" --plant "$plant" --set record.plots=false \
        --out "$out" >/dev/null 2>&1; then
      python3 - "$out/trajectory.csv" "$name" "$plant" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
d = math.degrees
swing = max(max(abs(float(r["alpha"])), abs(float(r["beta"]))) for r in rows)
tilt = max(max(abs(float(r["phi"])), abs(float(r["theta"]))) for r in rows)
psi = [float(r["psi"]) for r in rows]
print(f"| {sys.argv[2]} | {sys.argv[3]} | {float(rows[-1]['t']):g} | {d(swing):.1f} | {d(tilt):.1f} | {d(max(psi) - min(psi)):.1f} |")
PY
    else
      echo "| $name | $plant | refused or failed | | | |"
    fi
  done
done
