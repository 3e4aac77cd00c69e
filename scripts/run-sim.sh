#!/usr/bin/env bash
# The main job: set up, build, then run driftd on the simulated robot with the default config
# for a few seconds and print its report. Usage: scripts/run-sim.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh driftd
mkdir -p results
./build/daemon/driftd --config config/sim.yaml --duration "${1:-5}" --report-json results/sim-report.json
/usr/bin/python3 - <<'PY'
import json
r = json.load(open("results/sim-report.json"))
t = r["telemetry"]
l = t["lateness_us"]
print(f"report: results/sim-report.json")
print(f"  ticks {t['ticks']} at {t['motor_hz']:.0f} Hz, lateness p50 {l['p50']:.0f} us, p99 {l['p99']:.0f} us, max {l['max']:.0f} us")
print(f"  chunks published {t['chunks_published']}, adopted {t['chunks_adopted']}, underruns {t['underruns']}, overruns {t['overruns']}, faults {t['faults']}")
w = r["driftd"].get("worker")
if w:
    print(f"  worker: planner {w['planner']}, requests {w['requests']}, published {w['published']}, d_est {w['d_est']} steps, goals reached {w['goals_reached']}")
print(f"  max tracking error {t['max_tracking_error_rad']:.4f} rad, SCHED_FIFO {r['rt']['sched_fifo']}, safe stop {r['driftd']['safe_stop']}")
PY
