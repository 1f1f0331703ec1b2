# Experiment 5, rig randomisation: trained on trials 1-3 of the small set's 80 training subjects
# (a new rig per sequence), validated on trial 4 of the unseen ones; run_experiments.sh then
# evaluates the model on the TotalCapture studio's cameras 1,3,5,7 and 2,4,6,8, neither of which
# it has seen.
_base_: train.yaml
data:
  root: experiments/work/small/data/random_rigs  # run_experiments.sh sets it
  actions: [Walking-1, Walking-2, Walking-3, Reaching-1, Reaching-2, Reaching-3, Waving-1,
            Waving-2, Waving-3]
  cameras: ["1", "2", "3", "4"]
val:
  actions: [Walking-4, Reaching-4, Waving-4]
