# @package hydra.launcher
# Parallel jobs on one machine (hydra-joblib-launcher): hydra/launcher=joblib_local
defaults:
  - joblib
n_jobs: 2          # processes at once; this machine has 2 cores
backend: loky      # separate processes, so torch threads do not fight one GIL
