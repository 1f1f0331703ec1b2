data:
  format: h36m  # dataset format
  root: data/small  # dataset root folder (data/README.md)
  subjects: [S1, S5, S6, S7, S8, T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13, T14, T15, T16, T17, T18, T19, T20, T21, T22, T23, T24, T25, T26, T27, T28, T29, T30, T31, T32, T33, T34, T35]  # subjects; empty: all
  actions: []  # actions ('Directions' or 'Directions-1', 'acting1'); empty: all
  cameras: []  # camera names in view order; empty: h36m all, totalcapture 1,3,5,7
  stride: 1  # use every stride-th frame
  undistorted_images: false  # h36m: read imageSequence-undistorted (distortion treated as zero)
  drop_damaged: true  # h36m: drop S9 Greeting-2, SittingDown-2, Waiting-1 (damaged labels)
  bbox_margin: 0.14999999999999999  # totalcapture: box from projected joints grows by this fraction per side
  input_size: 64  # crop side in pixels
  crop_scale: 1.0  # crop side = max box side * crop_scale
  augment:
    rotation_deg: 15  # training: in-plane rotation up to +-this many degrees (camera rolls with it)
    color_jitter: 0.29999999999999999  # training: brightness/contrast/saturation factors in [1-x, 1+x]
  batch_size: 16  # samples per batch
  workers: 1  # loader threads (0: the calling thread)
  prefetch: 4  # batches built ahead
  skip_bad_samples: false  # skip (and count) samples with missing/corrupt images or bad labels
val:
  subjects: [S9, S11]  # subjects of the validation split (empty: no validation pass)
  actions: []  # actions or action-trials (empty: all)
  cameras: []  # cameras (empty: the training cameras)
  stride: 1  # every n-th frame
  max_batches: 0  # batches per validation pass (0: all)
  train_samples: 64  # training samples evaluated with each validation pass (0: none)
model:
  backbone:
    depth: 18  # ResNet depth: 18|34|50|101|152 (paper: 152)
    width: 32  # stem and first-stage channels (torchvision: 64)
    weights: ""  # state dict from scripts/export_torchvision_weights.py; empty: random init
    frozen_bn: false  # keep the encoder's BatchNorm in eval mode
  fusion: canonical  # fusion module: baseline|fusion|canonical
  channels: 150  # fusion code width C (paper: 300)
  views: 4  # views the fusion module is built for (fusion; canonical with ftl.combine=concat)
  ftl:
    layout: per_position  # FTL points: per_position (channel triplets per cell) | flattened
    transform: rotation  # FTL matrices: rotation (R^T, R) | pseudo_inverse (P^+, P)
    normalisation: frobenius  # scale of P for pseudo_inverse: frobenius (metres, unit norm) | intrinsics (K^-1 P = [R|t], metres)
    combine: concat  # canonical: concat world features (paper; V fixed) | mean over valid views
  decoder:
    channels: 64  # decoder width
    kernel: 4  # transposed conv kernel: 3|4
    init: standard  # decoder weights: small (normal, std 1e-3) | standard (LibTorch's)
  joints: 17  # number of joints K
  input_size: 64  # input crop side in pixels (multiple of 32)
  soft_argmax:
    normalisation: softmax  # heatmap to distribution: softmax (of beta x heatmap) | relu
    beta: 1.0  # softmax multiplier beta
  heatmap_confidence: false  # weight DLT views by heatmap confidence too (not only the validity mask)
  triangulation: sii  # DLT solver: sii (paper, shifted inverse iterations) | svd
  dlt:
    iterations: 2  # shifted inverse iterations T (Algorithm 1)
    sigma: 0.001  # shift added to the conditioned AᵀA (Algorithm 1)
    condition: true  # normalise world by the rig, unit rows, normalised confidences
train:
  stage1:
    enabled: true  # run this stage
    loss: mpjpe2d  # mpjpe2d: 2D-MPJPE summed over views; mpjpe3d: 3D-MPJPE through the DLT
    epochs: 3  # epochs of this stage
    optim:
      algorithm: adam  # optimiser
      lr: 1.0e-3  # base learning rate (paper: 2.5e-2, SGD)
      momentum: 0.90000000000000002  # SGD momentum
      nesterov: false  # SGD with Nesterov momentum
      weight_decay: 0.0  # L2 weight decay
      adam_beta1: 0.90000000000000002  # Adam beta1
      adam_beta2: 0.999  # Adam beta2
      adam_eps: 1e-08  # Adam epsilon
      clip_grad_norm: 0  # clip gradients to this global L2 norm (0: off)
    schedule:
      kind: cosine  # learning-rate schedule
      milestones: []  # step: epochs of the stage at which the rate is multiplied by gamma
      gamma: 0.10000000000000001  # step: factor at each milestone
      min_lr: 1.0e-5  # cosine: rate after the last epoch
      warmup_steps: 100  # linear warm-up over the first steps of the stage (0: none)
  stage2:
    enabled: true  # run this stage
    loss: mpjpe3d  # mpjpe2d: 2D-MPJPE summed over views; mpjpe3d: 3D-MPJPE through the DLT
    epochs: 1  # epochs of this stage
    optim:
      algorithm: adam  # optimiser
      lr: 2.0e-4  # base learning rate (paper: 2.5e-2, SGD)
      momentum: 0.90000000000000002  # SGD momentum
      nesterov: false  # SGD with Nesterov momentum
      weight_decay: 0.0  # L2 weight decay
      adam_beta1: 0.90000000000000002  # Adam beta1
      adam_beta2: 0.999  # Adam beta2
      adam_eps: 1e-08  # Adam epsilon
      clip_grad_norm: 0  # clip gradients to this global L2 norm (0: off)
    schedule:
      kind: cosine  # learning-rate schedule
      milestones: []  # step: epochs of the stage at which the rate is multiplied by gamma
      gamma: 0.10000000000000001  # step: factor at each milestone
      min_lr: 1.0e-6  # cosine: rate after the last epoch
      warmup_steps: 0  # linear warm-up over the first steps of the stage (0: none)
  augment: true  # augment training samples (data.augment.*: rotation with the camera, colour)
  seed: 0  # seed of the initialisation, sample order and augmentation
  device: auto  # auto|cpu|cuda|cuda:N
  threads: 2  # LibTorch threads (0: all cores)
  val_at_start: true  # validate the untrained model first (epoch 0 of metrics_epochs.csv)
  val_every: 1  # validation every n epochs of a stage (0: only after its last epoch)
  checkpoint_every: 0  # a checkpoint every n steps (0: only at epoch ends)
  keep_last: 3  # step checkpoints kept (besides best.ckpt)
  log_every: 10  # a metrics_steps.csv row every n steps
  max_batches: 0  # batches per epoch (0: the whole split)
  max_nonfinite_steps: 5  # non-finite steps in a row after which the run stops
