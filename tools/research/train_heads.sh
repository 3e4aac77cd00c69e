#!/usr/bin/env bash
# Trains the nine MuJoCo pick-and-place heads — DrifOv (IDP, self excluded: the shipped
# recipe), the MSE baseline and the self-neighbour ablation, seeds 0 1 2 — from the
# demonstrations recorded through driftd, JOBS at a time with one torch thread each, and
# ships the seed-0 heads into models/ (docs/training.md "MuJoCo").
#
#   bash tools/research/train_heads.sh
#   OUT=data/mujoco_heads2 MAX_WALL_S=800 MAX_WALL_S_MSE=400 bash tools/research/train_heads.sh
#
# Environment: DATA (default data/mujoco_demos/demos.hdf5), OUT (default
# data/mujoco_heads), SEEDS (default "0 1 2"), OBJECTIVES (default "idp mse self"),
# JOBS (runs at once, default 3: each run is one process in its own session, so the kernel's
# autogroup scheduling gives each its own share of the machine), STEPS (override
# train.steps, for quick runs), MAX_WALL_S (a deadline per run in seconds: training stops
# there and exports, see train.max_wall_s; with train.lr_wall_schedule the learning rate
# reaches its floor at the deadline), MAX_WALL_S_MSE (the same for the MSE runs, which cost
# half as much per step; default MAX_WALL_S), SHIP (default 1: copy the seed-0 heads into
# models/mujoco-pick{,-mse,-self}). The IDP and self-neighbour runs start first (the longer
# ones). Writes OUT/<objective>-s<seed>/ (head.safetensors,
# stats.json, train_config.json, loss_curve.csv/.png, check.json, train.log, time.txt),
# OUT/summary.json (the last logged row of every run) and OUT/READY (the heads, one a line)
# once every run has finished with its files.
set -euo pipefail
cd "$(dirname "$0")/../.."
DATA=${DATA:-data/mujoco_demos/demos.hdf5}
OUT=${OUT:-data/mujoco_heads}
SEEDS=${SEEDS:-0 1 2}
OBJECTIVES=${OBJECTIVES:-idp mse self}
SHIP=${SHIP:-1}
PY=/usr/bin/python3
TRAIN=tools/reference/train

config_of() {
  case "$1" in
    idp) echo "$TRAIN/mujoco.yaml" ;;
    mse) echo "$TRAIN/mujoco_mse.yaml" ;;
    self) echo "$TRAIN/mujoco_include_self.yaml" ;;
    *) echo "train_heads.sh: unknown objective '$1' (idp | mse | self)" >&2; return 1 ;;
  esac
}

JOBS=${JOBS:-3}
[ -f "$DATA" ] || { echo "train_heads.sh: $DATA: no such file" >&2; exit 1; }
mkdir -p "$OUT"
rm -f "$OUT/READY"
# The longer runs first, so that the slots finish together.
queue=()
for pass in long short; do
  for obj in $OBJECTIVES; do
    if { [ "$pass" = long ] && [ "$obj" != mse ]; } || { [ "$pass" = short ] && [ "$obj" = mse ]; }; then
      for seed in $SEEDS; do queue+=("$obj $seed"); done
    fi
  done
done
pids=()
names=()
failed=0
reap() {  # waits for one run to end; a failure is remembered, not fatal
  local pid
  if ! wait -n -p pid; then
    for i in "${!pids[@]}"; do
      [ "${pids[$i]}" = "$pid" ] && echo "train_heads.sh: ${names[$i]} failed (see $OUT/${names[$i]}/train.log)" >&2
    done
    failed=1
  fi
}
for job in "${queue[@]}"; do
  read -r obj seed <<<"$job"
  cfg=$(config_of "$obj")
  name="$obj-s$seed"
  dir="$OUT/$name"
  rm -rf "$dir"
  mkdir -p "$dir"
  extra=()
  [ -n "${STEPS:-}" ] && extra+=(--steps "$STEPS")
  wall=${MAX_WALL_S:-}
  [ "$obj" = mse ] && [ -n "${MAX_WALL_S_MSE:-}" ] && wall=$MAX_WALL_S_MSE
  [ -n "$wall" ] && extra+=(--max-wall-s "$wall")
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do reap; done
  setsid -w /usr/bin/time -f "%e s wall, %U s user" -o "$dir/time.txt" \
    "$PY" "$TRAIN/train.py" --config "$cfg" --data "$DATA" --seed "$seed" --out "$dir" \
    "${extra[@]}" >"$dir/train.log" 2>&1 &
  pids+=($!)
  names+=("$name")
  echo "train_heads.sh: started $name (log: $dir/train.log)"
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do reap; done
for n in "${names[@]}"; do
  for f in head.safetensors stats.json train_config.json loss_curve.csv check.json; do
    [ -f "$OUT/$n/$f" ] || { echo "train_heads.sh: $OUT/$n/$f missing" >&2; failed=1; }
  done
done
[ "$failed" = 0 ] || exit 1

"$PY" - "$OUT" "${names[@]}" <<'EOF'
import csv, json, os, sys
out, names = sys.argv[1], sys.argv[2:]
summary = {}
for n in names:
    with open(os.path.join(out, n, "loss_curve.csv")) as f:
        rows = list(csv.DictReader(f))
    last = {k: float(v) for k, v in rows[-1].items() if v != ""}
    with open(os.path.join(out, n, "time.txt")) as f:
        last["time"] = f.read().strip()
    summary[n] = last
with open(os.path.join(out, "summary.json"), "w") as f:
    json.dump(summary, f, indent=1)
EOF

if [ "$SHIP" = 1 ]; then
  for obj in $OBJECTIVES; do
    case "$obj" in idp) m=models/mujoco-pick ;; mse) m=models/mujoco-pick-mse ;;
                   self) m=models/mujoco-pick-self ;; esac
    src="$OUT/$obj-s0"
    [ -d "$src" ] || continue
    mkdir -p "$m"
    for f in head.safetensors stats.json train_config.json loss_curve.csv loss_curve.png check.json; do
      [ -f "$src/$f" ] && cp "$src/$f" "$m/$f"
    done
    echo "train_heads.sh: shipped $src -> $m"
  done
fi
printf '%s\n' "${names[@]}" >"$OUT/READY"
echo "train_heads.sh: done; $OUT/READY lists ${#names[@]} heads"
