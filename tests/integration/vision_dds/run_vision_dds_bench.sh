#!/usr/bin/env bash
# Observation -> feature round trip over Cyclone DDS on loopback (docs/dds.md "Features over
# DDS"): drift-ddsbackbone serves, a second drift-ddsbackbone --bench plays the robot PC
# (VisionObservationPublisher -> backbone -> VisionFeatureSubscriber), one frame in flight.
# For each shape: 224x224 frames with small, GR00T-sized and large feature tensors, and one
# 640x480 frame. Loopback only (cyclonedds-vision-loopback.xml): nothing leaves the machine.
#
#   tests/integration/vision_dds/run_vision_dds_bench.sh [BUILD_DIR] [SAMPLES] [XML]
set -euo pipefail

src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
build="$(cd "${1:-$src/build}" && pwd)"
samples="${2:-2000}"
xml="${3:-$src/tests/integration/vision_dds/cyclonedds-vision-loopback.xml}"
bin="$build/comms/dds/dds_backbone/drift-ddsbackbone"
out="${DRIFT_BENCH_OUT:-$build/bench-vision-dds}"
mkdir -p "$out"
domain=152

echo "== host: $(uname -srm), $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg); Cyclone DDS" \
  "$(dpkg-query -W -f='${Version}' cyclonedds-tools 2>/dev/null || echo '?');" \
  "rmem_max $(cat /proc/sys/net/core/rmem_max); $(basename "$xml")"

# width height tokens dim
for shape in "224 224 17 64" "224 224 65 1536" "224 224 257 2048" "640 480 65 1536"; do
  read -r w h t d <<< "$shape"
  tag="${w}x${h}-${t}x${d}"
  "$bin" --domain $domain --cyclonedds-config "$xml" --dim "$d" --tokens "$t" \
    > "$out/backbone-$tag.txt" 2>&1 &
  bb=$!
  "$bin" --bench "$samples" --width "$w" --height "$h" --dim "$d" --tokens "$t" \
    --domain $domain --cyclonedds-config "$xml" --bench-json "$out/bench-$tag.json" || true
  kill "$bb" 2> /dev/null || true
  wait "$bb" 2> /dev/null || true
  echo "  backbone: $(grep -o 'compute median.*' "$out/backbone-$tag.txt" || echo '?')"
done
