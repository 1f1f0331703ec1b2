#!/usr/bin/env bash
# Installs what mvpose needs from Debian's packages (only what is missing), then configures and
# builds in Release. Idempotent: with everything present it only runs the (incremental) build.
#   scripts/bootstrap.sh [build-dir]        (default: build)
#   scripts/bootstrap.sh --install-only     packages only (MVPOSE_EXTRA_PACKAGES adds to them)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
install_only=0
if [[ ${1:-} == --install-only ]]; then
  install_only=1
  shift
fi
build=${1:-$root/build}

packages=(cmake g++ make ccache pkg-config clang-format-14
  libtorch-dev libeigen3-dev libopencv-dev libjpeg62-turbo-dev libyaml-cpp-dev libcli11-dev
  libspdlog-dev libgtest-dev libtomlplusplus-dev nlohmann-json3-dev libgloo-dev
  libopenblas0-openmp
  python3-torch python3-torchvision python3-numpy python3-matplotlib python3-yaml
  ${MVPOSE_EXTRA_PACKAGES:-})
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "bootstrap: installing ${missing[*]}"
  sudo_cmd=""
  [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# LibTorch does its BLAS/LAPACK through the system's libblas.so.3: make sure it is OpenBLAS, not the
# reference BLAS (a small training step is about 5x faster).
blas=$(update-alternatives --query libblas.so.3-x86_64-linux-gnu 2>/dev/null | awk '/^Value:/{print $2}')
if [[ -n "$blas" && "$blas" != *openblas* ]]; then
  echo "bootstrap: warning: libblas.so.3 is $blas, not OpenBLAS (update-alternatives --config libblas.so.3-x86_64-linux-gnu)" >&2
fi

((install_only)) && exit 0

jobs=$(nproc)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release ${MVPOSE_CMAKE_ARGS:-}
cmake --build "$build" -j "$jobs"
