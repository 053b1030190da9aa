# @package _global_
# The paper's Table 1 protocol in one place (lightning-hydra-template style experiment):
#   python -m pickplace.train -m +experiment=table1                    # synthetic, the paper's crops
#   python -m pickplace.train -m +experiment=table1 data=partscounter data.crops=labels
# 5 hidden sizes x Model 1 / Model 2, 5-fold CV, full-batch GD at rate 0.1 for 2 x 20000 steps,
# lambda 1, each model also trained on all the crops; the sweep is one batched program.
defaults:
  - override /model: mlp     # the paper's 400-H-2 sigmoid network
  - override /optim: gd      # full batch, rate 0.1, 2 passes of 20000 steps

data:
  crops: extractor           # the paper's crops: the extractor's blob in each training photo
  negatives: false           # the paper's two classes only: no blob on no label box, no OTHER box
lam: 1.0                     # ex4's lambda (the paper gives none)
folds: 5                     # the paper's 5-fold cross-validation
final_model: true            # every configuration's model on all the crops, as the paper deploys one
log_every: 400               # 100 points per TensorBoard curve over the 40000 steps

hydra:
  sweeper:
    params:
      hidden: 25,30,40,50,70     # Table 1's rows
      preprocess: resize,center  # Model 1 (resize) and Model 2 (centred pad)
  sweep:
    dir: experiments/table1/${data.name}   # fixed, so a killed sweep reruns in place
