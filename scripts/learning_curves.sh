#!/usr/bin/env bash
# The learning-curve study of experiments/learning_curves/: validation 3D-MPJPE on the unseen
# subjects against training wall-clock time on this machine, for configurations that each differ
# in one thing from the study's base (experiments/learning_curves/demo64.yaml, the demo's former
# configuration at 64 px). Writes
# experiments/learning_curves/curves.png and table.md (nothing in them is typed by hand).
#
#   scripts/learning_curves.sh [run names...]      (default: all, in the order below)
#
# The figure and table show the runs whose folders are present. LEARNING_CURVES_OUT=DIR writes
# them to DIR instead (for a few runs measured apart from the rest).
#
# Every run validates after each epoch, so its metrics_epochs.csv is its curve (`seconds` since the
# run started, validation passes included). Variants that cost more per step get fewer epochs, so
# that every run takes about the base's time: the table compares them at a matched budget. The run
# `demo` is the demo's configuration (configs/train/demo.yaml) as overrides of the base, with the
# base's transposed convolutions (model.decoder.upsampling) as when the study was run.
# Finished runs (summary.json) are kept, unfinished ones resume from their last checkpoint; remove
# experiments/work/learning_curves/<name> to train one again. Run nothing else on the machine
# meanwhile: the x axis is wall-clock time.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=lib/tools.sh
source scripts/lib/tools.sh
# shellcheck source=lib/runs.sh
source scripts/lib/runs.sh
work=experiments/work/learning_curves
out=${LEARNING_CURVES_OUT:-experiments/learning_curves}
mkdir -p "$work" "$out"

base=experiments/learning_curves/demo64.yaml
# name -> overrides of the base (one change each, with its epochs where the cost differs).
declare -A runs=(
  [demo64]=""
  [beta100]="model.soft_argmax.beta=100"
  [old_decoder]="model.decoder.kernel=3 model.decoder.init=small"
  [kernel3]="model.decoder.kernel=3"
  [old_model]="model.soft_argmax.beta=100 model.decoder.kernel=3 model.decoder.init=small"
  [constant_lr]="train.stage1.schedule.kind=constant train.stage1.schedule.warmup_steps=0 train.stage2.schedule.kind=constant"
  [subjects8]="data.subjects=[S1,S5,S6,S7,S8,T01,T02,T03] train.stage1.epochs=50 train.stage2.epochs=10 train.val_every=5"
  [subjects40]="data.subjects=[S1,S5,S6,S7,S8,$(seq -f 'T%02g' -s , 1 35)] train.stage1.epochs=10 train.stage2.epochs=2"
  [no_rotation]="data.augment.rotation_deg=0"
  [width64]="model.backbone.width=64 train.max_batches=375 train.stage1.epochs=2 train.stage2.epochs=1"
  [input96]="data.input_size=96 model.input_size=96 train.max_batches=450 train.stage1.epochs=2 train.stage2.epochs=1"
  [input96_long]="data.input_size=96 train.stage1.epochs=3"
  [demo]="data.input_size=96 train.max_batches=450 train.stage1.epochs=3"
)
order=(demo64 old_model kernel3 subjects8 subjects40 beta100 old_decoder constant_lr no_rotation
       width64 input96 input96_long demo)
selected=("${@:-${order[@]}}")

small_dataset

for name in "${selected[@]}"; do
  [[ -v "runs[$name]" ]] || { echo "unknown run '$name' (known: ${order[*]})" >&2; exit 2; }
  # shellcheck disable=SC2086
  train_run "$work/$name" "$base" train.val_every=1 ${runs[$name]}
done

curves=()
for name in "${order[@]}"; do
  [ -f "$work/$name/metrics_epochs.csv" ] && curves+=("$name=$work/$name")
done
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
"$python" scripts/plot_learning_curves.py --png "$out/curves.png" --table "$out/table.md" \
  --title "Validation 3D-MPJPE, unseen subjects ($machine)" "${curves[@]}"
{
  echo
  echo "Written by \`scripts/learning_curves.sh\` on $(date -u +%Y-%m-%d), $machine, 2 threads."
  echo "Overrides of \`$base\` per run:"
  for name in "${order[@]}"; do echo "- $name: \`${runs[$name]:-none}\`"; done
} >> "$out/table.md"
echo "wrote $out/curves.png and $out/table.md"
