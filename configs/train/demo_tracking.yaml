# The demo's training for models meant for recordings (`mvpose predict --videos/--folders`): the
# same, with training crops scaled by 0.9-1.1 and moved by up to a twentieth of their side, so
# the model also finds a person in crops that are a little off, as a track's crops are. Measured
# in experiments/sequence_prediction/RESULTS.md (`demo_jitter_small` there, trained by
# experiments/sequence_prediction/run.sh with these two overrides of demo.yaml): slightly higher
# validation error with the dataset's boxes (51.4 against 47.7 mm), and detected and tracked
# recordings far closer to it (84.7 against 207.6 mm).
_base_: demo.yaml
data:
  augment:
    scale: 0.1
    shift: 0.05
