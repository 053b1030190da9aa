# @package _global_
# Teach heatnet a new kind of part from a few frames the studio's Capture took with "every part
# here is DIODE" (README "Add your own kind of part"): the run it starts from keeps what it knew,
# its real and tray frames train beside the new ones, and the new class gets a heat channel.
#   python -m pickplace.train +experiment=teach data.classes=[CAP,RES,DIODE] \
#     data.sets.new.root=data/diodes data.sets.new.audit=experiments/studio/diodes.audit.json \
#     task.init=experiments/runs/heatnet_cell
defaults:
  - /data@data.sets.new: yolo    # data.sets.new: the captured frames (a studio dataset)
  - override /task: detect       # data=mix (real + tray), model=heatnet, optim=adamw
  - _self_

data:
  classes: ???                   # the classes it knew and the new one, e.g. [CAP,RES,DIODE]: required
  sets:                          # every set trains the mix's classes (the mix checks they agree)
    real: {classes: "${data.classes}"}
    tray: {classes: "${data.classes}"}
    new:
      classes: "${data.classes}"
      root: ???                  # the captured dataset's root: required
      audit: experiments/studio/yolo.audit.json  # the studio's boxes for it (its studio.audit:
                                 #   experiments/studio/<the capture's data.name>.audit.json); the
                                 #   frames are unlabelled, the audit boxes them
      px_per_cm: 40.0            # the camera's scale on those frames (the tray's nominal 40)
      holdout: 0.0               # a few frames: every one teaches

task:
  init: ???                      # the task=detect run to extend (its folder or model.pt): required
optim:
  steps: 1000                    # a third of a fresh training's: the weights start near the answer
  warmup: 50                     # steps of linear warm-up
  lr: 0.002                      # a little below a fresh run's 0.003: the old channels stay put
