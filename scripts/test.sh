#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite: what CI runs (.ci/run calls exactly this).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MVPOSE_BUILD_DIR:-$root/build}
# Warnings in mvpose's own code fail this build.
MVPOSE_CMAKE_ARGS="-DMVPOSE_WERROR=ON ${MVPOSE_CMAKE_ARGS:-}" "$root/scripts/bootstrap.sh" "$build"
cd "$build"
ctest --output-on-failure -j "$(nproc)"
