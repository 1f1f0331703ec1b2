#!/usr/bin/env bash
# The long run of experiments/long_run/: canonical fusion at the demo's settings for about 2 hours
# of a 2-core machine, validated on the unseen subjects after every epoch. Writes
# experiments/long_run/curve.png and table.md from the run's metrics_epochs.csv (nothing in them
# is typed by hand).
#
#   scripts/long_run.sh [run_folder]     (default: experiments/work/long_run/canonical)
#
# Resumable: an interrupted run continues from its last checkpoint when the script is started
# again; a finished one (summary.json) is kept and only its figure and table are written again.
# Run nothing else on the machine meanwhile: the x axis is wall-clock time.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=lib/tools.sh
source scripts/lib/tools.sh
# shellcheck source=lib/runs.sh
source scripts/lib/runs.sh
run="${1:-experiments/work/long_run/canonical}"
config=experiments/long_run/train.yaml
out=experiments/long_run
mkdir -p "$(dirname "$run")" "$out"
# The commit the figure and table are written at, read before they are: writing them changes the
# work tree.
commit="$(commit_stamp)"

small_dataset
train_run "$run" "$config"

machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
# The training time the run took (its last validation's `seconds`), for the figure's title.
took="$("$python" -c 'import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
minutes = round(float(rows[-1]["seconds"]) / 60)
print(f"{minutes // 60} h {minutes % 60:02d} min")' "$run/metrics_epochs.csv")"
"$python" scripts/plot_learning_curves.py --png "$out/curve.png" --table "$out/table.md" \
  --training --rows --title "Canonical fusion, $took of training ($machine)" "canonical=$run"
# The sittings the run trained in (an interrupted run resumed is several): each begins with a
# "new run in" or "resuming the run in" line of its train.log (the machine's local time).
sittings=()
while IFS= read -r started_at; do sittings+=("$started_at"); done < <(
  sed -nE 's/^\[([0-9-]+ [0-9:]+)\.[0-9]+\] \[info\] (new run in|resuming the run in) .*/\1/p' \
    "$run/train.log")
{
  echo
  echo "Written by \`scripts/long_run.sh\` on $(date -u +%Y-%m-%d) at commit $commit, $machine,"
  echo "2 threads; config \`$config\` (the demo's, \`configs/train/demo.yaml\`, trained longer)."
  echo "The run trained in ${#sittings[@]} sitting(s), begun at $(IFS=';'; echo "${sittings[*]}" | sed 's/;/, /g')"
  echo "(its train.log, local time, $(date +%Z)); the commit is the one the figure and table were written at."
} >> "$out/table.md"
echo "wrote $out/curve.png and $out/table.md"
