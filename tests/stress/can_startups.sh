#!/usr/bin/env bash
# N driftd start-ups (default 200) on the CAN HAL against drift-canmotors (7 simulated MIT motors
# on two mock buses, config/can-mit.yaml) while CPU hogs compete for every core, so that the gap
# between the end of bring-up and the first RT tick is stretched the way a loaded machine does.
# The simulated motors run SCHED_FIFO (chrt, as motor firmware is never starved by the host's
# load); driftd's bring-up and start-up run in its normal main thread, which the hogs slow down.
# Counted: faults latched within the first 10 ticks (the start-up gap; must be 0), faults later in
# the run (the loaded machine starving driftd's non-RT parts; reported, not the subject), and the
# motors' own command watchdog trips before the first stiff command (the firmware going limp in
# the start-up gap, which the HAL's keep-alive covers: must be 0) and later ones (at the stop,
# between the last tick and deactivate(); reported, not the subject).
#
#   tests/stress/can_startups.sh [BUILD_DIR] [N] [HOGS]
#
# Not part of ctest (it takes minutes and loads the machine on purpose). Exit 0 when every start
# was clean.
set -u
BUILD=${1:-build}
N=${2:-200}
HOGS=${3:-$(nproc)}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
TMP=$(mktemp -d /tmp/drift-can-startups.XXXXXX)
HOG_PIDS=()
cleanup() {
  for p in "${HOG_PIDS[@]}"; do kill "$p" 2>/dev/null; done
  rm -rf "$TMP"
}
trap cleanup EXIT

sed -e "s#/tmp/drift-can-mit-bus0.sock#$TMP/bus0.sock#" \
    -e "s#/tmp/drift-can-mit-bus1.sock#$TMP/bus1.sock#" \
    -e "s#file: trajectories/#file: $SRC/config/trajectories/#" \
    "$SRC/config/can-mit.yaml" > "$TMP/can.yaml"

for _ in $(seq "$HOGS"); do
  ( while :; do :; done ) &
  HOG_PIDS+=($!)
done

FIFO=""
if chrt -f 10 true 2>/dev/null; then FIFO="chrt -f 10"; fi
fail=0 early=0 late=0 trips=0 trip_starts=0 strips=0 strip_starts=0
for i in $(seq "$N"); do
  rm -f "$TMP/ready"
  $FIFO "$BUILD/hal/drift-canmotors" --config "$TMP/can.yaml" --ready-file "$TMP/ready" \
      --report "$TMP/motors.json" > "$TMP/motors.log" 2>&1 &
  mp=$!
  for _ in $(seq 500); do [ -e "$TMP/ready" ] && break; sleep 0.01; done
  "$BUILD/daemon/driftd" --config "$TMP/can.yaml" --duration 0.3 --no-status \
      --shm-name "/drift-can-startups-$$" > "$TMP/driftd.log" 2>&1
  rc=$?
  kill -TERM "$mp" 2>/dev/null
  wait "$mp" 2>/dev/null
  tick=$(grep -o 'executor: fault latched: .* (tick [0-9]*)' "$TMP/driftd.log" | grep -o '[0-9]*)$' | tr -d ')')
  w=$(grep -o '"watchdog_trips": [0-9]*' "$TMP/motors.json" 2>/dev/null | awk '{s += $2} END {print s + 0}')
  sw=$(grep -o '"startup_watchdog_trips": [0-9]*' "$TMP/motors.json" 2>/dev/null | awk '{s += $2} END {print s + 0}')
  trips=$((trips + w - sw))
  [ "$((w - sw))" -gt 0 ] && trip_starts=$((trip_starts + 1))
  strips=$((strips + sw))
  if [ "$sw" -gt 0 ]; then
    strip_starts=$((strip_starts + 1))
    echo "start $i: $sw motor watchdog trips in the start-up gap" >&2
  fi
  if [ -n "$tick" ] && [ "$tick" -lt 10 ]; then
    early=$((early + 1))
    echo "start $i: fault at tick $tick:" >&2
    grep "FAULT\|fault latched" "$TMP/driftd.log" | head -3 >&2
  elif [ -n "$tick" ]; then
    late=$((late + 1))
  elif [ "$rc" -ne 0 ]; then
    fail=$((fail + 1))
    echo "start $i: driftd exit $rc" >&2
    tail -5 "$TMP/driftd.log" >&2
  fi
done
echo "can_startups: $N starts with $HOGS CPU hogs${FIFO:+ (motors: $FIFO)}: $early faults in the" \
     "first 10 ticks, $late faults later in the run, $fail other failures;" \
     "$strips motor watchdog trips at start-up in $strip_starts starts," \
     "$trips at the stop in $trip_starts starts"
[ "$early" -eq 0 ] && [ "$fail" -eq 0 ] && [ "$strips" -eq 0 ]
