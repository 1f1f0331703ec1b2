# The demo's dataset, sized so that a 2-core CPU generates it in about a minute and trains on it
# in minutes: the Human3.6M rig (its real calibration when ../shared has it) rendered at a quarter
# of its 1000x1000 size (250x250, intrinsics scaled; the network sees 64 px crops), 40 training
# subjects and 2 unseen test subjects (S9, S11), 5 actions x 2 trials of 0.8 s. Training keeps
# every 2nd frame: 8000 training frames from 400 sequences, each with its own person, motion draw,
# occluders and room; the test subjects every 4th: 200 frames, 4 views each. Many people and short
# sequences, because generalising to an unseen person is what limits a small model (fewer
# subjects fit the training set as well and do worse on new people:
# experiments/learning_curves/).
_base_: h36m.yaml
data:
  train_subjects: [S1, S5, S6, S7, S8, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12,
                   T13, T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28,
                   T29, T30, T31, T32, T33, T34, T35]
  test_subjects: [S9, S11]
  actions: [walking, reaching, crouching, sitting, waving]
  trials: 2
  frames: 40
  train_frame_step: 2
  test_frame_step: 4
rig:
  image_scale: 0.25
