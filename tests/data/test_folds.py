"""Stratified, seeded k-fold splits; capture runs kept whole."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pickplace.data.folds import capture_runs, kfold


def test_stratified_folds_cover_everything_once_and_balance_classes():
    y = np.array([0] * 156 + [1] * 156)
    folds = kfold(y, 5, seed=3)
    allidx = np.concatenate(folds)
    assert sorted(allidx.tolist()) == list(range(312))
    sizes = [len(f) for f in folds]
    assert max(sizes) - min(sizes) <= 1 and sum(sizes) == 312
    for f in folds:
        assert abs(np.sum(y[f] == 0) - np.sum(y[f] == 1)) <= 1
    assert [f.tolist() for f in folds] == [f.tolist() for f in kfold(y, 5, seed=3)]
    assert [f.tolist() for f in folds] != [f.tolist() for f in kfold(y, 5, seed=4)]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 2), min_size=10, max_size=80), st.integers(2, 5), st.integers(0, 99))
def test_any_labels_give_a_partition(labels, k, seed):
    y = np.array(labels)
    folds = kfold(y, k, seed)
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(y)))
    for c in np.unique(y):
        per = [np.sum(y[f] == c) for f in folds]
        assert max(per) - min(per) <= 1


def test_groups_never_straddle_folds():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(13), rng.integers(5, 20, 13))
    y = (groups % 2).astype(int)
    folds = kfold(y, 5, seed=1, groups=groups)
    seen = {}
    for f, idx in enumerate(folds):
        for g in np.unique(groups[idx]):
            assert seen.setdefault(g, f) == f
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(y)))
    with pytest.raises(ValueError, match="only 3 groups"):
        kfold(y[:3], 5, groups=np.arange(3))


def test_capture_runs_split_on_time_gaps():
    names = [
        "3_1782661465595.jpg",
        "3_1782661504647.jpg",
        "1_1782661700000.jpg",
        "1_1782661720000.jpg",
        "odd.jpg",
    ]
    # gaps: 39 s (same run), 195 s (new run), 20 s (same run); no stamp -> a run of its own
    assert capture_runs(names, gap_s=60).tolist() == [0, 0, 1, 1, 2]
    assert capture_runs(names, gap_s=30).tolist() == [0, 1, 2, 2, 3]
