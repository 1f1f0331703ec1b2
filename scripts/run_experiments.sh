#!/usr/bin/env bash
# Runs the experiments of experiments/README.md and writes experiments/RESULTS.md from their
# results (nothing in RESULTS.md is typed by hand).
#
#   scripts/run_experiments.sh [small|full] [experiment numbers, default: 1 2 3 4 5]
#
# small: ResNet-18 at 128 px on small synthetic sets, sized for a 2-core CPU.
# full:  the paper's settings (ResNet-152 at 256 px, 20 + 30 epochs, SGD 2.5e-2) on the default
#        synthetic presets, for a GPU.
# Finished runs (a run folder with summary.json) are kept and not trained again; an unfinished one
# is resumed from its last checkpoint. Remove experiments/work/<variant> to start over.
set -euo pipefail
cd "$(dirname "$0")/.."

variant="${1:-small}"
shift || true
selected=("${@:-1 2 3 4 5}")
selected=(${selected[*]})
want() { [[ " ${selected[*]} " == *" $1 "* ]]; }
mvpose=build/mvpose
python=/usr/bin/python3
work="experiments/work/$variant"
mkdir -p "$work"/{1,2,3,4,5}

case "$variant" in
  small)
    data_h36m=experiments/ablation_h36m/data.yaml
    data_tc=experiments/ablation_totalcapture/data.yaml
    size=()
    ;;
  full)
    data_h36m=configs/data/h36m.yaml
    data_tc=configs/data/totalcapture.yaml
    size=(model.backbone.depth=152 model.input_size=256 data.input_size=256 model.channels=300
          model.decoder.channels=256 data.batch_size=16 data.workers=8 train.threads=0
          train.device=cuda train.stage1.epochs=20 train.stage2.epochs=30
          train.stage1.optim.algorithm=sgd train.stage1.optim.lr=2.5e-2
          train.stage2.optim.algorithm=sgd train.stage2.optim.lr=2.5e-3)
    ;;
  *) echo "usage: $0 [small|full]" >&2; exit 2 ;;
esac

seconds_of() { "$python" -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["seconds"]))' "$1/summary.json"; }
last_checkpoint_of() { ls "$1"/checkpoints/step_*.ckpt | tail -1; }

# synth CONFIG OUT
synth() {
  [ -d "$2" ] || "$mvpose" synth --config "$1" --out "$2"
}

# train RUN CONFIG [overrides...]: trains (or resumes, or keeps) one run.
train() {
  local run="$1" config="$2"
  shift 2
  if [ -f "$run/summary.json" ]; then return; fi
  if [ -d "$run/checkpoints" ] && ls "$run"/checkpoints/step_*.ckpt > /dev/null 2>&1; then
    "$mvpose" train --resume "$run" --fall-back
  else
    rm -rf "$run"
    "$mvpose" train --config "$config" --out "$run" "$@" "${size[@]}"
  fi
}

# evaluate RUN NAME JSON [eval options...]
evaluate() {
  local run="$1" name="$2" json="$3"
  shift 3
  "$mvpose" eval --checkpoint "$(last_checkpoint_of "$run")" --name "$name" --json "$json" "$@" \
    > /dev/null
}

tables() {  # LAYOUT METRIC JSON...
  local layout="$1" metric="$2"
  shift 2
  "$python" scripts/results_tables.py --layout "$layout" --metric "$metric" "$@"
}

started=$(date +%s)
if want 1 || want 4; then synth "$data_h36m" "$work/data/h36m"; fi
if want 2 || want 3 || want 5; then synth "$data_tc" "$work/data/totalcapture"; fi
h36m=(data.root="$work/data/h36m")
tc=(data.root="$work/data/totalcapture")

# 1. Ablation on the h36m preset.
e1=experiments/ablation_h36m/train.yaml
if want 1 || want 4; then
train "$work/1/baseline" $e1 "${h36m[@]}" model.fusion=baseline
train "$work/1/fusion" $e1 "${h36m[@]}" model.fusion=fusion
train "$work/1/canonical_no_dlt" $e1 "${h36m[@]}" model.fusion=canonical train.stage2.enabled=false
train "$work/1/canonical" $e1 "${h36m[@]}" model.fusion=canonical
for m in baseline fusion canonical_no_dlt canonical; do
  evaluate "$work/1/$m" "$(echo $m | sed 's/_no_dlt/ (no DLT)/; s/canonical/canonical fusion/')" \
    "$work/1/$m.json"
done
fi

# 2 and 3. Ablation on the totalcapture preset, cameras 1,3,5,7; then cameras 2,4,6,8.
e2=experiments/ablation_totalcapture/train.yaml
if want 2 || want 3; then
for m in baseline fusion canonical; do
  train "$work/2/$m" $e2 "${tc[@]}" model.fusion=$m
  evaluate "$work/2/$m" "$m" "$work/2/$m.json"
  evaluate "$work/2/$m" "$m" "$work/3/$m.json" --cameras 2,4,6,8
