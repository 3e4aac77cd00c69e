#!/usr/bin/env bash
# Installs every build, test and tooling dependency of drift-rt from Debian 12 packages.
# Idempotent; safe to run again. Needs root (or sudo).
set -euo pipefail

pkgs=(
  build-essential cmake ninja-build pkg-config git
  clang clang-format clang-tidy libclang-rt-14-dev
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  cyclonedds-dev cyclonedds-tools
  libopencv-dev gstreamer1.0-plugins-base
  libsystemd-dev systemd
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  rt-tests iproute2 can-utils
  python3-torch python3-numpy python3-yaml python3-matplotlib libopenblas0-pthread
  libmujoco-dev libegl-dev libegl1-mesa libgl1-mesa-dri
  dpkg-dev file
  libzstd-dev zlib1g-dev libjpeg-dev python3-h5py python3-zstandard python3-pil
  linux-perf
)
# node + npm for the independent MCAP reader of the recording tests (@mcap/core) and for
# tests/bench/ort (onnxruntime-node); a node that is already installed (e.g. from NodeSource,
# which bundles npm) is kept.
command -v node >/dev/null 2>&1 || pkgs+=(nodejs)
command -v npm >/dev/null 2>&1 || pkgs+=(npm)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages already installed"
else
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# @mcap/core (+ its zstd decompressor) into the recording test's folder, from its lock file;
# node_modules there is ignored by git.
node_dir="$(dirname "$0")/../tests/integration/record/node"
if [ ! -d "$node_dir/node_modules/@mcap/core" ] || [ ! -d "$node_dir/node_modules/@foxglove/wasm-zstd" ]; then
  echo "install-deps: npm ci in tests/integration/record/node"
  (cd "$node_dir" && npm ci --no-audit --no-fund)
fi
