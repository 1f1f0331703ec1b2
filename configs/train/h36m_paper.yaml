# Human3.6M with the paper's settings (Remelli et al. 2020, section 4): train on
# S1, S5, S6, S7, S8, test on S9 and S11, four cameras, canonical fusion (model.fusion=baseline
# or fusion for the other rows of Table 3), ResNet-152 at 256 px, 20 epochs of 2D-MPJPE then 30
# of 3D-MPJPE through DLT-SII, SGD. Expects the plain format at data/h36m (data/README.md: from
# learnable-triangulation's labels with scripts/h36m/convert_labels.py, or from mmpose's layout
# with scripts/h36m/convert_mmpose.py); `mvpose train` stops with "data/h36m/labels/meta.yaml:
# missing" when it is not there. A GPU run: `train.device=cpu` works, at days per epoch.
#
# Frame subsampling: every frame for training (data.stride 1) and every 50th for the validation
# passes during training (val.stride 50), the defaults of learnable-triangulation's Human3.6M
# dataset class (retain_every_n_frames_in_train=1, retain_every_n_frames_in_test=50); evaluate
# the final model on every test frame with `mvpose eval --checkpoint ... val.stride=1`. The S9
# trials with damaged labels are left out (data.drop_damaged), as the peers do.
data:
  format: plain
  root: data/h36m
  subjects: [S1, S5, S6, S7, S8]
  cameras: ["54138969", "55011271", "58860488", "60457274"]
  stride: 1
  drop_damaged: true
  input_size: 256
  batch_size: 16
  workers: 8
  augment:
    rotation_deg: 15
val:
  subjects: [S9, S11]
  stride: 50
model:
  fusion: canonical
  channels: 300
  backbone:
    depth: 152
    width: 64
  decoder:
    channels: 256
train:
  device: cuda
  threads: 0
  stage1:
    loss: mpjpe2d
    epochs: 20
    optim: {algorithm: sgd, lr: 2.5e-2}
  stage2:
    loss: mpjpe3d
    epochs: 30
    optim: {algorithm: sgd, lr: 2.5e-3}
