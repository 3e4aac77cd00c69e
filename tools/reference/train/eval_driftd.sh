#!/usr/bin/env bash
# Closed-loop evaluation of the trained heads by driftd itself (policy.source: builtin, the
# asynchronous InferenceWorker) on the simulated arm: one 16 s run per (planner, model,
# strategy, tolerance, seed), goals reached read from the final report.
#
#   DRIFTD=build/daemon/driftd tools/reference/train/eval_driftd.sh OUT.csv \
#       "head:sim-demo head:sim-demo-self head:sim-demo-mse scripted:-" "prefix_copy" "0.05 0.15" "1 2 3"
#
# The config is config/sim.yaml with hal.sim.seed = seed and a builtin policy section using
# models/<model>/ and the scene the heads were trained on (models/sim-demo/scene.yaml).
set -euo pipefail
REPO=$(cd "$(dirname "$0")/../../.." && pwd)
DRIFTD=${DRIFTD:-$REPO/build/daemon/driftd}
OUT=$1; PLANNERS=$2; STRATEGIES=$3; TOLS=$4; SEEDS=$5
TMP=$(mktemp -d /tmp/drift-eval-XXXXXX)
[ -f "$OUT" ] || echo "planner,model,strategy,tol,seed,goals_reached,underruns,faults,chunks_adopted,d_est,inside_prefix_nonzero" > "$OUT"
config() { # model strategy tol seed planner
  sed -n '1,/^policy:/p' "$REPO/config/sim.yaml" | sed '$d' | sed "s/^    seed: 7/    seed: $4/"
  cat <<EOT
policy:
  source: builtin
  builtin:
    planner: $5
    model: {weights: $REPO/models/$1/head.safetensors, stats: $REPO/models/$1/stats.json}
    scene:
      goals: [[0.8, -0.2, 0.6, -0.9, 0.5, 0.3], [0.2, 0.4, 1.4, -0.2, -0.6, -0.5], [-0.7, -0.1, 0.5, 0.4, 0.3, 0.6], [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]]
      goal_tolerance: $3
      goal_hold_s: 0.3
    features: {image_tokens: 4, text_tokens: 2}
    strategy: $2
EOT
}
for tol in $TOLS; do for seed in $SEEDS; do for st in $STRATEGIES; do for pm in $PLANNERS; do
  planner=${pm%%:*}; model=${pm##*:}; [ "$model" = "-" ] && model=sim-demo
  tag="$planner-$model-$st-$tol-$seed"
  config "$model" "$st" "$tol" "$seed" "$planner" > "$TMP/$tag.yaml"
  timeout 60 "$DRIFTD" --config "$TMP/$tag.yaml" --duration 16 --report-json "$TMP/$tag.json" \
    --shm-name "/drift-eval-$$-$seed" --no-status > "$TMP/$tag.log" 2>&1
  /usr/bin/python3 - "$TMP/$tag.json" "$planner,$model,$st,$tol,$seed" >> "$OUT" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
w, t = r["driftd"]["worker"], r["telemetry"]
print(",".join([sys.argv[2]] + [str(x) for x in (w["goals_reached"], t["underruns"], t["faults"],
      t["chunks_adopted"], w["d_est"], t["seams"]["inside_prefix_nonzero"])]))
PY
done; done; done; done
rm -rf "$TMP"
