# Experiment 5, camera variation by rig randomisation: the subjects, actions and motion of
# experiment 2's data, but every sequence filmed by a new random rig of 4 cameras (random
# azimuths, heights, distances and focal lengths). Shorter, more numerous trials (4 of 10 frames)
# give the same 30 training frames per subject and action as experiment 2, seen through 27 rigs
# per subject instead of one.
_base_: ../ablation_totalcapture/data.yaml
data:
  trials: 4
  frames: 10
rig:
  preset: random
  per_sequence: true
  min_cameras: 4
  max_cameras: 4
