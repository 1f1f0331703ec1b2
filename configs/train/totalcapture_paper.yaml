# TotalCapture with the paper's protocol (Remelli et al. 2020, section 4):
# train on subjects 1-3, sequences ROM1-3, Walking1 and 3, Freestyle1 and 2, Acting1 and 2,
# Running1, seen by cameras 1, 3, 5, 7; test on Walking2, Freestyle3 and Acting3 of subjects 1-5
# (seen subjects s1-s3 and unseen s4-s5, Table 1), and on cameras 2, 4, 6, 8 for the unseen-camera
# test (Table 2: `mvpose eval --checkpoint ... --cameras 2,4,6,8`). The network and schedule are
# the Human3.6M ones (h36m_paper.yaml). Expects TotalCapture's raw layout at data/totalcapture
# (data/README.md, "TotalCapture": calibration.cal, <subject>/<sequence>/gt_skel_gbl_pos.txt and
# the frames `mvpose prepare totalcapture` extracts); `mvpose train` stops naming what is missing.
# Every 5th frame (60 Hz video: 12 Hz) for training and testing: this config's choice, as the
# paper does not state one.
data:
  format: totalcapture
  root: data/totalcapture
  subjects: [s1, s2, s3]
  actions: [rom1, rom2, rom3, walking1, walking3, freestyle1, freestyle2, acting1, acting2,
            running1]
  cameras: ["1", "3", "5", "7"]
  stride: 5
  input_size: 256
  batch_size: 16
  workers: 8
  augment:
    rotation_deg: 15
val:
  subjects: [s1, s2, s3, s4, s5]
  actions: [walking2, freestyle3, acting3]
  stride: 5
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
