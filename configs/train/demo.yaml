# The README demo: canonical fusion with DLT fine-tuning on the small synthetic preset
#   mvpose synth --config configs/data/small.yaml --out data/small
# ResNet-18 from random initialisation (no downloads) at 128 px, 2 training subjects (240 frames,
# 4 views), validated on the unseen subject S9 (30 frames). Adam instead of the paper's SGD:
# from random weights and a few hundred steps it converges far more reliably.
data:
  root: data/small
  format: h36m
  subjects: [S1, S5]
  input_size: 128
  crop_scale: 1.0
  batch_size: 8
  workers: 1
  prefetch: 4
  augment:
    rotation_deg: 15
val:
  subjects: [S9]
model:
  input_size: 128
  fusion: canonical
  views: 4
  channels: 150
  backbone:
    depth: 18
  decoder:
    channels: 128
train:
  augment: true
  threads: 2
  device: auto
  val_every: 2
  log_every: 5
  stage1:
    loss: mpjpe2d
    epochs: 10
    optim:
      algorithm: adam
      lr: 1.0e-3
      weight_decay: 0.0
  stage2:
    loss: mpjpe3d
    epochs: 4
    optim:
      algorithm: adam
      lr: 2.0e-4
      weight_decay: 0.0
