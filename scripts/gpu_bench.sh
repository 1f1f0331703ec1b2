#!/usr/bin/env bash
# The GPU measurements, in one run: builds mvpose against a CUDA LibTorch, runs the tests that
# compare CUDA with the CPU, then times DLT-SII against the SVD DLT (`mvpose bench dlt`, the
# paper's Figure 3c) and a 4-view frame of the paper's network (ResNet-152 at torchvision's width,
# 256 px crops, canonical fusion, BatchNorm folded as predict runs it; the paper: 0.04 s on a
# Pascal TITAN X). Everything it prints is kept under OUT.
#
#   scripts/gpu_bench.sh [OUT]        (default experiments/work/gpu)
#
#   TORCH_DIR  folder of TorchConfig.cmake; default: the one of python3's torch, where it is a
#              CUDA build (torch.utils.cmake_prefix_path), else the system's LibTorch
#   DEVICE     cuda (default), or cpu to try the script on a machine without a GPU
#   BUILD      build folder (default build-$DEVICE)
#   REPEATS    timed runs per measurement (default 10)
#
# The machine needs what scripts/bootstrap.sh installs on Debian besides LibTorch (Eigen, OpenCV,
# yaml-cpp, CLI11, spdlog, GoogleTest, CMake and a C++17 compiler). Run it with nothing else on
# the machine: it times.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-experiments/work/gpu}
device=${DEVICE:-cuda}
build=${BUILD:-build-$device}
repeats=${REPEATS:-10}
python=${PYTHON:-python3}
case "$device" in
  cuda | cpu) ;;
  *) echo "gpu_bench.sh: DEVICE must be cuda or cpu, got '$device'" >&2; exit 2 ;;
esac
mkdir -p "$out"

torch_dir=${TORCH_DIR:-}
if [ -z "$torch_dir" ] && [ "$device" = cuda ]; then
  torch_dir=$("$python" -c 'import torch, torch.utils
print(torch.utils.cmake_prefix_path + "/Torch" if torch.version.cuda else "")' 2>/dev/null || true)
  [ -n "$torch_dir" ] || echo "gpu_bench.sh: $python has no CUDA torch; using the system's LibTorch" >&2
fi

{
  echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), commit $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
  echo "# $(nproc) cores: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
  if command -v nvidia-smi > /dev/null; then
    echo "# GPU: $(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader)"
  fi
  echo "# LibTorch: ${torch_dir:-the system one}; device $device"
} | tee "$out/machine.txt"

echo "building in $build (log: $out/build.log)"
if ! { cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release ${torch_dir:+-DTorch_DIR="$torch_dir"} &&
  cmake --build "$build" -j "$(nproc)"; } > "$out/build.log" 2>&1; then
  tail -40 "$out/build.log" >&2
  echo "gpu_bench.sh: the build failed; the whole log is $out/build.log" >&2
  exit 1
fi
mvpose="$build/mvpose"

# The tests that run the same inputs on CUDA and on the CPU (they skip where there is no GPU),
# with the DLT's and the models' other tests beside them.
(cd "$build" && ctest -R 'Cuda|DltSii|MultiViewPose' --output-on-failure) 2>&1 |
  tee "$out/tests.txt"

"$mvpose" bench dlt --out "$out/dlt" --device "$device" --repeats "$repeats" 2>&1 |
  tee "$out/dlt.txt"
"$mvpose" bench model --variants canonical --device "$device" --depth 152 --size 256 --views 4 \
  --batch 1 --repeats "$repeats" --fold-bn model.backbone.width=64 2>&1 |
  tee "$out/frame_resnet152.txt"
echo "wrote $out/"
