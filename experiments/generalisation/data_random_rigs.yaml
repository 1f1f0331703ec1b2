# Experiment 5, camera variation by rig randomisation: the subjects, actions and motion of the
# small set's data (ablation_totalcapture/data.yaml), but every sequence filmed by a new random
# rig of 4 cameras (random azimuths, heights, distances and focal lengths). Shorter, more
# numerous trials (4 of 14 frames; trials 1-3 train, every 2nd frame) give 21 training frames per
# subject and action, against the small set's 20, seen through 240 rigs per action instead of one.
_base_: ../ablation_totalcapture/data.yaml
data:
  trials: 4
  frames: 14
rig:
  preset: random
  per_sequence: true
  min_cameras: 4
  max_cameras: 4
