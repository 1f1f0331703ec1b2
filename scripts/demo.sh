#!/usr/bin/env bash
# The end-to-end demo: generate the small synthetic dataset, train canonical fusion (2D stage,
# then 3D through DLT-SII), evaluate it on the unseen subject, export it, predict one multi-view
# frame from the export, and draw predictions. About 12 minutes on a 2-core CPU.
#
#   scripts/demo.sh [out_dir]        (default: demo/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-demo}"
# shellcheck source=lib/tools.sh
source scripts/lib/tools.sh
started=$(date +%s)

small_dataset
rm -rf "$out/run"
mkdir -p "$out"
"$mvpose" train --config configs/train/demo.yaml --out "$out/run"
last=$(ls "$out"/run/checkpoints/step_*.ckpt | tail -1)
"$mvpose" eval --checkpoint "$last" --json "$out/eval.json" --markdown "$out/eval.md"
"$mvpose" export --checkpoint "$last" --out "$out/model.pt"
"$mvpose" viz predictions --checkpoint "$out/model.pt" --samples 4 --out "$out/predictions.png"
"$mvpose" viz novel-views --checkpoint "$out/model.pt" --out "$out/novel_views.png"

# One test frame of S9 from its own files, as a user would call predict on a rig.
sequence=data/small/processed/S9/Walking-1/imageSequence
cameras=($(ls "$sequence"))
frame=$(ls "$sequence/${cameras[0]}" | head -1)
images=()
for camera in "${cameras[@]}"; do images+=("$sequence/$camera/$frame"); done
"$mvpose" predict --model "$out/model.pt" --rig data/small/labels/cameras/S9.yaml \
  --cameras "$(IFS=,; echo "${cameras[*]}")" --images "${images[@]}" --out "$out/prediction.json" --png "$out/prediction.png"

"$python" - "$out/run/metrics_epochs.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
untrained = float(rows[0]["val_mpjpe"])
trained = [float(r["val_mpjpe"]) for r in rows if r["val_mpjpe"] not in ("", "nan")][-1]
print(f"validation 3D-MPJPE (unseen subjects): untrained {untrained:.1f} mm -> trained {trained:.1f} mm")
PY
echo "demo finished in $(( ($(date +%s) - started) / 60 )) min; outputs in $out/"
