"""Classifiers: the paper's 400-H-K sigmoid MLP, its cost (eq. 7-8), and a small CNN."""

from pickplace.models.cnn import SmallCNN
from pickplace.models.cost import paper_cost
from pickplace.models.mlp import MLP

__all__ = ["MLP", "SmallCNN", "paper_cost"]
