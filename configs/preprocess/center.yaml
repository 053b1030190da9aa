# Model 2: the crop is centred on a white size x size background; only a side over `size` is resized.
method: center   # the paper's Model 2 (35x18 -> 20x18, then centred on white)
size: 20         # output side in px; the MLP then has size*size inputs
