#!/usr/bin/env bash
# Sets up, builds and runs every test: the concurrency tests under ThreadSanitizer, then the
# whole suite (unit, stress, integration) with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh

echo "== ThreadSanitizer: queue, state board, executor =="
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIFT_SANITIZE=thread \
  -DDRIFT_BUILD_BENCH=OFF >/dev/null
tsan_tests=(chunk_queue_test queue_stress_test executor_test rt_pieces_test)
cmake --build build-tsan -j"$(nproc)" --target "${tsan_tests[@]}"
for t in "${tsan_tests[@]}"; do
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
    DRIFT_SOURCE_DIR="$PWD" "build-tsan/tests/unit/rt/$t" --gtest_brief=1
done

echo "== CTest: all tests =="
ctest --test-dir build --output-on-failure -j2 --timeout 600
