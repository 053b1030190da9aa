# Adam on mini-batches: the usual deep-learning recipe, for comparison.
name: adam
lr: 0.003            # step size
epochs: 150          # passes over the training crops
batch_size: 32       # crops per step
passes: 1            # kept for symmetry with the full-batch optimisers
