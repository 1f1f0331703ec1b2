#!/usr/bin/env bash
# `mvpose predict` on recordings: how well detection and tracking find the person, against the
# ground truth and against cropping with the dataset's own boxes, and how fast a recording is
# predicted end to end (decode, crop, network, DLT, write), with the share of each stage. Writes
# experiments/sequence_prediction/RESULTS.md. Run it alone on the machine.
#
#   experiments/sequence_prediction/run.sh [frames]     (default 100 frames per recording)
#
# Models: the demo model (configs/train/demo.yaml, trained here once, about 15 minutes on 2 cores)
# and a ResNet-50 canonical-fusion model at 256 px, whose speed is measured untrained (one
# training step: the speed does not depend on the weights). Recordings: synthetic ones of the
# demo's studio (the Human3.6M rig at 250x250) for unseen test subjects, every frame at 50
# frames/s, as one image folder per camera; and one at the rig's full 1000x1000 for ResNet-50.
set -euo pipefail
cd "$(dirname "$0")/../.."
frames="${1:-100}"
# shellcheck source=../../scripts/lib/tools.sh
source scripts/lib/tools.sh
work=experiments/sequence_prediction/work
threads=$(nproc)
mkdir -p "$work"

small_dataset
# demo_jitter and demo_jitter_small: the same training with crops jittered in scale and position
# (data.augment.scale/shift), so the model also sees people off-centre and at other scales, as
# the crops of a track that is slightly off show them.
declare -A model_overrides=(
  [demo]=""
  [demo_jitter_small]="data.augment.scale=0.1 data.augment.shift=0.05"
  [demo_jitter]="data.augment.scale=0.25 data.augment.shift=0.1"
)
models=(demo demo_jitter_small demo_jitter)
# LibTorch's transposed convolutions in the decoder (the default sub-pixel ones compute the same
# function with other rounding): RESULTS.md's models were trained and timed with them.
transposed=model.decoder.upsampling=transposed
for model in "${models[@]}"; do
  if [ ! -f "$work/$model.pt" ]; then
    rm -rf "$work/${model}_run"
    # shellcheck disable=SC2086
    "$mvpose" train --config configs/train/demo.yaml --out "$work/${model}_run" "$transposed" \
      ${model_overrides[$model]} > "$work/${model}_train.log" 2>&1
    "$mvpose" export --checkpoint "$(ls "$work/${model}_run"/checkpoints/step_*.ckpt | tail -1)" \
      --out "$work/$model.pt"
  fi
done
if [ ! -f "$work/r50.pt" ]; then
  rm -rf "$work/r50_run"
  "$mvpose" train --config configs/train/demo.yaml --out "$work/r50_run" "$transposed" \
    model.backbone.depth=50 model.backbone.width=64 data.input_size=256 data.batch_size=2 \
    train.stage1.epochs=1 \
    train.stage2.enabled=false train.max_batches=1 train.val_at_start=false "val.subjects=[]" \
    val.train_samples=0 > "$work/r50_train.log" 2>&1
  "$mvpose" export --checkpoint "$(ls "$work"/r50_run/checkpoints/step_*.ckpt | tail -1)" \
    --out "$work/r50.pt"
fi
recording() {  # name, image_scale, subjects
  [ -d "$work/$1" ] || "$mvpose" synth --config configs/data/small.yaml --out "$work/$1" \
    "data.train_subjects=[]" "data.test_subjects=$3" "data.actions=[walking, waving]" \
    "data.frames=$frames" data.test_frame_step=1 "rig.image_scale=$2" > "$work/$1.log" 2>&1
}
recording rec250 0.25 "[S9, S11]"
recording rec1000 1.0 "[S9]"

# The dataset's boxes of one sequence in the --boxes format.
boxes_csv() {  # root, subject, action, out
  "$python" - "$@" <<'PY'
import sys, numpy as np, yaml
root, subject, action, out = sys.argv[1:]
meta = yaml.safe_load(open(f"{root}/labels/meta.yaml"))
s = meta["subject_names"].index(subject); a = meta["action_names"].index(action)
rows = (np.load(f"{root}/labels/subject_idx.npy") == s) & (np.load(f"{root}/labels/action_idx.npy") == a)
frames = np.load(f"{root}/labels/frame_idx.npy")[rows]; boxes = np.load(f"{root}/labels/bboxes.npy")[rows]
with open(out, "w") as f:
    f.write("frame,camera,top,left,bottom,right\n")
    for frame, per_camera in zip(frames, boxes):
        for camera, (t, l, b, r) in zip(meta["camera_names"], per_camera):
            if b > t and r > l: f.write(f"{frame},{camera},{t},{l},{b},{r}\n")
PY
}

