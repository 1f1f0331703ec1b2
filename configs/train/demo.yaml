# The README demo: canonical fusion with DLT fine-tuning on the small synthetic preset
#   mvpose synth --config configs/data/small.yaml --out data/small
# A narrow ResNet-18 from random initialisation (no downloads) at 96 px, 80 training subjects
# (8000 frames, 4 views), validated on 12 unseen subjects (600 frames). The settings come from
# the learning-curve study (experiments/learning_curves/): soft-argmax with beta = 1 (beta = 100
# makes heatmaps one-hot within the first steps and joints stop following the image), an aligned
# kernel-4 decoder with LibTorch's initialisation, Adam with a short warm-up and cosine decay, and
# 96 px crops, which reached a lower error in 9 minutes than 64 px crops in 13. 3 epochs of
# 2D-MPJPE and 1 of 3D-MPJPE of 450 batches each (1,800 steps) fit the demo's 15 minutes on 2
# cores; full epochs (2,000 steps) took 15 min 42 s.
data:
  root: data/small
  format: plain
  subjects: [S1, S5, S6, S7, S8, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13,
             T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28, T29, T30,
             T31, T32, T33, T34, T35, T36, T37, T38, T39, T40, T41, T42, T43, T44, T45, T46, T47,
             T48, T49, T50, T51, T52, T53, T54, T55, T56, T57, T58, T59, T60, T61, T62, T63, T64,
             T65, T66, T67, T68, T69, T70, T71, T72, T73, T74, T75]
  input_size: 96
  crop_scale: 1.0
  batch_size: 16
  # Batches built in the training thread: on 2 cores a loader thread beside the two compute
  # threads slows them down by more than the loading costs (120 steps: 37.9 s against 44.9 s
  # with one worker). The batches are the same for any number of workers.
  workers: 0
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
  soft_argmax:
    beta: 1.0
train:
  augment: true
  threads: 2
  device: auto
  val_every: 1
  log_every: 10
  max_batches: 450
  stage1:
    loss: mpjpe2d
    epochs: 3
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
