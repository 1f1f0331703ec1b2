# Experiment 1 (paper Table 3 shape): baseline, fusion, canonical fusion without and with DLT
# fine-tuning; ResNet-18 at half torchvision's width, random weights, 128 px crops.
# run_experiments.sh sets model.fusion and train.stage2.enabled per method.
data:
  root: experiments/work/small/data/h36m
  subjects: [S1, S5, S6]
  input_size: 128
  batch_size: 8
  workers: 1
  augment:
    rotation_deg: 15
val:
  subjects: [S9, S11]
model:
  input_size: 128
  views: 4
  channels: 150
  backbone:
    depth: 18
    width: 32
  decoder:
    channels: 128
train:
  threads: 2
  val_every: 0
  log_every: 10
  stage1:
    epochs: 3
    optim: {algorithm: adam, lr: 1.0e-3, weight_decay: 0.0}
  stage2:
    epochs: 1
    optim: {algorithm: adam, lr: 2.0e-4, weight_decay: 0.0}
