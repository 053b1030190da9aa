# @package _global_
# The learned detector (pickplace/training/detect.py): heatnet trained on whole frames, the synthetic
# tray scenes and the real photos together, validated on held-out capture runs of the real ones.
#   python -m pickplace.train task=detect model=heatnet
defaults:
  - override /data: mix        # data.sets.real (partscounter) + data.sets.tray (synthetic tray)
  - override /model: heatnet
  - override /optim: adamw

task:
  name: detect
  holdout: 0.2                   # share of each capture-run dataset's frames held out (whole runs, the
                                 #   same runs as the classifier's data.holdout=0.2): validation and the
                                 #   threshold choice; null: each dataset's own data.holdout
  crop: 256                      # training crops (net pixels, square): 12.8 x 12.8 cm at 20 px/cm
  threshold: 0.3                 # peak threshold before the held-out choice (and where nothing is held out)
  val_every: 500                 # steps between held-out evaluations (TensorBoard val/*)
  peak_spread: 0.54              # the target peaks' Gaussian spread per axis, a share of a sixth of the
                                 #   body box (TTFNet's alpha; heatmap.py sigmas): at 20 px/cm almost
                                 #   every part's spread already sits at its floor, MIN_SIGMA (0.6 cells)
  init_seed: null                # initial weights and crops; null: `seed`. The held-out runs always
                                 #   follow `seed`, so this measures a training's own luck
  init: null                     # start from this task=detect run (its folder or model.pt): each heat channel
                                 #   it has keeps its weights, a new class's starts fresh (teach a new part:
                                 #   README "Add your own kind of part"); null: random initial weights
  init_new: fresh                # a new class's channel starts from: fresh (a new head's prior) | other (the
                                 #   run's OTHER channel, which knew the new part as neither class; no
                                 #   better on benchmarks/teach.py: 65.3 % found at 1500 steps, fresh 69.4 at 1000)
  amp: false                     # mixed precision (bf16, else fp16 with loss scaling) on a GPU; the CPU
                                 #   always trains in float32 (+experiment=heatnet_long turns it on)
  loss_weights:                  # CenterNet's: the heat carries the detection, the rest refine it
    heat: 1.0                    #   focal loss on the class heatmaps
    offset: 1.0                  #   L1 of the centre's sub-cell offset
    size: 0.5                    #   L1 of log box width and height
    angle: 0.5                   #   L1 of (sin 2θ, cos 2θ), where the angle is known (synthetic frames)
  augment:                       # per crop, after scaling the frame to model.px_per_cm
    scale: 1.5                   #   zoom by a log-uniform factor in [1/scale, scale]: a user's px/cm errs,
                                 #   and the tray frames span 30-60 px/cm about the export's one scale
    object_crop_p: 0.85          #   share of crops placed around a part (the rest anywhere: junk, desk)
    white_balance: 0.12          #   per-channel gain in 1 +- this
    brightness: 0.3              #   exposure gain in 1 +- this
    contrast: 0.3                #   contrast about the mean in 1 +- this
    blur_p: 0.3                  #   share of crops blurred (Gaussian, sigma up to blur_sigma px)
    blur_sigma: 1.5
    noise: 0.03                  #   sensor noise: Gaussian sigma up to this (of full scale)
