# Experiments 2 and 3 (paper Tables 1 and 2 shape): trained on cameras 1,3,5,7, tested on trial 2
# of seen (S1-S3) and unseen (S4, S5) subjects, then on cameras 2,4,6,8.
_base_: ../ablation_h36m/train.yaml
data:
  root: experiments/work/small/data/totalcapture
  subjects: [S1, S2, S3]
  actions: [Walking-1, Reaching-1, Waving-1]
  cameras: ["1", "3", "5", "7"]
val:
  subjects: [S1, S2, S3, S4, S5]
  actions: [Walking-2, Reaching-2, Waving-2]
