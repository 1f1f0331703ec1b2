# Experiment 5: canonical fusion of the small set (cameras 1,3,5,7, seed 0) with one switch
# changed per run (FTL point layout, transform and normalisation, concatenation or mean over
# views, rotation augmentation); each model is evaluated on its training cameras and on 2,4,6,8.
_base_: ../ablation_totalcapture/train.yaml
model:
  fusion: canonical
