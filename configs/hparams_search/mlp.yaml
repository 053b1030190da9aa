# @package _global_
# Optuna (TPE) looks for the MLP's settings that maximise the k-fold CV accuracy, the held-out
# folds' mean that `train` returns (metrics.json's cv_accuracy_mean), as lightning-hydra-template's
# hparams_search does:
#   python -m pickplace.train hparams_search=mlp                 # 20 trials
#   python -m pickplace.train hparams_search=mlp hydra.sweeper.n_trials=50 data=partscounter
# The trials and the best settings: experiments/sweeps/<time>/optimization_results.yaml.
defaults:
  - override /hydra/sweeper: optuna

batch_sweep: false               # each trial trains its own settings (the batched grid trains a whole
                                 #   grid of hidden sizes at once, which a search does not have)
final_model: false               # a trial is scored by its CV folds; train the best one afterwards

hydra:
  mode: MULTIRUN                 # no -m needed
  sweeper:
    direction: maximize          # the CV accuracy
    study_name: mlp
    storage: null                # in memory (optuna 2.10, which the sweeper needs, cannot open
                                 #   its sqlite storage under SQLAlchemy 2): a killed search restarts
    n_trials: 20                 # trials in all
    n_jobs: 1                    # trials at once (each already uses every core)
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}              # the same trials for the same seed
      n_startup_trials: 5        # random trials before TPE models the rest
    params:                      # the search space, in Hydra's sweep syntax
      hidden: int(interval(5, 60))           # hidden units (the paper tried 5-50)
      lam: tag(log, interval(0.01, 10.0))    # the cost's lambda, log-uniform
      preprocess: choice(resize, center)     # Model 1 or Model 2
