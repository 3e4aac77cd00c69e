#!/usr/bin/env bash
# Configures and builds drift-rt into ./build (warnings are errors).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIFT_WERROR=ON >/dev/null
# Targets by name (`scripts/build.sh driftd drift-vision`); a leading --target is accepted too.
if [ "${1:-}" = "--target" ]; then shift; fi
if [ "$#" -gt 0 ]; then
  cmake --build build -j"$(nproc)" --target "$@"
else
  cmake --build build -j"$(nproc)"
fi
