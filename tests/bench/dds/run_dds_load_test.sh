#!/usr/bin/env bash
# Spurious hal_write faults under CPU load: RUNS runs of SECONDS s of driftd driving the Unitree
# G1 example (config/dds-unitree-g1.yaml, 29 joints, 500 Hz, executor SCHED_FIFO 80, DDS threads
# at the default SCHED_FIFO 79) against drift-ddspeer, with one busy-loop CPU hog per CPU
# (SCHED_OTHER) running beside them. The peer plays the robot's own controller (SCHED_FIFO 70:
# on a real robot it is another computer). Counts runs whose report names a hal_write fault,
# and every hal_write error, ring-full drop and withheld command.
#
#   tests/bench/dds/run_dds_load_test.sh [BUILD_DIR] [RUNS] [SECONDS]     (default 20 runs, 20 s)
# DDS_THREADS_PRIORITY=0 runs the DDS threads SCHED_OTHER instead (the comparison).
# Needs root (or RLIMIT_RTPRIO) for the FIFO priorities; without it everything runs SCHED_OTHER
# and the result says nothing about the RT path.
set -euo pipefail

src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
build="$(cd "${1:-$src/build}" && pwd)"
runs="${2:-20}"
secs="${3:-20}"
out="${DRIFT_BENCH_OUT:-$build/bench-dds-load}"
mkdir -p "$out"
xml="$src/tests/dds/cyclonedds-loopback.xml"
export CYCLONEDDS_URI="file://$xml"
cfg="$out/g1.yaml"
sed -e "s#domain_id: 0 #domain_id: 152 #" \
    -e "s#cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml#cyclonedds_config: $xml#" \
    -e "s#shm_name: /driftd-g1#shm_name: /drift-dds-load-$$#" \
    -e "s#file: trajectories/g1_arms.csv#file: $src/config/trajectories/g1_arms.csv#" \
    "$src/config/dds-unitree-g1.yaml" > "$cfg"
if [ -n "${DDS_THREADS_PRIORITY:-}" ]; then
  sed -i "s#^    profile: unitree_hg#    profile: unitree_hg\n    threads: {priority: $DDS_THREADS_PRIORITY}#" "$cfg"
fi

hogs=()
cleanup() {
  for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -n "${peer:-}" ] && kill "$peer" 2>/dev/null || true
}
trap cleanup EXIT

echo "== $(uname -srm), $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg); $runs runs x $secs s; DDS threads priority ${DDS_THREADS_PRIORITY:-default (rt.priority - 1)}"
faulted=0; write_errors=0; ring_full=0; withheld=0
for r in $(seq 1 "$runs"); do
  hogs=()
  for _ in $(seq 1 "$(nproc)"); do (while :; do :; done) & hogs+=($!); done
  chrt -f 70 "$build/hal/dds/drift-ddspeer" --config "$cfg" --duration $((secs + 30)) \
    > "$out/peer-$r.log" 2>&1 &
  peer=$!
  rc=0
  "$build/daemon/driftd" --config "$cfg" --duration "$secs" --no-status \
    --report-json "$out/report-$r.json" > "$out/driftd-$r.log" 2>&1 || rc=$?
  kill "$peer" 2>/dev/null || true; wait "$peer" 2>/dev/null || true; peer=
  for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  fault=$(grep -o '"fault": *"[a-z_]*"' "$out/report-$r.json" | head -1 | sed 's/.*"\([a-z_]*\)"$/\1/')
  we=$(grep -o '"hal_write_errors": *[0-9]*' "$out/report-$r.json" | grep -o '[0-9]*$' || echo 0)
  rf=$(grep -o 'ring_full_drops=[0-9]*' "$out/driftd-$r.log" | grep -o '[0-9]*$' || echo 0)
  wh=$(grep -o 'commands_withheld=[0-9]*' "$out/driftd-$r.log" | grep -o '[0-9]*$' || echo 0)
  [ "$fault" = "hal_write" ] && faulted=$((faulted + 1))
  write_errors=$((write_errors + ${we:-0})); ring_full=$((ring_full + ${rf:-0}))
  withheld=$((withheld + ${wh:-0}))
  echo "run $r: exit $rc fault ${fault:-?} hal_write_errors ${we:-?} ring_full_drops ${rf:-?} commands_withheld ${wh:-?}"
done
echo "== $faulted of $runs runs latched hal_write; hal_write_errors $write_errors, ring_full_drops $ring_full, commands_withheld $withheld"
[ "$faulted" -eq 0 ]
