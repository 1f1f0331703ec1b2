# A small dataset for a quick end-to-end run: the Human3.6M rig at its real 1000x1000 size,
# 2 training subjects and 1 unseen test subject, 3 actions of 0.8 s: 240 training and 30 test
# frames (every 4th), 1080 images.
_base_: h36m.yaml
data:
  train_subjects: [S1, S5]
  test_subjects: [S9]
  actions: [walking, reaching, crouching]
  trials: 1
  frames: 40
