#!/usr/bin/env bash
# Runs driftd on config/mujoco-pick.yaml with the scripted expert for N seeds (default 10) and
# prints, per seed, whether the cube ended in the target region, and the underruns; then the
# count. The acceptance bar: >= 9 of 10 successes, 0 underruns.
#   tests/mujoco_seeds.sh [SEEDS] [DURATION_S] [extra driftd options, e.g. --sim-speed 2]
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-10}
duration=${2:-20}
shift $(( $# > 2 ? 2 : $# )) || true
driftd=${DRIFTD:-build/daemon/driftd}
work=$(mktemp -d /tmp/drift-mujoco-seeds.XXXXXX)
trap 'rm -rf "$work"' EXIT
model="$PWD/models/mujoco/pick_place.xml"
ok=0
under_total=0
for s in $(seq 1 "$seeds"); do
  cfg="$work/seed$s.yaml"
  sed -e "s#model: ../models/mujoco/pick_place.xml#model: $model#" \
      -e "s#^    seed: 1 #    seed: $s #" config/mujoco-pick.yaml > "$cfg"
  grep -q "seed: $s " "$cfg" || { echo "cannot set the seed in $cfg" >&2; exit 1; }
  "$driftd" --config "$cfg" --duration "$duration" --no-status --report-json "$work/r$s.json" \
    --shm-name "/drift-mujoco-seed-$$-$s" "$@" > "$work/log$s.txt" 2>&1 ||
    { echo "seed $s: driftd failed:"; tail -5 "$work/log$s.txt"; }
  read -r success under faults < <(/usr/bin/python3 - "$work/r$s.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
m = r["driftd"]["mujoco"] or {}
t = r["telemetry"]
print(int(bool(m.get("success"))), t["underruns"], t["faults"])
PY
  )
  echo "seed $s: success $success, underruns $under, faults $faults"
  ok=$((ok + success))
  under_total=$((under_total + under))
done
echo "successes: $ok of $seeds, underruns: $under_total"
[ "$ok" -ge $(( (seeds * 9 + 9) / 10 )) ] && [ "$under_total" -eq 0 ]
