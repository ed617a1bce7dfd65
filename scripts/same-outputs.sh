#!/usr/bin/env bash
# Runs every bundled scenario on both plants (simulate, and compare for the closed-loop ones)
# with two uosl binaries and checks that trajectory.csv and metrics.json are byte-identical.
# With SAME_OUTPUTS_TOL=1e-9 a trajectory.csv that differs is accepted when no value moved by
# more than that (scripts/max-diff.py prints the largest difference), for a change that is
# allowed to move round-off. Use it around a refactor that must change no number:
#   cargo build --release && cp target/release/uosl /tmp/uosl-before   # on the old commit
#   cargo build --release && scripts/same-outputs.sh /tmp/uosl-before target/release/uosl
set -euo pipefail
before=${1:?usage: same-outputs.sh BEFORE_BIN AFTER_BIN}
after=${2:?usage: same-outputs.sh BEFORE_BIN AFTER_BIN}
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
compared=0
differ=0
# check LABEL DIR_BEFORE DIR_AFTER FILE: the same bytes, or (with SAME_OUTPUTS_TOL) a trajectory
# whose largest difference is within the tolerance.
check() {
  local label=$1 a=$2/$4 b=$3/$4 f=$4
  if cmp -s "$a" "$b"; then echo "same: $label $f ($(wc -c <"$a") bytes)"
  elif [ -n "${SAME_OUTPUTS_TOL:-}" ] && [ "$f" = trajectory.csv ]; then
    local d
    d=$(python3 scripts/max-diff.py "$a" "$b")
    if python3 -c "import sys; sys.exit(0 if float('${d%% *}') <= float('$SAME_OUTPUTS_TOL') else 1)" 2>/dev/null; then
      echo "within $SAME_OUTPUTS_TOL: $label $f, largest difference $d"
    else echo "DIFFER: $label $f, largest difference $d"; differ=$((differ+1)); fi
  elif [ -n "${SAME_OUTPUTS_TOL:-}" ]; then echo "differs (the metrics of a moved trajectory): $label $f"
  else echo "DIFFER: $label $f"; differ=$((differ+1)); fi
}
for sc in assets/scenarios/*.toml; do
  name=$(basename "$sc" .toml)
  for plant in rapier analytic; do
    for side in before after; do
      bin=$before; [ "$side" = after ] && bin=$after
      out="$work/$side/$name-$plant"
      if "$bin" -q simulate "$sc" --plant "$plant" --set record.plots=false --out "$out" \
          >"$work/$side-$name-$plant.log" 2>&1; then echo ok >"$out.status"; else
        mkdir -p "$out"; echo failed >"$out.status"; fi
    done
    a="$work/before/$name-$plant"; b="$work/after/$name-$plant"
    if ! cmp -s "$a.status" "$b.status"; then
      echo "DIFFER $name $plant: before $(cat "$a.status"), after $(cat "$b.status")"; differ=$((differ+1)); continue
    fi
    if [ "$(cat "$a.status")" = failed ]; then echo "both refuse: $name on $plant"; continue; fi
    for f in trajectory.csv metrics.json; do
      compared=$((compared+1))
      check "$name $plant" "$a" "$b" "$f"
    done
  done
done
# Every controller through compare, on the closed-loop scenarios (not the roll bench: its
# switch is the point of it, and simulate covers it).
for sc in assets/scenarios/hover_swing.toml assets/scenarios/gust_step.toml assets/scenarios/attitude_step.toml; do
  name=$(basename "$sc" .toml)
  for side in before after; do
    bin=$before; [ "$side" = after ] && bin=$after
    "$bin" -q compare "$sc" --plant analytic --controllers proposed,backstepping,geometric,pid \
      --set record.plots=false --out "$work/$side/cmp-$name" >/dev/null
  done
  for c in proposed backstepping geometric pid; do
    for f in trajectory.csv metrics.json; do
      compared=$((compared+1))
      check "compare $name $c" "$work/before/cmp-$name/$c" "$work/after/cmp-$name/$c" "$f"
    done
  done
done
echo "$compared files compared, $differ differ"
[ "$differ" -eq 0 ]
