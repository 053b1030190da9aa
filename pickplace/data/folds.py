"""k-fold splits: stratified and seeded; a group (a capture run) never straddles two folds."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_STAMP = re.compile(r"(\d{10,})")  # a Unix time in ms (or s) inside a frame's file name


def capture_runs(files: list[str], gap_s: float = 60.0) -> np.ndarray:
    """Group frames into capture runs: sorted by their timestamp, a gap over `gap_s` starts a run.

    Frames of one run show the same parts in nearly the same places, so they must not sit on both
    sides of a split. Names without a timestamp each form their own run.
    """
    stamps = []
    for f in files:
        m = _STAMP.findall(Path(f).stem)
        v = int(m[-1]) if m else None
        stamps.append(None if v is None else (v / 1000.0 if v > 1e11 else float(v)))
    order = sorted((s, i) for i, s in enumerate(stamps) if s is not None)
    runs = np.full(len(files), -1, np.int64)
    run, last = -1, None
    for s, i in order:
        if last is None or s - last > gap_s:
            run += 1
        runs[i], last = run, s
    for i in np.nonzero(runs < 0)[0]:
        run += 1
        runs[i] = run
    return runs


def kfold(
    y: np.ndarray, k: int, seed: int = 0, groups: np.ndarray | None = None
) -> list[np.ndarray]:
    """Fold index arrays (the held-out rows of each fold), sorted, covering every row once.

    Without groups: stratified — each class is shuffled and dealt round-robin, so every fold
    holds the same class mix to within one sample. With groups: whole groups are dealt, largest
    first, each to the fold that lacks most of that group's majority class, so folds stay as
    balanced as whole groups allow.
    """
    y = np.asarray(y)
    if k < 2:
        raise ValueError(f"folds={k}: need at least 2")
    rng = np.random.default_rng(seed)
    fold_of = np.empty(len(y), np.int64)
    if groups is None:
        if len(y) < k:
            raise ValueError(f"folds={k}: only {len(y)} samples")
        start = 0
        for c in np.unique(y):
            idx = rng.permutation(np.nonzero(y == c)[0])
            fold_of[idx] = (np.arange(len(idx)) + start) % k
            start += len(idx)  # the next class starts where this one stopped: sizes even out
    else:
        groups = np.asarray(groups)
        ug = np.unique(groups)
        if len(ug) < k:
            raise ValueError(f"folds={k}: only {len(ug)} groups (capture runs) to split")
        classes = np.unique(y)
        counts = np.array([[np.sum((groups == g) & (y == c)) for c in classes] for g in ug])
        order = rng.permutation(len(ug))
        order = order[np.argsort(-counts[order].sum(1), kind="stable")]
        load = np.zeros((k, len(classes)))
        for gi in order:
            need = load + counts[gi]
            f = int(np.argmin(need.max(1) * 1e6 + need.sum(1) + rng.random(k) * 1e-3))
            load[f] += counts[gi]
            fold_of[groups == ug[gi]] = f
    return [np.sort(np.nonzero(fold_of == f)[0]) for f in range(k)]
