# Experiment 4: canonical fusion trained as in experiment 1, with the DLT layer solved by
# shifted inverse iterations (the paper) or by SVD; run_experiments.sh sets model.triangulation.
_base_: ../ablation_h36m/train.yaml
model:
  fusion: canonical
