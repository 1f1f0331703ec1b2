# Experiment 5: canonical fusion of the small set (cameras 1,3,5,7, seed 0) with one switch
# changed per run (FTL point layout, transform and normalisation, concatenation or mean over
# views, rotation augmentation); each model is evaluated on its training cameras and on 2,4,6,8.
# Its RESULTS.md was trained with the small set's settings of the time, 3 epochs of 2D-MPJPE (the
# set has 4 since ab773fc): kept here, so that the command reproduces it.
_base_: ../ablation_totalcapture/train.yaml
model:
  fusion: canonical
train:
  stage1:
    epochs: 3
