# python -m pickplace.train model=mlp hidden=25 — k-fold CV, then a final model on all the data.
# Table 1, the paper's protocol (configs/experiment/table1.yaml):
#   python -m pickplace.train -m +experiment=table1
defaults:
  - data: synthetic          # synthetic | partscounter | tray | yolo (data.root=PATH) | mix
  - preprocess: resize       # resize (Model 1) | center (Model 2)
  - model: mlp               # mlp (the paper) | cnn
  - optim: gd                # gd (the paper) | cg | lbfgs | adam
  - extractor: robust        # cuts the crops when data.crops=extractor (paper: 96.5 % CV, robust 99.0 %)
  - task: classify           # classify (crops: the paper) | detect (heatnet on whole frames)  (after the groups it overrides)
  - _self_
  - hparams_search: null     # mlp | heatnet: an Optuna search (configs/hparams_search/), no -m needed
                             #   (after _self_: its settings override this file's)
  - override hydra/job_logging: stdout  # the run folder holds metrics.json and TensorBoard events

hidden: 25                   # hidden units of the MLP (the paper's best: 25)
lam: 1.0                     # the cost's lambda (eq. 8); ex4's value, the paper gives none
folds: 5                     # k of the k-fold cross-validation (paper: 5)
seed: 0                      # folds, initial weights and mini-batches all follow it
final_model: true            # also train on all the data with these settings -> model.pt
device: auto                 # auto (GPU when present, else CPU) | cpu | cuda
dtype: float32               # float32 | float64 (the batched trainer's equality tests use float64)
log_every: 100               # steps between TensorBoard points
batch_sweep: true            # in a -m sweep, train every hidden size and preprocess of the sweep at once
cache_dir: data/cache        # crops cached here, under a key of every setting that shapes them
progress: true               # a progress bar on the terminal
reject:                      # "neither class": a crop is class k only when p_k is its largest output
  precision: 0.95            #   and p_k >= k's threshold, chosen on the CV predictions as the lowest
                             #   that reaches this precision (export writes them to pickplace.json)

hydra:
  job:
    chdir: false             # never run inside the output folder: paths stay as the user typed them
    config:
      override_dirname:      # sweep job folders are named by the swept settings, not by paths
        exclude_keys: [data.root, data.sets.real.root, data.sets.tray.root, cache_dir, progress,
                       device, log_every, hydra.sweep.dir, hparams_search]   # (data.sets.*: data=mix's roots)
  run:
    dir: experiments/runs/${now:%Y-%m-%d_%H-%M-%S}_${data.name}_${model.name}_h${hidden}
  sweep:
    dir: experiments/sweeps/${now:%Y-%m-%d_%H-%M-%S}   # pin it to rerun a killed sweep in place
    subdir: ${hydra.job.override_dirname}
  callbacks:
    table:
      _target_: pickplace.training.sweep.TableCallback   # writes table1.csv / .md after a sweep
