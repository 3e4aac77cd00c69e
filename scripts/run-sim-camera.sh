#!/usr/bin/env bash
# The vision path end to end on the simulated robot (config/sim-camera.yaml): driftd (the RT
# daemon, the head) and drift-vision (the synthetic camera, the built-in encoder) as two
# processes sharing the boards. Usage: scripts/run-sim-camera.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh driftd drift-vision
mkdir -p results
# drift-vision waits for driftd's boards (it reconnects with backoff), so the order is free.
./build/vision/drift-vision --config config/sim-camera.yaml \
  --report-json results/sim-camera-vision.json &
vision_pid=$!
trap 'kill "$vision_pid" 2>/dev/null || true' EXIT
./build/daemon/driftd --config config/sim-camera.yaml --duration "${1:-10}" \
  --report-json results/sim-camera-report.json
kill -TERM "$vision_pid"
wait "$vision_pid"
trap - EXIT
/usr/bin/python3 - <<'PY'
import json
r = json.load(open("results/sim-camera-report.json"))
v = json.load(open("results/sim-camera-vision.json"))["drift_vision"]
t, w = r["telemetry"], r["driftd"]["worker"]
cams = v["vision"]["cameras"] if v["vision"] else []
enc = v["vision"].get("encoder", {}) if v["vision"] else {}
print("reports: results/sim-camera-report.json (driftd), results/sim-camera-vision.json (drift-vision)")
print(f"  drift-vision: {len(cams)} camera(s), frames {[c['frames'] for c in cams]}, encodings {enc.get('encodings')}, connections {v['connections']}")
print(f"  driftd worker: published {w['published']}, features used {w['features']['used']}, skipped stale frames {w['features']['skipped_stale_frames']}")
print(f"  chunks adopted {t['chunks_adopted']}, underruns {t['underruns']}, faults {t['faults']}, safe stop {r['driftd']['safe_stop']}")
PY
