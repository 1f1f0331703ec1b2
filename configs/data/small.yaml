# The demo's dataset, sized so that a 2-core CPU generates it in about a minute and trains on it
# in minutes: the Human3.6M rig (its real calibration when ../shared has it) rendered at a quarter
# of its 1000x1000 size (250x250, intrinsics scaled; the network sees 64 px crops), 80 training
# subjects and 12 unseen test subjects, 5 actions of 0.8 s each. Training keeps every 2nd frame:
# 8000 training frames from 400 sequences, each with its own person, motion draw, occluders and
# room; the test subjects every 4th: 600 frames, 4 views each. Twelve test people, because the
# error varies from person to person and a mean over few people varies with the draw of them
# (subjects are keyed by name: adding test people leaves the training set as it was). Many
# people and short sequences, because generalising to an unseen person is what limits a small
# model (fewer subjects fit the training set as well and do worse on new people:
# experiments/learning_curves/).
_base_: h36m.yaml
data:
  train_subjects: [S1, S5, S6, S7, S8, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12,
                   T13, T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28,
                   T29, T30, T31, T32, T33, T34, T35, T36, T37, T38, T39, T40, T41, T42, T43, T44,
                   T45, T46, T47, T48, T49, T50, T51, T52, T53, T54, T55, T56, T57, T58, T59, T60,
                   T61, T62, T63, T64, T65, T66, T67, T68, T69, T70, T71, T72, T73, T74, T75]
  test_subjects: [S9, S11, S2, S3, S4, S10, S12, S13, S14, S15, S16, S17]
  actions: [walking, reaching, crouching, sitting, waving]
  trials: 1
  frames: 40
  train_frame_step: 2
  test_frame_step: 4
rig:
  image_scale: 0.25
