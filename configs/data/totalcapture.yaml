# A TotalCapture-like studio: 8 cameras of 1920x1080 at different heights, distances and tilts
# (train on cameras 1,3,5,7 and test on 2,4,6,8 to measure unseen-camera generalisation),
# 3 training subjects and 2 unseen test subjects, procedural and CMU motion-capture actions.
_base_: h36m.yaml
data:
  train_subjects: [S1, S2, S3]
  test_subjects: [S4, S5]
  actions: [walking, reaching, crouching, waving]
  trials: 2
  frames: 300
  fps: 60
motion:
  source: procedural
  facing_deg: 0
  half_extent: 1500
rig:
  preset: totalcapture
