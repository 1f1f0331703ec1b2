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
mkdir -p "$work"/{1,2,3,4,5,difficulty}

case "$variant" in
  small)
    data_h36m=experiments/ablation_h36m/data.yaml
    data_tc=experiments/ablation_totalcapture/data.yaml
    data_random=experiments/generalisation/data_random_rigs.yaml
    random_full=()
    crop_px=128
    size=()
    ;;
  full)
    data_h36m=configs/data/h36m.yaml
    data_tc=configs/data/totalcapture.yaml
    data_random=configs/data/totalcapture.yaml
    crop_px=256
    # The totalcapture preset's frames cut into 4 trials, each filmed by a new random rig.
    random_full=(rig.preset=random rig.per_sequence=true rig.min_cameras=4 rig.max_cameras=4
                 data.trials=4 data.frames=150)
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

# synth CONFIG OUT [overrides...]
synth() {
  local config="$1" out="$2"
  shift 2
  [ -d "$out" ] || "$mvpose" synth --config "$config" --out "$out" "$@"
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

tables() {  # LAYOUT METRIC [--transpose] JSON...
  local layout="$1" metric="$2"
  shift 2
  "$mvpose" tables --layout "$layout" --metric "$metric" "$@"
}

# hidden_shares EVAL_JSON...: a markdown table of the share of test views that hide each joint,
# one column per file (from the per-joint counts of the seen and hidden 2D errors).
hidden_shares() {
  "$python" - "$@" <<'PY'
import json, sys
results = [json.load(open(path))["results"][0] for path in sys.argv[1:]]
def share(r, joint):
    m = r["metrics"]
    seen = m["mpjpe_2d_visible"]["per_joint"].get(joint, {}).get("count", 0)
    hidden = m["mpjpe_2d_hidden"]["per_joint"].get(joint, {}).get("count", 0)
    return f"{100.0 * hidden / (seen + hidden):.0f}%" if seen + hidden else "-"
joints = sorted({j for r in results for j in r["metrics"]["mpjpe_2d_visible"]["per_joint"]})
print("| | " + " | ".join(r["name"] for r in results) + " |")
print("|---|" + "---:|" * len(results))
for joint in joints:
    print(f"| {joint} | " + " | ".join(share(r, joint) for r in results) + " |")
PY
}

started=$(date +%s)
if want 1 || want 4; then synth "$data_h36m" "$work/data/h36m"; fi
if want 2 || want 3 || want 5; then synth "$data_tc" "$work/data/totalcapture"; fi
if want 5; then synth "$data_random" "$work/data/random_rigs" "${random_full[@]}"; fi
h36m=(data.root="$work/data/h36m")
tc=(data.root="$work/data/totalcapture")
random_rigs=(data.root="$work/data/random_rigs")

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
evaluate "$work/1/baseline" "Human3.6M studio" "$work/difficulty/1.json"
fi

# 2 and 3. Ablation on the totalcapture preset, cameras 1,3,5,7; then cameras 2,4,6,8.
e2=experiments/ablation_totalcapture/train.yaml
if want 2 || want 3; then
for m in baseline fusion canonical; do
  train "$work/2/$m" $e2 "${tc[@]}" model.fusion=$m
  evaluate "$work/2/$m" "$m" "$work/2/$m.json"
  evaluate "$work/2/$m" "$m" "$work/3/$m.json" --cameras 2,4,6,8
done
evaluate "$work/2/baseline" "TotalCapture studio (1,3,5,7)" "$work/difficulty/2.json"
fi

# 4. DLT-SII against SVD in training: the SII run is experiment 1's canonical fusion (the same
# config and seed), so only the SVD run is trained here.
if want 4; then
ln -sfn ../1/canonical "$work/4/sii"
train "$work/4/svd" experiments/dlt_training/train.yaml "${h36m[@]}" model.triangulation=svd
for m in sii svd; do evaluate "$work/4/$m" "DLT-${m^^}" "$work/4/$m.json"; done
fi

# 5. What makes canonical fusion generalise: FTL switches and camera variation in training,
# each evaluated on its training rig (2,4,6,8 unseen) of the totalcapture preset. The rig-randomised
# models are trained on a new random rig per sequence and have seen neither camera set.
declare -A e5=(
  [paper]=""
  [paper_seed1]="train.seed=1"
  [flattened]="model.ftl.layout=flattened"
  [pinv_intrinsics]="model.ftl.transform=pseudo_inverse model.ftl.normalisation=intrinsics"
  [mean_views]="model.ftl.combine=mean"
  [no_rotation]="data.augment.rotation_deg=0"
  [rotation30]="data.augment.rotation_deg=30"
)
e5_runs=(paper paper_seed1 flattened pinv_intrinsics mean_views no_rotation rotation30
         random_rigs random_rigs_fusion random_rigs_baseline)
if want 5; then
for m in paper paper_seed1 flattened pinv_intrinsics mean_views no_rotation rotation30; do
  # shellcheck disable=SC2086
  train "$work/5/$m" experiments/generalisation/train.yaml "${tc[@]}" ${e5[$m]}
  evaluate "$work/5/$m" "$m" "$work/5/$m.seen.json"
  evaluate "$work/5/$m" "$m" "$work/5/$m.unseen.json" --cameras 2,4,6,8
done
train "$work/5/random_rigs" experiments/generalisation/train_random_rigs.yaml "${random_rigs[@]}"
train "$work/5/random_rigs_fusion" experiments/generalisation/train_random_rigs.yaml \
  "${random_rigs[@]}" model.fusion=fusion
train "$work/5/random_rigs_baseline" experiments/generalisation/train_random_rigs.yaml \
  "${random_rigs[@]}" model.fusion=baseline
for m in random_rigs random_rigs_fusion random_rigs_baseline; do
  studio=(--config experiments/ablation_totalcapture/train.yaml "${tc[@]}")
  evaluate "$work/5/$m" "$m" "$work/5/$m.seen.json" "${studio[@]}"
  evaluate "$work/5/$m" "$m" "$work/5/$m.unseen.json" "${studio[@]}" --cameras 2,4,6,8
  evaluate "$work/5/$m" "$m" "$work/5/$m.own.json"
done
evaluate "$work/5/random_rigs_baseline" "random rigs" "$work/difficulty/5.json"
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
  echo "Rows paper to rotation30: canonical fusion of experiment 2 with one switch changed (paper:"
  echo "none; paper_seed1: the same with another seed, for the spread one seed gives). Rows"
  echo "random_rigs (canonical fusion), random_rigs_fusion and random_rigs_baseline: trained on a"
  echo "new random 4-camera rig per sequence (\`$data_random\`), so they have seen"
  echo "neither camera set of the studio."
  echo
  for m in "${e5_runs[@]}"; do
    echo "- $m: $(seconds_of "$work/5/$m") s of training"
  done
  echo
  echo "Studio cameras 1,3,5,7 (the training rig of all but the random_rigs rows):"
  echo
  tables splits mpjpe $(for m in "${e5_runs[@]}"; do echo "$work/5/$m.seen.json"; done)
  echo
  echo "Unseen studio cameras 2,4,6,8:"
  echo
  tables splits mpjpe $(for m in "${e5_runs[@]}"; do echo "$work/5/$m.unseen.json"; done)
  echo
  echo "The random_rigs models on their own test trial (trial 4, new random rigs):"
  echo
  tables splits mpjpe "$work"/5/{random_rigs,random_rigs_fusion,random_rigs_baseline}.own.json
  fi
  # How hard the synthetic images are: the baselines' 2D error on the joints each view sees and on
  # those hidden in it (by the body itself, an occluder, or the image border).
  difficulty=()
  want 1 && difficulty+=("$work/difficulty/1.json")
  want 2 && difficulty+=("$work/difficulty/2.json")
  want 5 && difficulty+=("$work/difficulty/5.json")
  if [ ${#difficulty[@]} -gt 0 ]; then
  echo
  echo "## Difficulty of the synthetic data: the baseline's 2D error on seen and hidden joints"
  echo
  echo "Baselines of experiments 1, 2 and 5 (random rigs, on their own test trial); 2D-MPJPE in"
  echo "crop pixels at ${crop_px} px, per view over the joints it sees and over those hidden in it"
  echo "(by the body, an occluder or the image border)."
  echo
  echo "Seen joints:"
  echo
  tables splits mpjpe_2d_visible "${difficulty[@]}"
  echo
  echo "Hidden joints:"
  echo
  tables splits mpjpe_2d_hidden "${difficulty[@]}"
  echo
  echo "Some joints are hidden far more often than others, so the means above mix how hard a joint"
  echo "is with how often it is hidden. The share of test views hiding each joint:"
  echo
  hidden_shares "${difficulty[@]}"
  echo
  echo "Each joint's 2D error over the views that see it and over those that hide it:"
  echo
  echo "Seen:"
  echo
  tables joints mpjpe_2d_visible --transpose "${difficulty[@]}"
  echo
  echo "Hidden:"
  echo
  tables joints mpjpe_2d_hidden --transpose "${difficulty[@]}"
  fi
} > "$work/RESULTS.md"
cp "$work/RESULTS.md" experiments/RESULTS.md
echo "wrote experiments/RESULTS.md"
