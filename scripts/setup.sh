#!/usr/bin/env bash
# Installs every Debian package that arealight's build, tests and programs need (skipping what is
# already present) and the npm packages of the tests (scripts/npm.sh, from package-lock.json),
# then configures and builds the project (Release, warnings as errors).
#   scripts/setup.sh            install + build
#   scripts/setup.sh --deps     install only
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config ninja-build
  # headless GL: EGL + Mesa (llvmpipe, surfaceless and device platforms), GL loading
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgbm1 libepoxy-dev
  # math, scenes, images
  libglm-dev libtinygltf-dev libopenimageio-dev openimageio-tools
  # compressed glTF meshes (Draco, meshoptimizer)
  libdraco-dev libmeshoptimizer-dev
  # HTTP and JSON
  libcpp-httplib-dev nlohmann-json3-dev libssl-dev zlib1g-dev libbrotli-dev
  # light videos decoded from memory
  libavformat-dev libavcodec-dev libavutil-dev libswscale-dev
  # fuzz targets (libFuzzer)
  clang libclang-rt-dev
  # shader validation, tests, benchmarks
  glslang-tools googletest libgtest-dev libgmock-dev libbenchmark-dev
  # CPU reference
  libembree-dev
  # test tooling: HTTP client, video encoder, browser (driven by playwright-core), node
  curl ffmpeg python3 chromium fonts-liberation nodejs
  # benchmark charts
  gnuplot-nox
)

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

"$root/scripts/apt_install.sh" setup "${PACKAGES[@]}"
# Debian 12 packages npm apart from nodejs; elsewhere (NodeSource's nodejs) it comes with node.
if ! command -v npm >/dev/null; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends npm
fi
"$root/scripts/npm.sh"

[ "${1:-}" = "--deps" ] && exit 0

build="${BUILD_DIR:-$root/build}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DAREALIGHT_WERROR=ON >/dev/null
cmake --build "$build" --parallel "$(nproc)"
