# The long run (scripts/long_run.sh): the demo's canonical fusion (configs/train/demo.yaml) trained
# for about 2 hours of a 2-core CPU instead of 14 minutes, to show where this machine's budget
# saturates. Full epochs of the 80 training subjects (500 batches of 16, not the demo's 450), 50 of
# 2D-MPJPE and 6 of 3D-MPJPE through DLT-SII (28,000 steps against the demo's 1,800), each stage
# with its own warm-up and cosine decay, so the curve between validations is one schedule, not a
# string of restarts. Validated on the 12 unseen subjects after every epoch.
_base_: ../../configs/train/demo.yaml
data:
  workers: 1  # as when it ran: its curves are against wall-clock time (the batches are the same)
model:
  decoder:
    # LibTorch's transposed convolution, not the default sub-pixel one (the same function, other
    # rounding): the figures of this experiment were trained with it, and stay reproducible.
    upsampling: transposed
train:
  max_batches: 0
  stage1:
    epochs: 50
  stage2:
    epochs: 6
