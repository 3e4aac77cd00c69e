#!/usr/bin/env bash
# Cyclone DDS round-trip benchmark on loopback, in one run:
#   1. ddsperf ping/pong (Cyclone's own latency tool, KS topic, keep-last-1) for reference;
#   2. drift's command round trip: DdsHal::write() -> drift-ddspeer --echo -> state back, on
#      the default path (send thread) and with hal.dds.write_from_rt (dds_write in write()).
# Both use tests/dds/cyclonedds-loopback.xml (lo only, no multicast): nothing leaves the machine.
#
# ddsperf prints HALF the round trip (ddsperf.c, process_pong: `(tnow - source_timestamp) / 2`,
# a one-way estimate; per second, count x 2 x mean = 1 s). Its round trip is twice the printed
# value, and that is what drift's round trip (a full one) is compared with.
#
# Each part runs in two scheduling setups, the same for both sides:
#   plain     every process started as it is (SCHED_OTHER, any CPU); drift's HAL gives its send
#             thread and its Cyclone receive thread SCHED_FIFO 79 (hal.dds.threads' default).
#   cpu-fifo  every process (ddsperf ping and pong; drift-ddspeer and the bench) started with
#             `taskset -c CPU chrt -f 79`: all their threads on one CPU at SCHED_FIFO 79.
#
#   tests/bench/dds/run_dds_bench.sh [BUILD_DIR] [SECONDS] [SAMPLES]
# DRIFT_BENCH_SETUPS="plain cpu-fifo" (the default) picks the setups, DRIFT_BENCH_CPU the CPU
# of cpu-fifo (default: the last one), DRIFT_BENCH_OUT the output folder.
set -euo pipefail

src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
build="$(cd "${1:-$src/build}" && pwd)"
secs="${2:-10}"
samples="${3:-20000}"
out="${DRIFT_BENCH_OUT:-$build/bench-dds}"
setups="${DRIFT_BENCH_SETUPS:-plain cpu-fifo}"
cpu="${DRIFT_BENCH_CPU:-$(($(nproc) - 1))}"
mkdir -p "$out"
export CYCLONEDDS_URI="file://$src/tests/dds/cyclonedds-loopback.xml"

echo "== host: $(uname -srm), $(nproc) CPUs; Cyclone DDS $(dpkg-query -W -f='${Version}' cyclonedds-tools 2>/dev/null || echo '?'); $(uptime)"

# ddsperf prints one line per second: "... mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N"
# (each value half a round trip). Prints the summary; writes "MEDIAN_RTT P99_RTT" to $3.
ddsperf_summary() {
  awk -v label="$2" -v rt="$3" '/ 50% / {
    for (i = 1; i <= NF; i++) {
      if ($i == "50%") { v = $(i + 1); sub("us", "", v); v += 0; p50 += v }
      if ($i == "99%") { v = $(i + 1); sub("us", "", v); v += 0; p99 += v; if (v > w99) w99 = v }
      if ($i == "max") { v = $(i + 1); sub("us", "", v); v += 0; if (v > mx) mx = v }
      if ($i == "cnt") cnt += $(i + 1)
    }
    n++
  } END {
    if (n == 0) { print "ddsperf " label ": no ping results"; exit 1 }
    printf "ddsperf ping/pong %s: %d round trips over %d s  printed (half a round trip): median %.1f us  p99 %.1f us  ->  round trip median %.1f us  p99 %.1f us (mean of per-second values; worst second p99 %.1f us, max %.1f us)\n", label, cnt, n, p50 / n, p99 / n, 2 * p50 / n, 2 * p99 / n, 2 * w99, 2 * mx
    printf("%.2f %.2f\n", 2 * p50 / n, 2 * p99 / n) > rt
  }' "$1"
}

cfg="$src/tests/bench/dds/bench-native.yaml"
peer=
trap '[ -n "$peer" ] && kill $peer 2>/dev/null || true' EXIT

for setup in $setups; do
  case "$setup" in
    plain) pre=() ;;
    cpu-fifo) pre=(taskset -c "$cpu" chrt -f 79) ;;
    *) echo "unknown setup '$setup' (plain, cpu-fifo)" >&2; exit 2 ;;
  esac
  echo "== setup $setup: ${pre[*]:-no taskset/chrt}"
  # Payload 12 bytes (ddsperf's minimum) and 2600 bytes (about one NativeCommand on the wire).
  for size in 12 2600; do
    echo "== ddsperf ping/pong, ${secs} s, size ${size}, domain 150"
    "${pre[@]}" ddsperf -i 150 -D $((secs + 3)) pong > "$out/ddsperf-pong-$setup-$size.txt" 2>&1 &
    pong=$!
    "${pre[@]}" ddsperf -i 150 -D "$secs" ping size "$size" > "$out/ddsperf-ping-$setup-$size.txt" 2>&1 || true
    wait "$pong" || true
    ddsperf_summary "$out/ddsperf-ping-$setup-$size.txt" "size $size" "$out/ddsperf-rt-$setup-$size.txt" \
      | tee "$out/ddsperf-summary-$setup-$size.txt"
  done
  # Both command paths: the default (RT thread -> ring -> send thread -> dds_write) and
  # hal.dds.write_from_rt (dds_write inside write()). A fresh peer for each: the peer answers
  # only the first writer it saw (a robot locked to its commander).
  for path in send-thread write-from-rt; do
    echo "== drift DdsHal round trip (drift_native profile, $path), ${samples} samples, domain 151"
    "${pre[@]}" "$build/hal/dds/drift-ddspeer" --config "$cfg" --echo --duration 600 > "$out/peer-$setup-$path.log" 2>&1 &
    peer=$!
    extra=()
    if [ "$path" = write-from-rt ]; then extra=(--write-from-rt); fi
    "${pre[@]}" "$build/tests/bench/dds/drift_dds_rtt_bench" --config "$cfg" --samples "$samples" \
      --json "$out/drift-rtt-$setup-$path.json" "${extra[@]}" 2> "$out/drift-rtt-$setup-$path.log"
    kill "$peer" 2>/dev/null || true
    wait "$peer" 2>/dev/null || true
    peer=
  done
done

# One line per setup: ddsperf's round trip (2600 B) next to both drift paths, and the ratios.
echo "== summary (round trips; ratio = drift median / ddsperf 2600 B round-trip median)"
num() { sed -n "s/.*\"$2\": \([0-9.e+-]*\).*/\1/p" "$1"; }
for setup in $setups; do
  read -r d50 d99 < "$out/ddsperf-rt-$setup-2600.txt"
  line="$setup: ddsperf 2600 B ${d50} / ${d99} us"
  for path in send-thread write-from-rt; do
    j="$out/drift-rtt-$setup-$path.json"
    m=$(num "$j" median_us)
    p=$(num "$j" p99_us)
    a=$(num "$j" write_allocs_per_command)
    line+="; $path $(printf '%.1f / %.1f' "$m" "$p") us ($(awk -v a="$m" -v b="$d50" 'BEGIN { printf "%.2fx", a / b }'), ${a} allocs/command)"
  done
  echo "$line"
done
echo "== $(uptime)"
