# Synthetic TotalCapture studio for the small experiment set: 8 irregular cameras (train on
# 1,3,5,7, test also on the unseen 2,4,6,8) rendered at a quarter of their 1920x1080 size (480x270,
# intrinsics scaled; the network sees 64 px crops). 80 training subjects (S1-S3 as in the paper
# and T01-T77) and 18 unseen test subjects (S4, S5 as in the paper and S6-S21), 3 actions x 2
# trials of 40 frames at 60 Hz. Trial 1 of the training subjects trains (every 2nd frame: 4800
# frames, each sequence its own person, motion draw, occluders and room); trial 2 tests, of nine
# of them (seen subjects: S1-S3 and T01-T06) and of the unseen ones (every 4th frame). Many people,
# because an unseen person is what limits a small model (experiments/learning_curves/); many test
# people, because how well a model of one seed does on a new person varies from person to person,
# and with few test people that variation makes up most of the spread between seeds.
_base_: ../../configs/data/totalcapture.yaml
data:
  train_subjects: [S1, S2, S3, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13,
                   T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28, T29,
                   T30, T31, T32, T33, T34, T35, T36, T37, T38, T39, T40, T41, T42, T43, T44, T45,
                   T46, T47, T48, T49, T50, T51, T52, T53, T54, T55, T56, T57, T58, T59, T60, T61,
                   T62, T63, T64, T65, T66, T67, T68, T69, T70, T71, T72, T73, T74, T75, T76, T77]
  test_subjects: [S4, S5, S6, S7, S8, S9, S10, S11, S12, S13, S14, S15, S16, S17, S18, S19, S20,
                  S21]
  actions: [walking, reaching, waving]
  trials: 2
  frames: 40
  train_frame_step: 2
  test_frame_step: 4
rig:
  image_scale: 0.25
