#!/usr/bin/env bash
# Builds mvpose with clang under AddressSanitizer and UndefinedBehaviorSanitizer, with the libFuzzer
# targets (fuzz/, run by scripts/fuzz.sh), in build-sanitize/, then runs the whole test suite there.
# A sanitizer report stops the test that caused it (undefined behaviour included) and fails it.
#   scripts/sanitize.sh              build and run every test
#   scripts/sanitize.sh -R Npy       build, then only the tests matching a ctest regex
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MVPOSE_SANITIZE_BUILD_DIR:-$root/build-sanitize}

# The libraries bootstrap installs, and clang with its sanitizer and libFuzzer runtimes.
MVPOSE_EXTRA_PACKAGES="clang libclang-rt-dev" "$root/scripts/bootstrap.sh" --install-only

# -O1 -g1: line numbers in every report at a fraction of a full debug build's cost.
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DMVPOSE_SANITIZE=address,undefined -DMVPOSE_FUZZ=ON
cmake --build "$build" -j "$(nproc)"

# abort_on_error: a report ends the test process, so ctest counts the test as failed.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
source "$root/scripts/lib/sanitizer_env.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" "$@"
