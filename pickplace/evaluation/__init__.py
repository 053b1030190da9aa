"""Scoring detections against labels: the paper's FE accuracy (`match.py`) and its Table 2, with
per-class precision (`score.py`), from a split read by `load.py`, written by `render.py`."""
