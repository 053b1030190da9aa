# @package _global_
# heatnet's recipe for a GPU: longer, wider, mixed precision, larger batches (device=auto finds it).
#   python -m pickplace.train +experiment=heatnet_long
#   torchrun --nproc_per_node=N -m pickplace.train +experiment=heatnet_long   # N GPUs (DDP)
# On a CPU it runs many times the default's time: the default (task=detect) is the CPU recipe.
defaults:
  - override /task: detect   # data=mix, model=heatnet, optim=adamw, as task=detect sets them
  - override /model: heatnet
  - override /optim: adamw

model:
  channels: [32, 64, 128, 192]   # twice the default's width at every scale (~4x the weights)
  blocks: 3                      # one more separable block at 1/8 and 1/16: context for piles
optim:
  steps: 20000                   # ~6.7x the default's 3000; the cosine decay stretches with it
  batch: 64                      # crops per step and per process (torchrun: N times as many)
  lr: 0.004                      # a little above the default's 0.003 for the 4x batch
  warmup: 500                    # steps of linear warm-up
task:
  amp: true                      # bf16 (or fp16 with loss scaling) on the GPU; ignored on a CPU
  val_every: 2000                # held-out evaluations: 10 over the run
log_every: 200                   # TensorBoard points every 200 steps (100 over the run)
