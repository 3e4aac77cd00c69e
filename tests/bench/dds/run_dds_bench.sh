#!/usr/bin/env bash
# Cyclone DDS round-trip benchmark on loopback, in one run:
#   1. ddsperf ping/pong (Cyclone's own latency tool, KS topic, keep-last-1) for reference;
#   2. drift's command round trip: DdsHal::write() -> drift-ddspeer --echo -> state back, on
#      the default path (send thread) and with hal.dds.write_from_rt (dds_write in write()).
# Both use tests/dds/cyclonedds-loopback.xml (lo only, no multicast): nothing leaves the machine.
#
#   tests/bench/dds/run_dds_bench.sh [BUILD_DIR] [SECONDS] [SAMPLES]
set -euo pipefail

src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
build="$(cd "${1:-$src/build}" && pwd)"
secs="${2:-10}"
samples="${3:-20000}"
out="${DRIFT_BENCH_OUT:-$build/bench-dds}"
mkdir -p "$out"
export CYCLONEDDS_URI="file://$src/tests/dds/cyclonedds-loopback.xml"

echo "== host: $(uname -srm), $(nproc) CPUs; Cyclone DDS $(dpkg-query -W -f='${Version}' cyclonedds-tools 2>/dev/null || echo '?')"

# ddsperf prints one line per second: "... mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N".
ddsperf_summary() {
  awk -v label="$2" '/ 50% / {
    for (i = 1; i <= NF; i++) {
      if ($i == "50%") { v = $(i + 1); sub("us", "", v); v += 0; p50 += v }
      if ($i == "99%") { v = $(i + 1); sub("us", "", v); v += 0; p99 += v; if (v > w99) w99 = v }
      if ($i == "max") { v = $(i + 1); sub("us", "", v); v += 0; if (v > mx) mx = v }
      if ($i == "cnt") cnt += $(i + 1)
    }
    n++
  } END {
    if (n == 0) { print "ddsperf " label ": no ping results"; exit 1 }
    printf "ddsperf ping/pong %s: %d round trips over %d s  median %.1f us  p99 %.1f us (mean of per-second values; worst second %.1f us)  max %.1f us\n", label, cnt, n, p50 / n, p99 / n, w99, mx
  }' "$1"
}

# Payload 12 bytes (ddsperf's minimum) and 2600 bytes (about one NativeCommand on the wire).
for size in 12 2600; do
  echo "== ddsperf ping/pong, ${secs} s, size ${size}, domain 150"
  ddsperf -i 150 -D $((secs + 3)) pong > "$out/ddsperf-pong-$size.txt" 2>&1 &
  pong=$!
  ddsperf -i 150 -D "$secs" ping size "$size" > "$out/ddsperf-ping-$size.txt" 2>&1 || true
  wait "$pong" || true
  ddsperf_summary "$out/ddsperf-ping-$size.txt" "size $size" | tee "$out/ddsperf-summary-$size.txt"
done

cfg="$src/tests/bench/dds/bench-native.yaml"
peer=
trap '[ -n "$peer" ] && kill $peer 2>/dev/null || true' EXIT
# Both command paths: the default (RT thread -> ring -> send thread -> dds_write) and
# hal.dds.write_from_rt (dds_write inside write()). A fresh peer for each: the peer answers
# only the first writer it saw (a robot locked to its commander).
for path in send-thread write-from-rt; do
  echo "== drift DdsHal round trip (drift_native profile, $path), ${samples} samples, domain 151"
  "$build/hal/dds/drift-ddspeer" --config "$cfg" --echo --duration 600 > "$out/peer-$path.log" 2>&1 &
  peer=$!
  extra=()
  if [ "$path" = write-from-rt ]; then extra=(--write-from-rt); fi
  "$build/tests/bench/dds/drift_dds_rtt_bench" --config "$cfg" --samples "$samples" \
    --json "$out/drift-rtt-$path.json" "${extra[@]}" 2> "$out/drift-rtt-$path.log"
  kill "$peer" 2>/dev/null || true
  wait "$peer" 2>/dev/null || true
  peer=
done
