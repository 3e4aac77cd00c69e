#!/usr/bin/env bash
# Sets up, builds and runs every test: the tests labelled tsan under ThreadSanitizer, then the
# whole suite (unit, stress, integration) with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh

# The TSan job builds exactly the targets whose tests carry CTest label "tsan" (target
# tsan_tests, list in build-tsan/tsan_targets.txt; tests/CMakeLists.txt) and runs them.
echo "== ThreadSanitizer: every test labelled tsan (lock-free and concurrent types) =="
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIFT_SANITIZE=thread \
  -DDRIFT_BUILD_BENCH=OFF >/dev/null
cmake --build build-tsan -j"$(nproc)" --target tsan_tests
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp" \
  ctest --test-dir build-tsan -L tsan --output-on-failure -j2 --timeout 600

echo "== CTest: all tests =="
ctest --test-dir build --output-on-failure -j2 --timeout 600
