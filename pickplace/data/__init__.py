"""Datasets: the synthetic workspace renderer, the YOLO layout, crops and folds."""
