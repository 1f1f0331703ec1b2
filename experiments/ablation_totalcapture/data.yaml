# Synthetic TotalCapture studio: 8 irregular 1920x1080 cameras, 3 training and 2 unseen subjects,
# 3 actions x 2 trials of 0.5 s at 60 Hz (trial 1 of S1-S3 trains; trial 2 of every subject tests).
_base_: ../../configs/data/totalcapture.yaml
data:
  actions: [walking, reaching, waving]
  trials: 2
  frames: 30
  test_frame_step: 3
