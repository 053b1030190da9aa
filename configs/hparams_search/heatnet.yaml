# @package _global_
# Optuna (TPE) looks for heatnet's training settings that maximise the share of held-out parts
# found (the held-out capture runs' `found`, which `train task=detect` returns; metrics.json's
# held_out.found):
#   python -m pickplace.train hparams_search=heatnet            # 12 trials (task=detect implied)
# Each trial is a whole training (optim.steps below), and each prints how long it took.
# The trials and the best settings: experiments/sweeps/<time>/optimization_results.yaml.
defaults:
  - override /task: detect       # data=mix, model=heatnet, optim=adamw
  - override /hydra/sweeper: optuna

optim:
  steps: 1000                    # a third of a full training: enough to rank settings, not to deploy

hydra:
  mode: MULTIRUN                 # no -m needed
  sweeper:
    direction: maximize          # the held-out found share
    study_name: heatnet
    storage: null                # in memory (optuna 2.10, which the sweeper needs, cannot open
                                 #   its sqlite storage under SQLAlchemy 2): a killed search restarts
    n_trials: 12                 # trials in all
    n_jobs: 1                    # trials at once (each already uses every core)
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}              # the same trials for the same seed
      n_startup_trials: 4        # random trials before TPE models the rest
    params:                      # the search space, in Hydra's sweep syntax
      optim.lr: tag(log, interval(0.0005, 0.01))         # peak step size
      optim.weight_decay: tag(log, interval(1e-6, 1e-3)) # decoupled weight decay
      task.peak_spread: interval(0.3, 0.9)               # the target peaks' spread
