#!/usr/bin/env bash
# Installs every Debian package that arealight's build, tests and programs need (skipping what is
# already present) and the npm packages of the tests (scripts/npm.sh, from package-lock.json),
# then configures and builds the project (Release, warnings as errors).
#   scripts/setup.sh            install + build
#   scripts/setup.sh --deps     install only
#   scripts/setup.sh --runtime  only what a built arealightd needs to run (docker/Dockerfile's
#                               runtime stage): no compiler, no headers, no test tools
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
  # test tooling: HTTP client, video encoder, browser (driven by playwright-core), node, the
  # balancer of the loopback cluster test, YAML for the Kubernetes manifest check
  curl ffmpeg python3 chromium fonts-liberation nodejs nginx python3-yaml
  # benchmark charts
  gnuplot-nox
  # the code's size limits (tests/structure/check_structure.py finds functions with it)
  universal-ctags
)

# The shared libraries arealightd links (readelf -d) and loads (EGL through GLVND: Mesa's vendor
# and llvmpipe; NVIDIA's comes from the container runtime), and curl for the image's HEALTHCHECK.
RUNTIME_PACKAGES=(
  libegl1 libgl1 libopengl0 libegl-mesa0 libgl1-mesa-dri libgbm1 libepoxy0
  libopenimageio2.4 libcpp-httplib0.11 libssl3 zlib1g libbrotli1
  libavformat59 libavcodec59 libavutil57 libswscale6
  curl ca-certificates
)

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [ "${1:-}" = "--runtime" ]; then
  "$root/scripts/apt_install.sh" setup "${RUNTIME_PACKAGES[@]}"
  exit 0
fi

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
