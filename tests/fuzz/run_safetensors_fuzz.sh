#!/usr/bin/env bash
# Builds the safetensors loader fuzzer with clang (libFuzzer + ASan + UBSan) and runs it for
# a bounded time. Usage: tests/fuzz/run_safetensors_fuzz.sh [seconds=60] [build dir]
# Exit status is non-zero if the fuzzer finds a crash, a leak or undefined behaviour.
set -euo pipefail
SECONDS_TO_RUN="${1:-60}"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
OUT="${2:-$ROOT/build-fuzz}"
CXX="${CXX_FUZZ:-clang++-14}"
mkdir -p "$OUT/corpus"

"$CXX" -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I"$ROOT" \
  "$ROOT/tests/fuzz/safetensors_fuzz.cpp" \
  "$ROOT/policy/head/strict_json.cpp" \
  "$ROOT/policy/head/safetensors.cpp" \
  "$ROOT/policy/head/head_config.cpp" \
  -o "$OUT/safetensors_fuzz"

# Seeds: a valid file with every dtype and metadata, and an empty header.
seed() { # name header data_bytes
  local len=${#2}
  printf "$(printf '\\x%02x' $((len & 255)) $(((len >> 8) & 255)) 0 0 0 0 0 0)" >"$OUT/corpus/$1"
  printf '%s' "$2" >>"$OUT/corpus/$1"
  head -c "$3" /dev/zero >>"$OUT/corpus/$1"
}
seed valid '{"__metadata__":{"format":"drifov-head-v1","n_blocks":"1"},"a":{"dtype":"F32","shape":[2,2],"data_offsets":[0,16]},"b":{"dtype":"BF16","shape":[3],"data_offsets":[16,22]},"c":{"dtype":"F16","shape":[1],"data_offsets":[22,24]}}' 24
seed empty '{}' 0

"$OUT/safetensors_fuzz" -max_total_time="$SECONDS_TO_RUN" -max_len=4096 -timeout=10 \
  -rss_limit_mb=2048 -print_final_stats=1 "$OUT/corpus"
