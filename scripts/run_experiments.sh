#!/usr/bin/env bash
# Runs the experiments of experiments/README.md and writes experiments/RESULTS.md from their
# results (nothing in RESULTS.md is typed by hand).
#
#   scripts/run_experiments.sh [small|full] [experiment numbers, default: 1 2 3 4]
#
# Writes experiments/RESULTS.md, or experiments/generalisation/RESULTS.md for experiment 5 alone
# and experiments/seed_spread/RESULTS.md for experiment 6 alone.
#
# small: the demo's narrow ResNet-18 at 64 px on a synthetic TotalCapture studio of 80 training
#        subjects, sized for a 2-core CPU; every method with seeds 0-4 (SEEDS="0 1 2" for fewer,
#        though from three seeds a standard deviation is known only to about half of itself, from
#        five to about a third). Experiments 1-4 share one set of models. Experiment 5 (one seed
#        per variant) and experiment 6 (where fusion's seed spread comes from) are run only when
#        named.
# full:  the paper's settings (ResNet-152 at 256 px, 20 + 30 epochs, SGD 2.5e-2) on the default
#        synthetic presets, for a GPU; seed 0 unless SEEDS says otherwise.
#
# Canonical fusion is trained through its first stage (2D-MPJPE) once per seed; its second
# stages fork from that checkpoint: 3D-MPJPE through DLT-SII (the paper), the same through SVD
# (experiment 4), and one more epoch of 2D-MPJPE at the second stage's learning rate (the model
# without DLT fine-tuning, at the same number of steps). Finished runs (a run folder with
# summary.json) are kept and not trained again; an unfinished one is resumed from its last
# checkpoint. Remove experiments/work/<variant> to start over.
set -euo pipefail
cd "$(dirname "$0")/.."

variant="${1:-small}"
shift || true
selected=("${@:-1 2 3 4}")
selected=(${selected[*]})
want() { [[ " ${selected[*]} " == *" $1 "* ]]; }
# shellcheck source=lib/tools.sh
source scripts/lib/tools.sh
work="experiments/work/$variant"
mkdir -p "$work"

case "$variant" in
  small)
    seeds=(${SEEDS:-0 1 2 3 4})
    data_tc=experiments/ablation_totalcapture/data.yaml
    data_random=experiments/generalisation/data_random_rigs.yaml
    config_tc=experiments/ablation_totalcapture/train.yaml
    # Experiment 1 runs on the TotalCapture studio too: one set of models for Tables 1-3.
    data_1="$data_tc"; config_1="$config_tc"; dir_1="$work/ablation"; data_dir_1=totalcapture
    dir_2="$work/ablation"
    crop_px=64
    size=()
    random_full=()
    # Test on trial 2 of 9 seen subjects (S1-S3, T01-T06: 27 sequences of 20 frames) and of the
    # 18 unseen S4-S21 (54 sequences of 10 frames); the training-set error on trial 1 (the
    # training frames) of 12 of the 80 training subjects.
    test_subjects=(S1 S2 S3 T0{1..6} S{4..21})
    test_1=("val.subjects=[$(IFS=,; echo "${test_subjects[*]}")]")
    test_2=("${test_1[@]}")
    train_set_1=("val.subjects=[S1,S2,S3,T01,T02,T03,T04,T05,T06,T07,T08,T09]"
                 "val.actions=[Walking-1,Reaching-1,Waving-1]")
    train_set_2=("${train_set_1[@]}")
    train_set_words="trial 1 of 12 training subjects"
    data_overrides_1=(); data_overrides_2=()
    ;;
  full)
    seeds=(${SEEDS:-0})
    data_tc=configs/data/totalcapture.yaml
    data_random=configs/data/totalcapture.yaml
    config_tc=experiments/ablation_totalcapture/train.yaml
    data_1=configs/data/h36m.yaml; config_1=experiments/ablation_h36m/train.yaml
    dir_1="$work/1"; data_dir_1=h36m
    dir_2="$work/2"
    crop_px=256
    # The totalcapture preset's frames cut into 4 trials, each filmed by a new random rig.
    random_full=(rig.preset=random rig.per_sequence=true rig.min_cameras=4 rig.max_cameras=4
                 data.trials=4 data.frames=150)
    size=(model.backbone.depth=152 model.backbone.width=64 model.input_size=256
          data.input_size=256 model.channels=300 model.decoder.channels=256 data.batch_size=16
          data.workers=8 train.threads=0 train.device=cuda train.stage1.epochs=20
          train.stage2.epochs=30 train.stage1.optim.algorithm=sgd train.stage1.optim.lr=2.5e-2
          train.stage2.optim.algorithm=sgd train.stage2.optim.lr=2.5e-3)
    # The presets' subjects and actions in place of the small set's.
    data_overrides_1=("data.subjects=[S1,S5,S6,S7,S8]" "val.subjects=[S9,S11]")
    data_overrides_2=("data.subjects=[S1,S2,S3]"
                      "data.actions=[Walking-1,Reaching-1,Crouching-1,Waving-1]"
                      "val.subjects=[S4,S5]"
                      "val.actions=[Walking-2,Reaching-2,Crouching-2,Waving-2]")
    test_1=(); test_2=("val.subjects=[S1,S2,S3,S4,S5]")
    # The training-set error: every 20th frame of the training subjects (and actions).
    train_set_1=("val.subjects=[S1,S5,S6,S7,S8]" "val.stride=20")
    train_set_2=("val.subjects=[S1,S2,S3]" "val.actions=[Walking-1,Reaching-1,Crouching-1,Waving-1]"
                 "val.stride=20")
    train_set_words="every 20th frame of the training subjects"
    ;;
  *) echo "usage: $0 [small|full] [experiments]" >&2; exit 2 ;;
