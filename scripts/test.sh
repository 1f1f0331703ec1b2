#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite: what CI runs (.ci/run calls exactly this).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MVPOSE_BUILD_DIR:-$root/build}
"$root/scripts/bootstrap.sh" "$build"
cd "$build"
ctest --output-on-failure -j "$(nproc)"
