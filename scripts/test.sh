#!/usr/bin/env bash
# Sets up, builds and runs every test: the concurrency tests under ThreadSanitizer, then the
# whole suite (unit, stress, integration) with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh

echo "== ThreadSanitizer: SPSC ring, queue, state board, executor, vision boards, vision pipeline =="
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIFT_SANITIZE=thread \
  -DDRIFT_BUILD_BENCH=OFF >/dev/null
tsan_tests=(base/base_spsc_ring_test rt/chunk_queue_test rt/queue_stress_test rt/executor_test rt/rt_pieces_test
  vision/boards/observation_board_test vision/boards/feature_board_test
  vision/boards/boards_stress_test vision/pipeline/vision_pipeline_test)
cmake --build build-tsan -j"$(nproc)" --target "${tsan_tests[@]##*/}"
for t in "${tsan_tests[@]}"; do
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
    DRIFT_SOURCE_DIR="$PWD" "build-tsan/tests/unit/$t" --gtest_brief=1
done

echo "== CTest: all tests =="
ctest --test-dir build --output-on-failure -j2 --timeout 600
