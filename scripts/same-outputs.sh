#!/usr/bin/env bash
# Runs every bundled scenario on both plants (simulate, and compare for the closed-loop ones)
# with two uosl binaries and checks that trajectory.csv and metrics.json are byte-identical.
# Use it around a refactor that must change no number:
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
      if cmp -s "$a/$f" "$b/$f"; then echo "same: $name $plant $f ($(wc -c <"$a/$f") bytes)"
      else echo "DIFFER: $name $plant $f"; differ=$((differ+1)); fi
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
      if cmp -s "$work/before/cmp-$name/$c/$f" "$work/after/cmp-$name/$c/$f"; then echo "same: compare $name $c $f"
      else echo "DIFFER: compare $name $c $f"; differ=$((differ+1)); fi
    done
  done
done
echo "$compared files compared, $differ differ"
[ "$differ" -eq 0 ]
