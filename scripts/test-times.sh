#!/usr/bin/env bash
# Where the README's test command spends its time: builds the tests as `cargo test --workspace`
# does (timed), then runs each test binary alone, from its package's directory as cargo runs it,
# and prints the build time and every binary's wall time, slowest first. Extra arguments go to
# every test binary (e.g. `scripts/test-times.sh --test-threads 1`).
#
# Exit status: non-zero when the build or any test binary fails (the table is printed anyway).
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp -d)
trap 'rm -rf "$log"' EXIT

start=$(date +%s.%N)
cargo test --workspace --no-run --message-format=json-render-diagnostics >"$log/build.json"
build_s=$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" \
  "$start" "$(date +%s.%N)")

# One line per test binary: executable, package directory, target name.
python3 - "$log/build.json" >"$log/binaries" <<'EOF'
import json, os, sys
for line in open(sys.argv[1]):
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["profile"]["test"]:
        pkg = os.path.dirname(m["manifest_path"])
        kind = m["target"]["kind"][0]
        name = m["target"]["name"] if kind != "lib" else m["target"]["name"] + " (unit)"
        print(m["executable"], pkg, name.replace(" ", "_"), sep="\t")
EOF

status=0
: >"$log/times"
while IFS=$'\t' read -r exe pkg name; do
  t0=$(date +%s.%N)
  if (cd "$pkg" && "$exe" -q "$@" >"$log/$name.out" 2>&1); then rc=ok; else rc=FAILED; status=1; fi
  t1=$(date +%s.%N)
  python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):8.1f}', sys.argv[3], sys.argv[4])" \
    "$t0" "$t1" "$name" "$rc" >>"$log/times"
  if [ "$rc" = FAILED ]; then tail -n 30 "$log/$name.out" >&2; fi
done <"$log/binaries"

echo "build (cargo test --workspace --no-run): ${build_s} s"
echo "test binaries, wall seconds, slowest first:"
sort -rn "$log/times"
python3 -c "import sys; print(f'{sum(float(l.split()[0]) for l in open(sys.argv[1])):8.1f} total of the binaries')" "$log/times"
exit $status