esac

# shellcheck source=lib/runs.sh
source scripts/lib/runs.sh

# synth CONFIG OUT [overrides...]
synth() {
  local config="$1" out="$2"
  shift 2
  [ -d "$out" ] || "$mvpose" synth --config "$config" --out "$out" "$@"
}

# train RUN CONFIG [overrides...]: one run of the variant's size (lib/runs.sh).
train() { train_run "$1" "$2" "${size[@]}" "${@:3}"; }

# evaluate RUN JSON [eval options and overrides...]: the run's last checkpoint. --cameras takes
# every word after it, so it comes last. A JSON written after that checkpoint is kept; one older
# than it (the run was trained further since) is written again.
evaluate() {
  local run="$1"
  shift
  evaluate_checkpoint "$(last_checkpoint_of "$run")" "$@"
}
# evaluate_checkpoint CHECKPOINT JSON [eval options and overrides...]: the same for one checkpoint.
evaluate_checkpoint() {
  local checkpoint="$1" json="$2"
  shift 2
  [ -f "$json" ] && [ "$json" -nt "$checkpoint" ] && return
  "$mvpose" eval --checkpoint "$checkpoint" --json "$json" "$@" > /dev/null
}
# first_stage_checkpoint RUN: the checkpoint of the run's last step in its first stage (the last
# stage1 row of metrics_epochs.csv); nothing when the run did not keep it.
first_stage_checkpoint() {
  local step checkpoint
  step=$(awk -F, 'NR == 1 {for (i = 1; i <= NF; ++i) column[$i] = i; next}
                  $column["stage"] == "stage1" {step = $column["step"]} END {print step}' \
    "$1/metrics_epochs.csv")
  checkpoint="$(printf '%s/checkpoints/step_%012d.ckpt' "$1" "$step")"
  if [ -f "$checkpoint" ]; then echo "$checkpoint"; fi
}
# The run holding each method's first stage: canonical fusion's is the run it forks from.
first_stage_run_of() { if [ "$1" = canonical ]; then echo canonical_stage1; else echo "$1"; fi; }

# ablation DIR CONFIG DATA_ROOT [overrides...]: baseline, fusion and canonical fusion for every
# seed, and canonical fusion's second-stage variants, in DIR/<method>/seed<N>.
methods=(baseline fusion canonical_no_dlt canonical)
ablation() {
  local dir="$1" config="$2" root="$3"
  shift 3
  for seed in "${seeds[@]}"; do
    for m in baseline fusion; do
      train "$dir/$m/seed$seed" "$config" data.root="$root" "$@" model.fusion=$m train.seed=$seed
    done
    train "$dir/canonical_stage1/seed$seed" "$config" data.root="$root" "$@" \
      model.fusion=canonical train.seed=$seed train.stage2.enabled=false
    fork_run "$dir/canonical/seed$seed" "$dir/canonical_stage1/seed$seed" train.stage2.enabled=true
    fork_run "$dir/canonical_no_dlt/seed$seed" "$dir/canonical_stage1/seed$seed" \
      train.stage2.enabled=true train.stage2.loss=mpjpe2d
  done
}

# evaluate_all DIR TRAIN_SET TEST_OVERRIDES...: every method and seed on the training cameras,
# and its training-set error (TRAIN_SET: the name of the array of overrides that select it).
evaluate_all() {
  local dir="$1"
  local -n training_set="$2"
  shift 2
  for seed in "${seeds[@]}"; do
    for m in "${methods[@]}"; do
      evaluate "$dir/$m/seed$seed" "$dir/$m/seed$seed.json" --name "$m" "$@"
      evaluate "$dir/$m/seed$seed" "$dir/$m/seed$seed.train.json" --name "$m" "${training_set[@]}"
    done
  done
}

# groups DIR SUFFIX METHOD...: "method=DIR/method/seed0SUFFIX,..." for seed_summary.py.
groups() {
  local dir="$1" suffix="$2"
  shift 2
  for m in "$@"; do
    local files=()
    for seed in "${seeds[@]}"; do files+=("$dir/$m/seed$seed$suffix"); done
    (IFS=,; echo "$m=${files[*]}")
  done
}

summary() {  # DIR SUFFIX LAYOUTS METHOD... (LAYOUTS: "actions splits", ...)
  local dir="$1" suffix="$2" layouts=()
  for l in $3; do layouts+=(--layout "$l"); done
  shift 3
  local train_args=()
  if [ "$suffix" = .json ]; then
    for g in $(groups "$dir" .train.json "$@"); do train_args+=(--train "$g"); done
  fi
  # canonical, canonical_no_dlt and canonical_svd fork from one first stage per seed.
  "$python" scripts/seed_summary.py "${layouts[@]}" "${train_args[@]}" \
    --paired canonical,canonical_no_dlt,canonical_svd $(groups "$dir" "$suffix" "$@")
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
# Experiments 5 and 6 alone write their own files; any other selection writes
# experiments/RESULTS.md (their sections included when they are selected too).
if [ "${selected[*]}" = "5" ]; then
  results=experiments/generalisation/RESULTS.md results_name=RESULTS_5.md
elif [ "${selected[*]}" = "6" ]; then
  mkdir -p experiments/seed_spread
  results=experiments/seed_spread/RESULTS.md results_name=RESULTS_6.md
else
  results=experiments/RESULTS.md results_name=RESULTS.md
fi
# Every invocation's time, finished or not, so the set's whole time survives re-invocations that
# keep its runs.
invocations="$work/invocations.tsv"
# Columns: start time, experiments, seconds, outcome, commit (with "+changes" when the work tree
# differed from it); rows written before the commit was recorded have four.
commit="$(commit_stamp)"
log_invocation() {
  printf '%s\t%s\t%s\t%s\t%s\n' "$(date -u +%Y-%m-%dT%H:%MZ)" "${selected[*]}" \
    "$(( $(date +%s) - started ))" "$1" "$commit" >> "$invocations"
}
trap 'status=$?; [ "$status" = 0 ] || log_invocation "stopped (exit $status)"' EXIT
if want 1 || want 4; then synth "$data_1" "$work/data/$data_dir_1"; fi
if want 2 || want 3 || want 5 || want 6; then synth "$data_tc" "$work/data/totalcapture"; fi
if want 5; then synth "$data_random" "$work/data/random_rigs" "${random_full[@]}"; fi

# 1 (and 4): the ablation on experiment 1's studio; 2 and 3: on the TotalCapture studio (the
# same models in the small set).
if want 1 || want 4; then
  ablation "$dir_1" "$config_1" "$work/data/$data_dir_1" "${data_overrides_1[@]}"
  evaluate_all "$dir_1" train_set_1 "${test_1[@]}"
fi
if want 2 || want 3; then
  ablation "$dir_2" "$config_tc" "$work/data/totalcapture" "${data_overrides_2[@]}"
  evaluate_all "$dir_2" train_set_2 "${test_2[@]}"
  for seed in "${seeds[@]}"; do
    for m in "${methods[@]}"; do
      evaluate "$dir_2/$m/seed$seed" "$dir_2/$m/seed$seed.unseen_cameras.json" --name "$m" \
        "${test_2[@]}" --cameras 2,4,6,8
    done
    # Each model at the end of its first stage too, where its seed spread may already be.
    for m in baseline fusion canonical; do
      run="$dir_2/$(first_stage_run_of $m)/seed$seed"
      checkpoint="$(first_stage_checkpoint "$run")"
      [ -n "$checkpoint" ] || continue
      evaluate_checkpoint "$checkpoint" "$run.first_stage.json" --name "$m" "${test_2[@]}"
      evaluate_checkpoint "$checkpoint" "$run.first_stage.unseen_cameras.json" --name "$m" \
        "${test_2[@]}" --cameras 2,4,6,8
    done
  done
fi
# 4. DLT-SVD in the second stage, forked from the same first stage as canonical fusion (DLT-SII).
if want 4; then
  for seed in "${seeds[@]}"; do
    fork_run "$dir_1/canonical_svd/seed$seed" "$dir_1/canonical_stage1/seed$seed" \
      train.stage2.enabled=true model.triangulation=svd
    evaluate "$dir_1/canonical_svd/seed$seed" "$dir_1/canonical_svd/seed$seed.json" \
      --name canonical_svd "${test_1[@]}"
    evaluate "$dir_1/canonical_svd/seed$seed" "$dir_1/canonical_svd/seed$seed.train.json" \
      --name canonical_svd "${train_set_1[@]}"
  done
fi

# 5. What makes canonical fusion generalise: FTL switches and camera variation in training, one
# seed each, evaluated on the training cameras 1,3,5,7 and the unseen 2,4,6,8. The
# rig-randomised models are trained on a new random rig per sequence and have seen neither set.
declare -A e5=(
  [paper]=""
  [flattened]="model.ftl.layout=flattened"
  [pinv_intrinsics]="model.ftl.transform=pseudo_inverse model.ftl.normalisation=intrinsics"
  [mean_views]="model.ftl.combine=mean"
  [no_rotation]="data.augment.rotation_deg=0"
  [rotation30]="data.augment.rotation_deg=30"
)
e5_runs=(paper flattened pinv_intrinsics mean_views no_rotation rotation30
         random_rigs random_rigs_fusion random_rigs_baseline)
if want 5; then
  mkdir -p "$work/5"
  for m in paper flattened pinv_intrinsics mean_views no_rotation rotation30; do
    # shellcheck disable=SC2086
    train "$work/5/$m" experiments/generalisation/train.yaml data.root="$work/data/totalcapture" \
      "${data_overrides_2[@]}" ${e5[$m]}
    evaluate "$work/5/$m" "$work/5/$m.seen.json" --name "$m" "${test_2[@]}"
    evaluate "$work/5/$m" "$work/5/$m.unseen.json" --name "$m" "${test_2[@]}" --cameras 2,4,6,8
  done
  for m in random_rigs random_rigs_fusion random_rigs_baseline; do
    fusion=canonical
    [ "$m" = random_rigs_fusion ] && fusion=fusion
    [ "$m" = random_rigs_baseline ] && fusion=baseline
    train "$work/5/$m" experiments/generalisation/train_random_rigs.yaml \
      data.root="$work/data/random_rigs" "${data_overrides_2[@]}" model.fusion=$fusion
    studio=(--config "$config_tc" data.root="$work/data/totalcapture" "${test_2[@]}")
    evaluate "$work/5/$m" "$work/5/$m.seen.json" --name "$m" "${studio[@]}"
    evaluate "$work/5/$m" "$work/5/$m.unseen.json" --name "$m" "${studio[@]}" --cameras 2,4,6,8
    evaluate "$work/5/$m" "$work/5/$m.own.json" --name "$m"
  done
fi
# 6. Where fusion's seed spread (experiments 1-3) comes from: fusion trained with the seed of its
# initialisation varied and that of its sample order and augmentation at 0 (init/seedN:
# train.init_seed=N), and the other way round (data/seedN: train.seed=N, train.init_seed=0). The
# run with both at 0 is the first of each group, trained once.
if want 6; then
  mkdir -p "$work/6/init" "$work/6/data"
  for seed in "${seeds[@]}"; do
    for source in init data; do
      [ "$source" = data ] && [ "$seed" = 0 ] && continue
      run="$work/6/$source/seed$seed"
      if [ "$source" = init ]; then seeds_of_run=(train.seed=0 train.init_seed=$seed)
      else seeds_of_run=(train.seed=$seed train.init_seed=0); fi
      # 3 epochs of 2D-MPJPE, as experiments 1-3 had until ab773fc gave them 4: the models
      # seed_spread/RESULTS.md is of.
      train "$run" "$config_tc" data.root="$work/data/totalcapture" "${data_overrides_2[@]}" \
        model.fusion=fusion train.stage1.epochs=3 "${seeds_of_run[@]}"
      evaluate "$run" "$run.json" --name "fusion, $source varied" "${test_2[@]}"
      evaluate "$run" "$run.unseen_cameras.json" --name "fusion, $source varied" "${test_2[@]}" \
        --cameras 2,4,6,8
      # The same models with BatchNorm's running statistics averaged over a whole epoch of
      # training batches (300) in place of the exponential average training leaves.
      evaluate "$run" "$run.bn.json" --name "fusion ($source varied; BatchNorm re-estimated)" \
        --bn-batches 300 "${test_2[@]}"
      evaluate "$run" "$run.bn.unseen_cameras.json" \
        --name "fusion ($source varied; BatchNorm re-estimated)" --bn-batches 300 "${test_2[@]}" \
        --cameras 2,4,6,8
    done
  done
fi
finished=$(date +%s)
log_invocation finished
# The invocations of this selection: those that ran one of its experiments (the small set's
# 1-4 and experiment 6 share a work folder and its invocations.tsv, not their runs).
own_invocations() {
  awk -F'\t' -v selected="${selected[*]}" '
    BEGIN {n = split(selected, wanted, " "); for (i = 1; i <= n; ++i) is_wanted[wanted[i]]}
    {m = split($2, ran, " "); for (i = 1; i <= m; ++i) if (ran[i] in is_wanted) {print; next}}' \
    "$invocations"
}
total_minutes=$(own_invocations | awk -F'\t' '{s += $3} END {printf "%.0f", s / 60}')

seconds_of() { "$python" -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["seconds"]))' "$1/summary.json"; }
# The seconds of a run's second stage: its last metrics_epochs.csv row against the first stage's.
stage2_seconds_of() {
  "$python" - "$1/metrics_epochs.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
first = [float(r["seconds"]) for r in rows if r["stage"] == "stage1"]
print(round(float(rows[-1]["seconds"]) - max(first)))
PY
}
mean_seconds() {  # RUN... -> "mean ± std"
  "$python" - "$@" <<'PY'
import json, statistics, sys
s = [json.load(open(p + "/summary.json"))["seconds"] for p in sys.argv[1:]]
print(f"{statistics.mean(s):.0f} ± {statistics.stdev(s):.0f}" if len(s) > 1 else f"{s[0]:.0f}")
PY
}
runs_of() { local dir="$1" m="$2"; for seed in "${seeds[@]}"; do echo "$dir/$m/seed$seed"; done; }

# first_stage_summary SUFFIX ("" or .unseen_cameras): each method at the end of its first stage
# beside the same runs at their end, compared seed by seed; methods whose first-stage checkpoints
# were not all kept are left out.
first_stage_summary() {
  local suffix="$1" groups=() pairs=()
  for m in baseline fusion canonical; do
    local first=() last=() kept=1
    for seed in "${seeds[@]}"; do
      first+=("$dir_2/$(first_stage_run_of $m)/seed$seed.first_stage$suffix.json")
      last+=("$dir_2/$m/seed$seed$suffix.json")
      [ -f "${first[-1]}" ] || kept=0
    done
    [ "$kept" = 1 ] || continue
    groups+=("$m (first stage)=$(IFS=,; echo "${first[*]}")" "$m=$(IFS=,; echo "${last[*]}")")
    pairs+=(--paired "$m (first stage),$m")
  done
  if [ ${#groups[@]} = 0 ]; then
    echo "(no run kept its first stage's last checkpoint)"
    return
  fi
  "$python" scripts/seed_summary.py --layout none --only-paired "${pairs[@]}" "${groups[@]}"
}

# training_rig_section DIR TITLE: each method's training time and its table on the training
# cameras.
training_rig_section() {
  local dir="$1"
  echo
  echo "## $2"
  echo
  for m in baseline fusion; do
    echo "- $m: $(mean_seconds $(runs_of "$dir" $m)) s of training per seed"
  done
  echo "- canonical fusion: $(mean_seconds $(runs_of "$dir" canonical)) s per seed (its first stage $(mean_seconds $(runs_of "$dir" canonical_stage1)) s)"
  echo
  summary "$dir" .json "splits actions" "${methods[@]}"
}

machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(free -g | awk '/Mem:/ {print $2}') GiB"
{
  echo "# Results"
  echo
  echo "Written by \`scripts/run_experiments.sh $variant ${selected[*]}\` on $(date -u +%Y-%m-%d)"
  echo "($machine). Its invocations took $total_minutes minutes in all, this one"
  echo "$(( (finished - started) / 60 )) (runs finished by an earlier one are kept, not trained again;"
  echo "\`$invocations\` lists each; each run's own time is below). Commits of the invocations, with"
  echo "their experiments: $(own_invocations | awk -F'\t' '{c = (NF >= 5 ? $5 : "not recorded"); k = c " (" $2 ")"; if (!(k in seen)) {seen[k]; printf "%s%s", (n++ ? ", " : ""), k}}')."
  if [ "${selected[*]}" = "6" ]; then
  echo "Seeds ${seeds[*]}, each varied in one of fusion's two seeds while the other stays at 0."
  echo "Synthetic data from \`$data_tc\`; training settings in \`$config_tc\` (variant overrides:"
  echo "${size[*]:-none}), with model.fusion=fusion and train.stage1.epochs=3: the models of"
  echo "experiments 1-3 until ab773fc, which gave them 4 epochs of 2D-MPJPE. 3D-MPJPE in mm"
  echo "(world frame, no alignment), each model evaluated at its last step; the rows as in"
  echo "experiments/RESULTS.md."
  elif [ "${selected[*]}" = "5" ]; then
  echo "Synthetic data from \`$data_tc\` and \`$data_random\`; training settings in"
  echo "\`experiments/generalisation/\` (variant overrides: ${size[*]:-none}). 3D-MPJPE in mm"
  echo "(world frame, no alignment) per split of the test subjects; each model is evaluated at its"
  echo "last step. Experiments 1-4, with three seeds per method, are in experiments/RESULTS.md."
  else
  echo "Seeds ${seeds[*]} (train.seed: weights, sample order, augmentation; the data is one draw)."
  echo "Synthetic data from \`$data_tc\`; training settings in \`$config_tc\` (variant overrides:"
  echo "${size[*]:-none}). 3D errors in mm (world frame, no alignment), 2D in ${crop_px} px crops;"
  echo "each model is evaluated at its last step. A row gives the mean over seeds ± their"
  echo "standard deviation, the spread as a share of the mean, and a 95% bootstrap interval for"
  echo "the mean that resamples the test sequences (subject x action); the training-set error is"
  echo "measured on $train_set_words. Canonical fusion without DLT fine-tuning"
  echo "takes the same steps as with it: its second stage is one more epoch of 2D-MPJPE."
  fi
  echo "Experiments run: ${selected[*]}."
  # The small set trains experiments 1 and 2 as one set of models (dir_1 = dir_2); the full
  # set trains them on Human3.6M and TotalCapture apart.
  if [ "$dir_1" = "$dir_2" ]; then
    if want 1 || want 2; then
      training_rig_section "$dir_1" "1-2. Baseline, fusion and canonical fusion on the training cameras 1,3,5,7 (paper Tables 1 and 3)"
    fi
  else
    if want 1; then
      training_rig_section "$dir_1" "1. Baseline, fusion and canonical fusion on Human3.6M (paper Table 1)"
    fi
    if want 2; then
      training_rig_section "$dir_2" "2. Baseline, fusion and canonical fusion on TotalCapture's training cameras 1,3,5,7 (paper Table 3)"
    fi
  fi
  if want 3; then
  echo
  echo "## 3. The same models on the unseen cameras 2,4,6,8 (paper Table 2)"
  echo
  summary "$dir_2" .unseen_cameras.json splits "${methods[@]}"
  fi
  if want 2 && want 3; then
  echo
  echo "## Where the seed spread arises: the models at the end of their first stage"
  echo
  echo "The same runs evaluated at their last step of 2D-MPJPE (canonical fusion's: the first stage"
  echo "its second stages fork from) and at their end, each pair compared seed by seed."
  echo
  echo "On the training cameras 1,3,5,7:"
  echo
  first_stage_summary ""
  echo
  echo "On the unseen cameras 2,4,6,8:"
  echo
  first_stage_summary .unseen_cameras
  fi
  if want 4; then
  echo
  echo "## 4. DLT-SII against SVD in training"
  echo
  echo "Both second stages start from the same first-stage checkpoint per seed."
  echo
  for seed in "${seeds[@]}"; do
    for m in canonical canonical_svd; do
      run="$dir_1/$m/seed$seed"
      echo "- $m seed $seed: second stage $(stage2_seconds_of "$run") s, $("$python" -c 'import json,sys; s=json.load(open(sys.argv[1])); print(s["steps"], "steps in all,", s["skipped_steps"], "skipped (non-finite)")' "$run/summary.json")"
    done
  done
  echo
  summary "$dir_1" .json splits canonical canonical_svd
  fi
  if want 5; then
  echo
  echo "## 5. What makes canonical fusion generalise (one seed per row)"
  echo
  echo "Rows paper to rotation30: canonical fusion of the ablation (seed 0) with one switch"
  echo "changed. Rows random_rigs (canonical fusion), random_rigs_fusion and random_rigs_baseline:"
  echo "trained on a new random 4-camera rig per sequence (\`$data_random\`), so they have seen"
  echo "neither camera set of the studio. One seed: compare with the seed spread of 1-3"
  echo "(experiments/RESULTS.md)."
  echo
  for m in "${e5_runs[@]}"; do
    echo "- $m: $(seconds_of "$work/5/$m") s of training"
  done
  echo
  echo "Studio cameras 1,3,5,7:"
  echo
  "$mvpose" tables --layout splits --metric mpjpe $(for m in "${e5_runs[@]}"; do echo "$work/5/$m.seen.json"; done)
  echo
  echo "Unseen studio cameras 2,4,6,8:"
  echo
  "$mvpose" tables --layout splits --metric mpjpe $(for m in "${e5_runs[@]}"; do echo "$work/5/$m.unseen.json"; done)
  fi
  if want 6; then
  echo
  echo "## 6. Where fusion's seed spread comes from: its initialisation or its data order"
  echo
  echo "\"fusion, init varied\": train.init_seed (the weights' initialisation) = each seed, train.seed"
  echo "(sample order, augmentation) = 0; \"fusion, data varied\": train.seed = each seed,"
  echo "train.init_seed = 0. The run with both at 0 is in both rows: the rows are not independent,"
  echo "so their difference is not tested; compare their spreads."
  echo
  # runs_6 SOURCE SUFFIX: the evaluations of fusion with SOURCE varied, seeds in order.
  runs_6() {
    local files=() seed
    for seed in "${seeds[@]}"; do
      if [ "$1" = data ] && [ "$seed" = 0 ]; then files+=("$work/6/init/seed0$2.json")
      else files+=("$work/6/$1/seed$seed$2.json"); fi
    done
    (IFS=,; echo "${files[*]}")
  }
  # by_cameras COMMAND: COMMAND SUFFIX under a heading, for the training cameras' evaluations
  # (no suffix) and the unseen cameras' (.unseen_cameras).
  by_cameras() {
    local suffix
    for suffix in "" .unseen_cameras; do
      if [ -z "$suffix" ]; then echo "On the training cameras 1,3,5,7:"; else
        echo "On the unseen cameras 2,4,6,8:"; fi
      echo
      "$@" "$suffix"
      echo
    done
  }
  spread_6() {
    "$python" scripts/seed_summary.py --layout none --only-paired \
      "fusion, init varied=$(runs_6 init "$1")" "fusion, data varied=$(runs_6 data "$1")"
  }
  spread_6_batchnorm() {
    "$python" scripts/seed_summary.py --layout none --only-paired \
      --paired "fusion (init varied),fusion (init varied; BatchNorm re-estimated)" \
      --paired "fusion (data varied),fusion (data varied; BatchNorm re-estimated)" \
      "fusion (init varied)=$(runs_6 init "$1")" \
      "fusion (init varied; BatchNorm re-estimated)=$(runs_6 init ".bn$1")" \
      "fusion (data varied)=$(runs_6 data "$1")" \
      "fusion (data varied; BatchNorm re-estimated)=$(runs_6 data ".bn$1")"
  }
  by_cameras spread_6
  echo "### The same models with BatchNorm's statistics re-estimated"
  echo
  echo "Each model evaluated again after \`mvpose eval --bn-batches 300\` replaced its BatchNorm layers'"
  echo "running statistics (the exponential average, momentum 0.1, that training leaves: in effect"
  echo "the last ten or so batches) by their plain average over one epoch's 300 training batches,"
  echo "the weights unchanged. Were the spread the noise of those statistics, it would shrink here."
  echo
  by_cameras spread_6_batchnorm
  fi
  if want 1 || want 2; then
  # How hard the synthetic images are: the baseline's 2D error on the joints each view sees and
  # on those hidden in it (by the body itself, an occluder, or the image border).
  # The full set's experiment 2 alone has only TotalCapture's models.
  if want 1; then difficulty="$dir_1/baseline/seed${seeds[0]}.json"; else
    difficulty="$dir_2/baseline/seed${seeds[0]}.json"; fi
  echo
  echo "## Difficulty of the synthetic data: the baseline's 2D error on seen and hidden joints"
  echo
  echo "The baseline of seed ${seeds[0]}, 2D-MPJPE in ${crop_px} px crops, per view over the joints it"
  echo "sees and over those hidden in it (by the body, an occluder or the image border):"
  echo
  echo "Joints a view sees, per split of subjects:"
  echo
  "$mvpose" tables --layout splits --metric mpjpe_2d_visible "$difficulty"
  echo
  echo "Joints hidden in a view:"
  echo
  "$mvpose" tables --layout splits --metric mpjpe_2d_hidden "$difficulty"
  echo
  echo "The share of test views hiding each joint:"
  echo
  hidden_shares "$difficulty"
  fi
} > "$work/$results_name"
cp "$work/$results_name" "$results"
echo "wrote $results"