done
fi

# 4. DLT-SII against SVD in training: the SII run is experiment 1's canonical fusion (the same
# config and seed), so only the SVD run is trained here.
if want 4; then
ln -sfn ../1/canonical "$work/4/sii"
train "$work/4/svd" experiments/dlt_training/train.yaml "${h36m[@]}" model.triangulation=svd
for m in sii svd; do evaluate "$work/4/$m" "DLT-${m^^}" "$work/4/$m.json"; done
fi

# 5. What makes canonical fusion generalise: FTL switches and camera variation in training,
# each evaluated on its training rig (2,4,6,8 unseen) of the totalcapture preset.
declare -A e5=(
  [paper]=""
  [flattened]="model.ftl.layout=flattened"
  [pinv_intrinsics]="model.ftl.transform=pseudo_inverse model.ftl.normalisation=intrinsics"
  [mean_views]="model.ftl.combine=mean"
  [no_rotation]="data.augment.rotation_deg=0"
  [rotation30]="data.augment.rotation_deg=30"
)
if want 5; then
for m in paper flattened pinv_intrinsics mean_views no_rotation rotation30; do
  # shellcheck disable=SC2086
  train "$work/5/$m" experiments/generalisation/train.yaml "${tc[@]}" ${e5[$m]}
  evaluate "$work/5/$m" "$m" "$work/5/$m.seen.json"
  evaluate "$work/5/$m" "$m" "$work/5/$m.unseen.json" --cameras 2,4,6,8
done
fi
finished=$(date +%s)

machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(free -g | awk '/Mem:/ {print $2}') GiB"
{
  echo "# Results"
  echo
  echo "Written by \`scripts/run_experiments.sh $variant\` on $(date -u +%Y-%m-%d) ($machine);"
  echo "the whole run took $(( (finished - started) / 60 )) minutes. Synthetic data from"
  echo "\`$data_h36m\` and \`$data_tc\`; training settings in each experiment's train.yaml"
  echo "(variant overrides: ${size[*]:-none}). Errors are means over the test frames; 3D in mm"
  echo "(world frame, no alignment), 2D in crop pixels. Each model is evaluated at its last epoch."
  echo "Experiments run: ${selected[*]} (of 1-5)."
  if want 1; then
  echo
  echo "## 1. Ablation, synthetic Human3.6M studio (paper Table 3)"
  echo
  for m in baseline fusion canonical_no_dlt canonical; do
    echo "- $m: $(seconds_of "$work/1/$m") s of training"
  done
  echo
  tables actions mpjpe "$work"/1/{baseline,fusion,canonical_no_dlt,canonical}.json
  echo
  echo "Root-relative:"
  echo
  tables actions mpjpe_root_relative "$work"/1/{baseline,fusion,canonical_no_dlt,canonical}.json
  fi
  if want 2; then
  echo
  echo "## 2. Ablation, synthetic TotalCapture studio, cameras 1,3,5,7 (paper Table 1)"
  echo
  tables split_actions mpjpe "$work"/2/{baseline,fusion,canonical}.json
  fi
  if want 3; then
  echo
  echo "## 3. The models of 2 on the unseen cameras 2,4,6,8 (paper Table 2)"
  echo
  tables split_actions mpjpe "$work"/3/{baseline,fusion,canonical}.json
  fi
  if want 4; then
  echo
  echo "## 4. DLT-SII against SVD in training"
  echo
  for m in sii svd; do
    echo "- $m: $(seconds_of "$work/4/$m") s of training, $("$python" -c 'import json,sys; s=json.load(open(sys.argv[1])); print(s["steps"], "steps,", s["skipped_steps"], "skipped (non-finite)")' "$work/4/$m/summary.json")"
  done
  echo
  tables actions mpjpe "$work"/4/{sii,svd}.json
  fi
  if want 5; then
  echo
  echo "## 5. What makes canonical fusion generalise (training rig 1,3,5,7 and unseen 2,4,6,8)"
  echo
  echo "Training rig:"
  echo
  tables splits mpjpe "$work"/5/{paper,flattened,pinv_intrinsics,mean_views,no_rotation,rotation30}.seen.json
  echo
  echo "Unseen cameras:"
  echo
  tables splits mpjpe "$work"/5/{paper,flattened,pinv_intrinsics,mean_views,no_rotation,rotation30}.unseen.json
  fi
} > "$work/RESULTS.md"
cp "$work/RESULTS.md" experiments/RESULTS.md
echo "wrote experiments/RESULTS.md"
