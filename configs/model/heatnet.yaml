# The learned detector (pickplace/models/heatnet.py): centre heatmaps per class at 1/4 of the input,
# box size and angle; for task=detect. Ignores `hidden`.
name: heatnet
px_per_cm: 20.0      # the net sees every frame at this scale (40 px/cm photos are halved): parts meet it
                     #   at one size, and a 1280x720 frame is a 640x360 input
channels: [16, 32, 64, 96]   # at 1/2, 1/4, 1/8 and 1/16 of the input
blocks: 2            # separable residual blocks at 1/8 and at 1/16
other: true          # a heat channel for parts of neither class (OTHER boxes: the tray's transistors and
                     #   diodes, the audit's): such a part peaks there, not as a weak CAP, and is left
                     #   on the table; false: OTHER parts are background of every class (found +2.4,
                     #   whole system +1.0 points on the held-out runs: README, make detect)