predict() {  # model, recording, subject, action, out, extra...
  local model=$1 root=$work/$2 subject=$3 action=$4 out=$5
  shift 5
  local cameras=() folders=()
  for dir in "$root/processed/$subject/$action/imageSequence"/*/; do
    cameras+=("$(basename "$dir")")
    folders+=("$dir")
  done
  "$mvpose" predict --model "$model" --rig "$root/labels/cameras/$subject.yaml" --threads "$threads" \
    --cameras "$(IFS=,; echo "${cameras[*]}")" --folders "${folders[@]}" --fps 50 \
    --out-dir "$out" "$@" > "$out.log" 2>&1
}

for model in "${models[@]}"; do
  for subject in S9 S11; do
    for action in Walking-1 Waving-1; do
      name=$subject-$action
      boxes_csv "$work/rec250" "$subject" "${action}" "$work/$name.boxes.csv"
      head -5 "$work/$name.boxes.csv" > "$work/$name.first-boxes.csv"
      predict "$work/$model.pt" rec250 "$subject" "$action" "$work/$model-track-$name"
      predict "$work/$model.pt" rec250 "$subject" "$action" "$work/$model-unchecked-$name" \
        --foreground-overlap 0
      predict "$work/$model.pt" rec250 "$subject" "$action" "$work/$model-unprior-$name" \
        --skeleton-length 0
      predict "$work/$model.pt" rec250 "$subject" "$action" "$work/$model-boxes-$name" \
        --boxes "$work/$name.boxes.csv"
      predict "$work/$model.pt" rec250 "$subject" "$action" "$work/$model-first-$name" \
        --boxes "$work/$name.first-boxes.csv"
    done
  done
done
predict "$work/demo.pt" rec250 S9 Walking-1 "$work/demo-speed" --overlay --bvh --trc
# The untrained ResNet-50 cannot track (it loses the track and detects every frame again), so it is
# timed on the dataset's boxes: one pass a frame, as a tracked frame takes.
boxes_csv "$work/rec1000" S9 Walking-1 "$work/rec1000-S9-Walking-1.boxes.csv"
predict "$work/r50.pt" rec1000 S9 Walking-1 "$work/r50-speed" --boxes "$work/rec1000-S9-Walking-1.boxes.csv"

"$python" - "$work" "$frames" "$threads" "${models[@]}" <<'PY' > experiments/sequence_prediction/RESULTS.md
import csv, json, os, platform, sys
import numpy as np, yaml
work, frames, threads, models = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
cpu = next((l.split(':', 1)[1].strip() for l in open('/proc/cpuinfo') if l.startswith('model name')), platform.machine())

def truth(root, subject, action):
    meta = yaml.safe_load(open(f"{root}/labels/meta.yaml"))
    s = meta["subject_names"].index(subject); a = meta["action_names"].index(action)
    rows = (np.load(f"{root}/labels/subject_idx.npy") == s) & (np.load(f"{root}/labels/action_idx.npy") == a)
    return dict(zip(np.load(f"{root}/labels/frame_idx.npy")[rows], np.load(f"{root}/labels/joints_3d.npy")[rows]))

def errors(out, gt):
    rows = list(csv.DictReader(open(f"{out}/joints_3d.csv")))
    names = [k[:-2] for k in rows[0] if k.endswith("_x")]
    per_frame, statuses = [], {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        if r["status"] == "skipped": continue
        p = np.array([[float(r[f"{n}_{a}"] or "nan") for a in "xyz"] for n in names])
        per_frame.append(np.linalg.norm(p - gt[int(r["frame"])], axis=1).mean())
    return np.array(per_frame), statuses

print("# Sequence prediction on recordings\n")
print(f"Produced by `experiments/sequence_prediction/run.sh {frames}` on {os.cpu_count()} cores of {cpu}, "
      f"`--threads {threads}`, alone on the machine. Recordings: synthetic, {frames} frames at 50 frames/s, "
      "4 cameras of the Human3.6M rig, unseen test subjects, one image folder (JPEG) per camera.\n")
print("## Finding the person: detection and tracking against the dataset's boxes\n")
print("Models trained by this script on the small preset: `demo` (configs/train/demo.yaml, 96 px), "
      "`demo_jitter_small` (the same with `data.augment.scale=0.1 data.augment.shift=0.05`: training crops "
      "scaled by 0.9-1.1 and moved by up to a twentieth of their side) and `demo_jitter` (`scale=0.25 "
      "shift=0.1`), each model's validation 3D-MPJPE "
      "on the unseen subjects, cropped with the dataset's boxes, in the heading. On the 250x250 recordings "
      "of S9 and S11: `detected`: no boxes given, the first frame detected (foreground against the median "
      "background, else the whole images) and every later one tracked (cropped around the previous frame's "
      "reprojected 3D joints), and detected again when the track is lost (the reprojection error, or crops "
      "that leave the foreground: `--foreground-overlap` 0.5; `no foreground check`: 0), with crops for a "
      "skeleton of 0.85-1.2 times a typical adult's (`--skeleton-length -1`; `no skeleton prior`: 0); `first box`: the dataset's boxes of the first frame only (`--boxes`), then "
      "tracked; `every box`: the dataset's boxes of every frame, what evaluation crops with. MPJPE in mm "
      "against the ground truth, mean over the frames (and its spread over them).\n")

def validation_mm(model):
    rows = list(csv.DictReader(open(f"{work}/{model}_run/metrics_epochs.csv")))
    return float(rows[-1]["val_mpjpe"])

for model in models:
    print(f"### {model} (validation {validation_mm(model):.1f} mm)\n")
    print("| sequence | detected, then tracked | no foreground check | no skeleton prior | first box, then tracked | every box | statuses when detected |")
    print("|---|---|---|---|---|---|---|")
    columns = {"track": [], "unchecked": [], "unprior": [], "first": [], "boxes": []}
    for subject in ["S9", "S11"]:
        for action in ["Walking-1", "Waving-1"]:
            gt = truth(f"{work}/rec250", subject, action)
            cells = []
            for mode in columns:
                e, st = errors(f"{work}/{model}-{mode}-{subject}-{action}", gt)
                columns[mode].append(e)
                cells.append(f"{e.mean():.1f} (sd {e.std():.1f})")
                if mode == "track": counts = ", ".join(f"{k} {v}" for k, v in sorted(st.items()))
            print(f"| {subject} {action} | " + " | ".join(cells) + f" | {counts} |")
    print("| all | " + " | ".join(f"{np.concatenate(v).mean():.1f}" for v in columns.values()) + " | |\n")

print("## Speed, end to end\n")
print("Frames per second once the model is loaded (the background's median over 25 frames, each frame's "
      "foreground, decode, crop, network, DLT, write; `sequence.json`'s `timing`), and the share of each "
      "stage.\n")
print("| model | images | frames | passes/frame | frames/s | background | foreground | decode | crop | network | dlt | write |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for label, out, images in [("demo (ResNet-18 width 32, 96 px), tracking, with overlays, BVH and TRC", "demo-speed", "4 x 250x250"),
                           ("ResNet-50, 256 px, the dataset's boxes", "r50-speed", "4 x 1000x1000")]:
    sequence = json.load(open(f"{work}/{out}/sequence.json"))
    timing = sequence["timing"]
    passes = np.mean([f["passes"] for f in sequence["frames"]])
    stages = {k: v for k, v in timing["stages"].items() if k != "load"}
    total = sum(stages.values())
    shares = " | ".join(f"{100 * stages.get(s, 0) / total:.0f}%" for s in ["background", "foreground", "decode", "crop", "network", "dlt", "write"])
    print(f"| {label} | {images} | {timing['frames']} | {passes:.2f} | {timing['frames_per_second']:.2f} | {shares} |")
PY
cat experiments/sequence_prediction/RESULTS.md
