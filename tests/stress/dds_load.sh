#!/usr/bin/env bash
# DDS load test: no spurious hal_write fault with a CPU hog beside driftd.
#
# For each PROFILE, RUNS runs of SECONDS s of driftd (its shipped example config: executor
# SCHED_FIFO 80, 500 Hz commands, DDS threads at the default hal.dds.threads SCHED_FIFO 79)
# against drift-ddspeer as a separate process playing the robot (SCHED_FIFO 70: on a real
# robot its controller is another computer), with one busy-loop hog per CPU (SCHED_OTHER)
# started before each run. Per run, from driftd's --report-json: the latched fault, the faults
# latched, overruns, hal_write_errors and the DDS HAL's ring_full_drops / write_errors /
# commands_withheld. Exit status 1 when any run latched a fault.
#
#   tests/stress/dds_load.sh [BUILD_DIR] [RUNS] [SECONDS] [PROFILES]
#     defaults: build 20 20 "g1 ros2"   (g1 = config/dds-unitree-g1.yaml, unitree_hg, 29 joints;
#                                       ros2 = config/dds-ros2.yaml, ros2_control, 6 joints)
#   DDS_THREADS_PRIORITY=0 runs the DDS threads SCHED_OTHER (the comparison);
#   DDS_CYCLONE_PRIORITY=N sets hal.dds.threads.cyclone_priority (0: Cyclone's own threads
#     SCHED_OTHER, as before they were configurable; gc follows it);
#   DDS_WRITE_FROM_RT=1 sets hal.dds.write_from_rt (dds_write on the executor thread);
#   DDS_LOAD_TRACE=1 keeps an ftrace flight recorder (sched_switch, sched_wakeup, in its own
#     tracefs instance) running during each run and saves it when driftd reports a fault
#     (trace-PROFILE-RUN.txt, from ~DDS_LOAD_TRACE_KB KiB per CPU before the fault; root);
#   DDS_LOAD_TRACE=all saves and summarises every run's trace (trace-*-gaps.txt), keeping the
#     raw trace only of runs with a fault;
#   DDS_LOAD_UNTIL_FAULT=1 stops at the first run with a fault (with RUNS as the limit).
#   DDS_LOAD_HOGS=N starts N busy loops instead of one per CPU (0: a check of the script).
# Per run, threads-PROFILE-RUN.txt is `ps -L -o tid,cls,rtprio,comm` of driftd 3 s in.
# Needs root (or RLIMIT_RTPRIO) for the FIFO priorities; without them everything runs
# SCHED_OTHER and the result says nothing about the RT path (the script says so).
set -euo pipefail

src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$(cd "${1:-$src/build}" && pwd)"
runs="${2:-20}"
secs="${3:-20}"
profiles="${4:-g1 ros2}"
out="${DRIFT_BENCH_OUT:-$build/stress-dds-load}"
mkdir -p "$out"
xml="$src/tests/dds/cyclonedds-loopback.xml"
export CYCLONEDDS_URI="file://$xml"
py=/usr/bin/python3
nhogs="${DDS_LOAD_HOGS:-$(nproc)}"

hogs=()
peer=
cleanup() {
  for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done
  if [ -n "$peer" ]; then kill "$peer" 2>/dev/null || true; fi
}
trap cleanup EXIT

# The example config with its own domain, shm name and absolute paths.
make_config() {  # NAME SOURCE_YAML DOMAIN
  local cfg="$out/$1.yaml"
  sed -e "s#domain_id: 0 #domain_id: $3 #" \
      -e "s#cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml#cyclonedds_config: $xml#" \
      -e "s#shm_name: /driftd-\([a-z0-9]*\)#shm_name: /drift-dds-load-\1-$$#" \
      -e "s#file: trajectories/#file: $src/config/trajectories/#" \
      "$src/config/$2" > "$cfg"
  local extra="" threads=""
  [ -n "${DDS_THREADS_PRIORITY:-}" ] && threads+="priority: $DDS_THREADS_PRIORITY"
  [ -n "${DDS_CYCLONE_PRIORITY:-}" ] && threads+="${threads:+, }cyclone_priority: $DDS_CYCLONE_PRIORITY"
  [ -n "$threads" ] && extra+="    threads: {$threads}\n"
  [ "${DDS_WRITE_FROM_RT:-0}" = 1 ] && extra+="    write_from_rt: true\n"
  if [ -n "$extra" ]; then sed -i "s#^    profile: \(.*\)#    profile: \1\n$extra#" "$cfg"; fi
  echo "$cfg"
}

