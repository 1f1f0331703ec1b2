# Synthetic Human3.6M studio (real calibration when ../shared has it): 3 training subjects, 2
# unseen test subjects, 5 actions of 0.8 s: 600 training and 100 test frames (every 4th).
_base_: ../../configs/data/h36m.yaml
data:
  train_subjects: [S1, S5, S6]
  test_subjects: [S9, S11]
  trials: 1
  frames: 40
