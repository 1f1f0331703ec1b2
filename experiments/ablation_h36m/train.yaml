# Experiment 1 of `scripts/run_experiments.sh full` (paper Table 3 shape) on the Human3.6M
# preset: baseline, fusion, canonical fusion without and with DLT fine-tuning. The script sets
# the paper's network and schedule (ResNet-152 at 256 px, 20 + 30 epochs, SGD), the subjects, the
# fusion and the seed; the small set trains on the TotalCapture studio instead
# (../ablation_totalcapture/).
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
  channels: 150
  backbone:
    depth: 18
    width: 32
  decoder:
    channels: 128
    # LibTorch's transposed convolution, not the default sub-pixel one (the same function, other
    # rounding): the figures of this experiment were trained with it, and stay reproducible.
    upsampling: transposed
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
