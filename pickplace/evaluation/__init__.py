"""Scoring detections against labels: the paper's FE accuracy, Table 2, per-class precision."""
