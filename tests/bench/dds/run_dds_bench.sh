#!/usr/bin/env bash
# Cyclone DDS round-trip benchmark on loopback, in one run:
#   1. ddsperf ping/pong (Cyclone's own latency tool, KS topic, keep-last-1) for reference;
#   2. drift's command round trip: DdsHal::write() -> drift-ddspeer --echo -> state back.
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

echo "== ddsperf ping/pong, ${secs} s, domain 150"
ddsperf -i 150 -D $((secs + 3)) pong > "$out/ddsperf-pong.txt" 2>&1 &
pong=$!
ddsperf -i 150 -D "$secs" ping > "$out/ddsperf-ping.txt" 2>&1 || true
wait "$pong" || true
grep -E "rtt|roundtrip|ping" "$out/ddsperf-ping.txt" | tail -n 5 || cat "$out/ddsperf-ping.txt"

echo "== drift DdsHal round trip (drift_native profile), ${samples} samples, domain 151"
cfg="$src/tests/bench/dds/bench-native.yaml"
"$build/hal/dds/drift-ddspeer" --config "$cfg" --echo --duration 600 > "$out/peer.log" 2>&1 &
peer=$!
trap 'kill $peer 2>/dev/null || true' EXIT
"$build/tests/bench/dds/drift_dds_rtt_bench" --config "$cfg" --samples "$samples" \
  --json "$out/drift-rtt.json"
kill "$peer" 2>/dev/null || true
wait "$peer" 2>/dev/null || true
