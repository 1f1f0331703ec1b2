#!/usr/bin/env bash
# Data-parallel training on one CPU: the demo's configuration (configs/train/demo.yaml, global
# batch 16) trained for one short stage-1 epoch by 1 process x 2 threads, 2 processes x 1 thread
# with synchronised BatchNorm, and 2 processes x 1 thread with local BatchNorm. Writes
# experiments/data_parallel/RESULTS.md: samples/s (the median of metrics_steps.csv's windows
# after the first), seconds per step, and the share of a step the gradient all-reduce was
# waited for (the part of it the backward pass did not hide), and what synchronising BatchNorm
# costs. Run it alone on the machine.
#
#   experiments/data_parallel/run.sh [steps]     (default 60)
set -euo pipefail
cd "$(dirname "$0")/../.."
steps="${1:-60}"
# shellcheck source=../../scripts/lib/tools.sh
source scripts/lib/tools.sh
out=experiments/data_parallel/work
small_dataset
rm -rf "$out"
mkdir -p "$out"
# LibTorch's transposed convolutions in the decoder and one loader thread, as when RESULTS.md
# was measured (the demo's sub-pixel ones and loading in the training thread make a step faster
# and would change the shares).
common=(train.stage2.enabled=false train.stage1.epochs=1 "train.max_batches=$steps"
        train.val_at_start=false "val.subjects=[]" val.train_samples=0 train.log_every=5
        model.decoder.upsampling=transposed data.workers=1)
"$mvpose" train --config configs/train/demo.yaml --out "$out/1x2" "${common[@]}" \
  train.threads=2 > "$out/1x2.log" 2>&1
"$mvpose" train --config configs/train/demo.yaml --out "$out/2x1_sync" --nproc 2 "${common[@]}" \
  train.threads=1 > "$out/2x1_sync.log" 2>&1
"$mvpose" train --config configs/train/demo.yaml --out "$out/2x1_local" --nproc 2 "${common[@]}" \
  train.threads=1 train.sync_bn=false > "$out/2x1_local.log" 2>&1

"$python" - "$out" "$steps" <<'PY' > experiments/data_parallel/RESULTS.md
import csv, json, os, platform, re, statistics, sys
out, steps = sys.argv[1], int(sys.argv[2])
cpu = next((l.split(':', 1)[1].strip() for l in open('/proc/cpuinfo') if l.startswith('model name')), platform.machine())
print('# Data-parallel training on one CPU\n')
print(f'Produced by `experiments/data_parallel/run.sh {steps}` on {os.cpu_count()} cores of {cpu}: '
      'the demo configuration (configs/train/demo.yaml: canonical fusion, ResNet-18 of width 32, '
      f'96 px, 4 views, global batch 16), {steps} steps of stage 1, no validation.\n')
print('| processes x threads | BatchNorm | samples/s | s/step | all-reduce waited, share of a step |')
print('|---|---|---|---|---|')
base = None
steps_time = {}
for name, label, bn in [('1x2', '1 x 2', 'local (one process)'), ('2x1_sync', '2 x 1', 'synchronised'),
                        ('2x1_local', '2 x 1', 'local')]:
    rows = list(csv.DictReader(open(f'{out}/{name}/metrics_steps.csv')))
    rate = statistics.median(float(r['samples_per_s']) for r in rows[1:])
    summary = json.load(open(f'{out}/{name}/summary.json'))
    per_step = summary['seconds'] / summary['steps']
    log = open(f'{out}/{name}/train.log').read() + open(f'{out}/{name}.log').read()
    waited = re.search(r'gradient all-reduce: \d+ bucket\(s\); ([0-9.]+) s', log)
    share = f'{100 * float(waited.group(1)) / summary["seconds"]:.1f}%' if waited else '-'
    base = base or rate
    steps_time[name] = per_step
    print(f'| {label} | {bn} | {rate:.1f} ({rate / base:.2f}x) | {per_step:.3f} | {share} |')
sync, local = steps_time['2x1_sync'], steps_time['2x1_local']
print(f'\nSynchronising BatchNorm (one all-reduce per layer forward and one backward, each waiting '
      f'for the slower process) takes {100 * (sync - local) / sync:.0f}% of a synchronised step '
      f'({sync:.3f} s against {local:.3f} s with local BatchNorm). Seconds per step include the '
      'start of the run (building the model, the rendezvous).')
PY
cat experiments/data_parallel/RESULTS.md
