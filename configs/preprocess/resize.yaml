# Model 1: the crop is resized to size x size (MATLAB imresize: antialiased bicubic).
method: resize   # the paper's Model 1
size: 20         # output side in px; the MLP then has size*size inputs (paper: 20 -> 400)
