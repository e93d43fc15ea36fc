#!/usr/bin/env bash
# Installs cnnslam's build dependencies (Debian 12 packages only) and builds it in build/.
# Idempotent: re-running skips installed packages and rebuilds incrementally.
#   scripts/setup.sh             install + configure + build (Release)
#   SKIP_APT=1 scripts/setup.sh  build only
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev libspdlog-dev libcli11-dev libtbb-dev
  libceres-dev
  # the global model's mesh (map_mesh.ply: TSDF integration and marching cubes)
  libopen3d-dev
  # a JPEG whose image data ends early is refused (libjpeg's warnings; OpenCV pads it silently)
  libjpeg-dev
  # SHA-256 of the networks' weights (cnnslam models)
  libssl-dev
  # the browser viewer (cnnslam run --serve): its server, three.js; a headless browser for its test
  libcpp-httplib-dev libjs-three chromium-headless-shell
  libgtest-dev libgmock-dev libbenchmark-dev
  # the readers' fuzz targets (libFuzzer; scripts/fuzz.sh)
  clang-14 libclang-rt-14-dev
  # the Python module (build/python) and its test
  pybind11-dev python3-dev
  # test fixtures only (an independent numpy ATE; images for the Python API's test); never a runtime dependency
  python3-numpy python3-opencv
)

if [[ "${SKIP_APT:-0}" != 1 ]]; then
  missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "setup: installing ${missing[*]}"
    SUDO=""
    [[ $(id -u) -ne 0 ]] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  else
    echo "setup: all packages present"
  fi
fi

BUILD_DIR="${BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" ${CMAKE_ARGS:-}
cmake --build "$BUILD_DIR" -j"$(nproc)"
echo "setup: built $BUILD_DIR/app/cnnslam"