# ftrace flight recorder: its own instance, so nobody else's tracing is touched.
trace_dir=/sys/kernel/tracing/instances/drift-dds-load-$$
trace_start() {
  [ "${DDS_LOAD_TRACE:-0}" != 0 ] || return 0
  [ -d "$trace_dir" ] || mkdir "$trace_dir"
  echo 0 > "$trace_dir/tracing_on"
  echo "${DDS_LOAD_TRACE_KB:-16384}" > "$trace_dir/buffer_size_kb"
  echo > "$trace_dir/trace"
  local sw="$trace_dir/events/sched/sched_switch" wk="$trace_dir/events/sched/sched_wakeup"
  if [ "${DDS_LOAD_TRACE}" = all ]; then
    # Every run is summarised: only the HAL's and the executor's threads (by name, any
    # process), so that a whole run fits the buffer and the summary stays cheap.
    local f="" w="" c
    for c in drift-dds-tx recvUC drift-exec; do
      f+="${f:+ || }prev_comm == \"$c\" || next_comm == \"$c\""
      w+="${w:+ || }comm == \"$c\""
    done
    echo "$f" > "$sw/filter"
    echo "$w" > "$wk/filter"
  else
    echo 0 > "$sw/filter"
    echo 0 > "$wk/filter"
  fi
  echo 1 > "$sw/enable"
  echo 1 > "$wk/enable"
  echo 1 > "$trace_dir/tracing_on"
}
# From the thread list on, only this driftd's HAL and executor threads (other processes'
# threads of the same names, a benchmark's busy DDS ping-pong, would fill the buffer).
trace_this() {  # PS_L_FILE
  local f="" w="" tid
  for tid in $(awk '$4 == "drift-dds-tx" || $4 == "recvUC" || $4 == "drift-exec" {print $1}' "$1"); do
    f+="${f:+ || }prev_pid == $tid || next_pid == $tid"
    w+="${w:+ || }pid == $tid"
  done
  [ -n "$f" ] || return 0
  echo "$f" > "$trace_dir/events/sched/sched_switch/filter"
  echo "$w" > "$trace_dir/events/sched/sched_wakeup/filter"
}
trace_save() {  # FILE
  [ "${DDS_LOAD_TRACE:-0}" != 0 ] || return 0
  echo 0 > "$trace_dir/tracing_on"
  cp "$trace_dir/trace" "$1"
}
trace_stop() {
  [ -d "$trace_dir" ] || return 0
  echo 0 > "$trace_dir/tracing_on"
  rmdir "$trace_dir" 2>/dev/null || true
}
trap 'cleanup; trace_stop' EXIT

rt_note="SCHED_FIFO allowed"
chrt -f 1 true 2>/dev/null || rt_note="SCHED_FIFO NOT allowed: everything runs SCHED_OTHER"
# PREEMPT_DYNAMIC kernels say at boot which preemption model they run ("none": a FIFO thread
# woken while another task runs in the kernel waits for that task's next preemption point).
preempt=$(dmesg 2>/dev/null | grep -o "Dynamic Preempt: [a-z]*" | tail -1 || true)
echo "== $(uname -srm), $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg); $rt_note${preempt:+; $preempt}"
echo "== $runs runs x $secs s per profile; hogs: $nhogs busy loops; DDS threads priority" \
  "${DDS_THREADS_PRIORITY:-default (rt.priority - 1)}; Cyclone's threads" \
  "${DDS_CYCLONE_PRIORITY:-default (threads.priority - 1, gc 1)}; write_from_rt ${DDS_WRITE_FROM_RT:-0}"
