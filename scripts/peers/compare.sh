#!/usr/bin/env bash
# Runs mvpose's benchmarks and their Python peers (scripts/peers/*.py, on Debian's python3-torch:
# the same LibTorch) one after the other on this machine, with the same settings, and keeps
# every output under OUT (default experiments/work/peers). README's speed comparisons come from it.
#
#   scripts/peers/compare.sh [OUT] [THREADS, default 2]
#
# Run it on an otherwise idle machine: nothing else may share the cores while it times.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-experiments/work/peers}
threads=${2:-2}
# shellcheck source=../lib/tools.sh
source scripts/lib/tools.sh
mkdir -p "$out"
{
  echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), commit $(commit_stamp)"
  echo "# $(nproc) cores: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $threads threads"
} | tee "$out/machine.txt"

# DLT: 4 views, float32, 1 to 1e5 points; the peers at 1e2 to 1e5.
"$mvpose" bench dlt --out "$out/dlt" --threads "$threads" --device cpu --repeats 5 |
  tee "$out/dlt.txt"
"$python" scripts/peers/dlt_peers.py --threads "$threads" --repeats 5 | tee "$out/dlt_peers.csv"

# Training step of the baseline network at the peer's settings: ResNet-18 at torchvision's width,
# decoder of 128 channels (4x4 transposed convolutions), 128 px, 8 frames x 4 views, Adam.
"$mvpose" bench train --variants baseline --stages 2d --views 4 --batch 8 --repeats 7 \
  --threads "$threads" model.backbone.depth=18 model.backbone.width=64 \
  model.decoder.channels=128 model.decoder.kernel=4 data.input_size=128 |
  tee "$out/train_step.txt"
"$python" scripts/peers/train_step_peer.py --size 128 --frames 8 --views 4 --threads "$threads" \
  --depth 18 --decoder-channels 128 --repeats 7 | tee "$out/train_step_peer.txt"

# Encoder, eval, ResNet-18 and ResNet-50 at torchvision's width on 4 crops of 256 px: mvpose's
# "encoder s" column against torchvision's trunk.
for depth in 18 50; do
  "$mvpose" bench model --variants baseline --device cpu --depth "$depth" --size 256 --views 4 \
    --batch 1 --repeats 5 --threads "$threads" model.backbone.width=64 |
    tee "$out/encoder_resnet$depth.txt"
  "$python" scripts/peers/encoder_peer.py --depth "$depth" --size 256 --views 4 \
    --threads "$threads" --repeats 5 | tee "$out/encoder_peer_resnet$depth.txt"
done
