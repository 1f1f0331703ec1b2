# What the repository's scripts run, from the repository root (sourced by demo.sh,
# run_experiments.sh, learning_curves.sh, long_run.sh, peers/compare.sh and the experiments'
# run.sh): mvpose's build and the Debian python that has torch, numpy and matplotlib.
mvpose=build/mvpose
python=/usr/bin/python3

# small_dataset: the small synthetic dataset (configs/data/small.yaml) in data/small, generated
# unless it is there.
small_dataset() {
  [ -d data/small ] || "$mvpose" synth --config configs/data/small.yaml --out data/small
}

# commit_stamp: the short commit of the work tree, with "+changes" when the tree differs from it
# ("unknown" outside a git checkout). Read it before writing results: writing them changes the
# tree.
commit_stamp() {
  local commit
  if ! commit="$(git rev-parse --short HEAD 2>/dev/null)"; then
    echo unknown
    return
  fi
  git diff --quiet HEAD 2>/dev/null || commit="$commit+changes"
  echo "$commit"
}
