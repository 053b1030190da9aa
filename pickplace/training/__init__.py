"""Training: the batched GD trainer, per-model optimisers, the k-fold runner, logging."""
