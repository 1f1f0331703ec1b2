# The small experiment set (experiments 1-4 of scripts/run_experiments.sh small): baseline, fusion
# and canonical fusion trained on cameras 1,3,5,7 of the synthetic TotalCapture studio, tested on
# trial 2 of seen (S1-S3, T01-T06) and unseen (S4-S21) subjects, on those cameras and on 2,4,6,8.
# The demo's settings (configs/train/demo.yaml, from experiments/learning_curves/) at 64 px crops
# instead of its 96: a narrow ResNet-18 from random weights, soft-argmax beta 1, Adam with warm-up and cosine decay;
# 4 epochs of 2D-MPJPE and 1 of 3D-MPJPE through the DLT (1500 steps of 16 frames x 4 views): with
# 3 epochs of 2D-MPJPE fusion's seeds spread by 5.7% of its mean, with 5 by 3.0%
# (experiments/README.md, on the seed spread).
# run_experiments.sh sets model.fusion, train.seed and, for its variants, the second stage.
data:
  root: experiments/work/small/data/totalcapture
  format: plain
  subjects: [S1, S2, S3, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13, T14,
             T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28, T29, T30, T31,
             T32, T33, T34, T35, T36, T37, T38, T39, T40, T41, T42, T43, T44, T45, T46, T47, T48,
             T49, T50, T51, T52, T53, T54, T55, T56, T57, T58, T59, T60, T61, T62, T63, T64, T65,
             T66, T67, T68, T69, T70, T71, T72, T73, T74, T75, T76, T77]
  actions: [Walking-1, Reaching-1, Waving-1]
  cameras: ["1", "3", "5", "7"]
  input_size: 64
  crop_scale: 1.0
  batch_size: 16
  workers: 1
  prefetch: 4
  augment:
    rotation_deg: 15
val:
  subjects: [S4, S5, S6, S7, S8, S9, S10, S11, S12, S13, S14, S15, S16, S17, S18, S19, S20,
             S21]
  actions: [Walking-2, Reaching-2, Waving-2]
model:
  channels: 150
  backbone:
    depth: 18
    width: 32
  decoder:
    channels: 64
    # LibTorch's transposed convolution, not the default sub-pixel one (the same function, other
    # rounding): the figures of this experiment were trained with it, and stay reproducible.
    upsampling: transposed
train:
  augment: true
  threads: 2
  device: auto
  val_every: 0
  log_every: 10
  # Every training image decoded once, not once an epoch: 19,200 images of 480x270, 7.5 GB of the
  # machine's 24. The batches, and so the models, are the same without it.
  image_cache_mb: 8192
  stage1:
    loss: mpjpe2d
    epochs: 4
    optim: {algorithm: adam, lr: 1.0e-3, weight_decay: 0.0}
    schedule: {kind: cosine, min_lr: 1.0e-5, warmup_steps: 100}
  stage2:
    loss: mpjpe3d
    epochs: 1
    optim: {algorithm: adam, lr: 2.0e-4, weight_decay: 0.0}
    schedule: {kind: cosine, min_lr: 1.0e-6}
