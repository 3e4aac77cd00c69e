#!/usr/bin/env bash
# Closed-loop evaluation of the trained heads by driftd itself (policy.source: builtin, the
# asynchronous InferenceWorker) on the simulated arm: one 16 s run per (planner, model,
# strategy, tolerance, seed), goals reached read from the final report.
#
#   DRIFTD=build/daemon/driftd [BASE=config/sim.yaml] tools/reference/train/eval_driftd.sh OUT.csv \
#       "head:sim-demo head:sim-demo-self head:sim-demo-mse scripted:-" "prefix_copy" "0.05 0.15" "1 2 3"
#
# The config of a run is BASE (default config/sim.yaml) with hal.sim.seed = seed and, in its
# policy.builtin section, the planner, models/<model>/{head.safetensors,stats.json}, the
# scene the head was trained on (models/<model>/scene.yaml) with goal_tolerance = tol, and
# the strategy; every other key of BASE (trigger, prefix, delay, features, ...) is kept. When
# BASE has no policy.builtin section, a default one is written (features under builtin, the
# worker's default trigger/prefix/delay), as for the driftd builds before policy.features.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/../../.." && pwd)
DRIFTD=${DRIFTD:-$REPO/build/daemon/driftd}
BASE=${BASE:-$REPO/config/sim.yaml}
DURATION=${DURATION:-16}
OUT=$1; PLANNERS=$2; STRATEGIES=$3; TOLS=$4; SEEDS=$5
TMP=$(mktemp -d /tmp/drift-eval-XXXXXX)
[ -f "$OUT" ] || echo "planner,model,strategy,tol,seed,goals_reached,underruns,faults,chunks_adopted,d_est,inside_prefix_nonzero" > "$OUT"
config() { # model strategy tol seed planner
  /usr/bin/python3 - "$BASE" "$REPO" "$@" <<'PY'
import sys, yaml
base, repo, model, strategy, tol, seed, planner = sys.argv[1:]
cfg = yaml.safe_load(open(base))
cfg["hal"]["sim"]["seed"] = int(seed)
scene = yaml.safe_load(open(f"{repo}/models/{model}/scene.yaml"))
scene["goal_tolerance"] = float(tol)
b = (cfg.get("policy") or {}).get("builtin")
if b is None:
    cfg["policy"] = {"source": "builtin", "builtin": {
        "features": {"image_tokens": 4, "text_tokens": 2}}}
    b = cfg["policy"]["builtin"]
cfg["policy"]["source"] = "builtin"
b["planner"] = planner
b.setdefault("model", {})
b["model"]["weights"] = f"{repo}/models/{model}/head.safetensors"
b["model"]["stats"] = f"{repo}/models/{model}/stats.json"
b["scene"] = {k: scene[k] for k in ("goals", "goal_tolerance", "goal_hold_s", "task_id")}
b["strategy"] = strategy
# Paths of BASE that are relative to its folder (trajectory files etc.) are not used by a
# builtin run; the model paths above are absolute.
yaml.safe_dump(cfg, sys.stdout, default_flow_style=None, sort_keys=False)
PY
}
for tol in $TOLS; do for seed in $SEEDS; do for st in $STRATEGIES; do for pm in $PLANNERS; do
  planner=${pm%%:*}; model=${pm##*:}; [ "$model" = "-" ] && model=sim-demo
  tag="$planner-$model-$st-$tol-$seed"
  config "$model" "$st" "$tol" "$seed" "$planner" > "$TMP/$tag.yaml"
  timeout 60 "$DRIFTD" --config "$TMP/$tag.yaml" --duration "$DURATION" --report-json "$TMP/$tag.json" \
    --shm-name "/drift-eval-$$-$seed" --no-status > "$TMP/$tag.log" 2>&1 || true
  /usr/bin/python3 - "$TMP/$tag.json" "$planner,$model,$st,$tol,$seed" >> "$OUT" <<'PY'
import json, sys
try:
    r = json.load(open(sys.argv[1]))
except (OSError, ValueError):
    print(sys.argv[2] + ",ERROR,,,,,")
    sys.exit(0)
w, t = r["driftd"]["worker"], r["telemetry"]
print(",".join([sys.argv[2]] + [str(x) for x in (w["goals_reached"], t["underruns"], t["faults"],
      t["chunks_adopted"], w["d_est"], t["seams"]["inside_prefix_nonzero"])]))
PY
done; done; done; done
rm -rf "$TMP"
