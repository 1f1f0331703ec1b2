# The default synthetic dataset: Human3.6M's studio (its real calibration when
# ../shared/data/real/h36m-cameras/camera-parameters.json exists), 5 training and 2 unseen test
# subjects, 5 actions x 2 trials of 8 s at 50 Hz: 20000 training and 2000 test frames (every 4th
# test frame), 88000 images of 1000x1000.
seed: 0
data:
  train_subjects: [S1, S5, S6, S7, S8]
  test_subjects: [S9, S11]
  actions: [walking, reaching, crouching, sitting, waving]
  trials: 2
  frames: 400
  fps: 50
  train_frame_step: 1
  test_frame_step: 4
motion:
  source: procedural
  facing_deg: 90
  facing_spread_deg: 35
rig:
  preset: h36m
render:
  limb_colour: clothing
  left_right_contrast: 0.04
  thickness: 1.0
  occluders: 2
  clutter: 1.0
  blur: 0.8
  noise: 4.0