echo "== commit $(git -C "$src" rev-parse --short HEAD 2>/dev/null || echo ?), $(date -u +%FT%TZ)"
bad_runs=0
for prof in $profiles; do
  case "$prof" in
    g1) cfg=$(make_config g1 dds-unitree-g1.yaml 152) ;;
    ros2) cfg=$(make_config ros2 dds-ros2.yaml 153) ;;
    *) echo "unknown profile $prof (g1, ros2)" >&2; exit 2 ;;
  esac
  printf "%-5s %-4s %-5s %-10s %-7s %-9s %-17s %-16s %-13s %-18s\n" profile run exit fault faults \
    overruns hal_write_errors ring_full_drops write_errors commands_withheld
  for r in $(seq 1 "$runs"); do
    hogs=()
    for _ in $(seq 1 "$nhogs"); do (while :; do :; done) & hogs+=($!); done
    chrt -f 70 "$build/hal/dds/drift-ddspeer" --config "$cfg" --duration $((secs + 30)) \
      > "$out/peer-$prof-$r.log" 2>&1 &
    peer=$!
    rc=0
    trace_start
    # The status line (every telemetry.status_period_s) names a latched fault: the trace
    # watcher stops the recorder when it shows one.
    status=--no-status
    [ "${DDS_LOAD_TRACE:-0}" != 0 ] && status=--status
    "$build/daemon/driftd" --config "$cfg" --duration "$secs" "$status" \
      --report-json "$out/report-$prof-$r.json" > "$out/driftd-$prof-$r.log" 2>&1 &
    dpid=$!
    (sleep 3; ps -L -o tid,cls,rtprio,comm -p "$dpid" > "$out/threads-$prof-$r.txt" 2>&1
     if [ "${DDS_LOAD_TRACE:-0}" = all ]; then trace_this "$out/threads-$prof-$r.txt"; fi) &
    snap=$!
    traced=0
    while kill -0 "$dpid" 2>/dev/null; do
      if [ "${DDS_LOAD_TRACE:-0}" != 0 ] && [ "$traced" = 0 ] &&
         grep -q "faults [1-9]" "$out/driftd-$prof-$r.log"; then
        trace_save "$out/trace-$prof-$r.txt"; traced=1
        echo "   (fault: trace saved to $out/trace-$prof-$r.txt)"
      fi
      sleep 0.1
    done
    wait "$dpid" || rc=$?
    wait "$snap" 2>/dev/null || true
    if [ "${DDS_LOAD_TRACE:-0}" = all ] && [ "$traced" = 0 ]; then
      trace_save "$out/trace-$prof-$r.txt"; traced=2
    fi
    if [ "$traced" != 0 ]; then
      "$py" "$src/tests/stress/sched_gaps.py" "$out/trace-$prof-$r.txt" \
        --tids "$out/threads-$prof-$r.txt" \
        > "$out/trace-$prof-$r-gaps.txt" 2>&1 || true
      [ "$traced" = 2 ] && rm -f "$out/trace-$prof-$r.txt"
    fi
    kill "$peer" 2>/dev/null || true
    wait "$peer" 2>/dev/null || true
    peer=
    for p in "${hogs[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${hogs[@]}"; do wait "$p" 2>/dev/null || true; done
    hogs=()
    line=$("$py" - "$out/report-$prof-$r.json" <<'PY'
import json, re, sys
try:
    text = open(sys.argv[1]).read()
    rep = json.loads(text)
except Exception as e:  # no report: driftd did not get that far
    print("none ? ? ? ? ? ? ?"); sys.exit(0)
def find(obj, key):
    if isinstance(obj, dict):
        if key in obj: return obj[key]
        for v in obj.values():
            r = find(v, key)
            if r is not None: return r
    elif isinstance(obj, list):
        for v in obj:
            r = find(v, key)
            if r is not None: return r
    return None
vals = [find(rep, k) for k in ("fault", "faults", "overruns", "hal_write_errors",
                               "dds.ring_full_drops", "dds.write_errors", "dds.commands_withheld")]
print(" ".join("?" if v is None else str(v) for v in vals))
PY
)
    read -r fault faults overruns we rf wr wh <<< "$line"
    printf "%-5s %-4s %-5s %-10s %-7s %-9s %-17s %-16s %-13s %-18s\n" "$prof" "$r" "$rc" "$fault" \
      "$faults" "$overruns" "$we" "$rf" "$wr" "$wh"
    if [ "$rc" != 0 ] || [ "$fault" != none ] || [ "$faults" != 0 ]; then
      bad_runs=$((bad_runs + 1))
      if [ "${DDS_LOAD_UNTIL_FAULT:-0}" = 1 ]; then break 2; fi
    fi
  done
done
echo "== runs with a fault (or a failed driftd): $bad_runs; logs and reports in $out"
[ "$bad_runs" -eq 0 ]
