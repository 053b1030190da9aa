# A small CNN (pickplace/models/cnn.py): the beyond-the-paper comparison. Ignores `hidden`.
name: cnn
channels: [16, 32]   # output channels of its two 3x3 conv blocks
