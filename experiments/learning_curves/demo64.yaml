# The base of the learning-curve study (scripts/learning_curves.sh): the demo's configuration
# until the study showed 96 px crops to be better in the same time (configs/train/demo.yaml is
# now that). Every run of the study is this file with the overrides the script lists; kept as a
# whole file so that later changes to the demo do not change what the study's runs were.
data:
  root: data/small
  format: plain
  subjects: [S1, S5, S6, S7, S8, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13,
             T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28, T29, T30,
             T31, T32, T33, T34, T35, T36, T37, T38, T39, T40, T41, T42, T43, T44, T45, T46, T47,
             T48, T49, T50, T51, T52, T53, T54, T55, T56, T57, T58, T59, T60, T61, T62, T63, T64,
             T65, T66, T67, T68, T69, T70, T71, T72, T73, T74, T75]
  input_size: 64
  crop_scale: 1.0
  batch_size: 16
  workers: 1
  prefetch: 4
  augment:
    rotation_deg: 15
val:
  subjects: [S9, S11, S2, S3, S4, S10, S12, S13, S14, S15, S16, S17]
model:
  fusion: canonical
  channels: 150
  backbone:
    depth: 18
    width: 32
  decoder:
    channels: 64
    kernel: 4
    init: standard
    # LibTorch's transposed convolution, not the default sub-pixel one (the same function, other
    # rounding): the figures of this experiment were trained with it, and stay reproducible.
    upsampling: transposed
  soft_argmax:
    beta: 1.0
train:
  augment: true
  threads: 2
  device: auto
  val_every: 1
  log_every: 10
  stage1:
    loss: mpjpe2d
    epochs: 5
    optim:
      algorithm: adam
      lr: 1.0e-3
      weight_decay: 0.0
    schedule:
      kind: cosine
      min_lr: 1.0e-5
      warmup_steps: 100
  stage2:
    loss: mpjpe3d
    epochs: 1
    optim:
      algorithm: adam
      lr: 2.0e-4
      weight_decay: 0.0
    schedule:
      kind: cosine
      min_lr: 1.0e-6
