# Run folders for the experiment scripts (sourced by run_experiments.sh and learning_curves.sh):
# train, resume or keep one run, fork a finished first stage into a second one. Expects $mvpose
# (lib/tools.sh).
# A run folder with summary.json is finished and kept; one with a step checkpoint is resumed;
# anything else is started again.

last_checkpoint_of() { ls "$1"/checkpoints/step_*.ckpt | tail -1; }

# continue_or_start RUN ARGS...: keeps a finished run, resumes an interrupted one, or starts it
# afresh with `mvpose train ARGS...`.
continue_or_start() {
  local run="$1"
  shift
  if [ -f "$run/summary.json" ]; then return; fi
  if ls "$run"/checkpoints/step_*.ckpt > /dev/null 2>&1; then
    "$mvpose" train --resume "$run" --fall-back
  else
    rm -rf "$run"
    "$mvpose" train "$@"
  fi
}

# train_run RUN CONFIG [overrides...]
train_run() {
  local run="$1" config="$2"
  shift 2
  continue_or_start "$run" --config "$config" --out "$run" "$@"
}

# fork_run RUN FROM [overrides...]: continues the finished run FROM (its last checkpoint, the end
# of its first stage) in a new run folder RUN with the overrides, which switch on or change its
# second stage (`mvpose train --fork`); resumes an interrupted fork, keeps a finished one.
fork_run() {
  local run="$1" from="$2"
  shift 2
  continue_or_start "$run" --fork "$from" --out "$run" "$@"
}
