"""training/data.py kept_out: the dataset rules both tasks use (groups, holdout, exclude)."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from pickplace.errors import UserError
from pickplace.training.data import kept_out


def _d(**kw):
    return OmegaConf.create({"group_by": "none", "run_gap_s": 60.0, "holdout": 0.3,
                             "exclude": [], **kw})


FILES = [f"img_{i:02d}.jpg" for i in range(20)]


def test_whole_images_are_held_out_by_seed_and_excluded_ones_never():
    runs, held, bad = kept_out(_d(exclude=["img_03", "img_07"]), "data", FILES, 0)
    assert list(runs) == list(range(20)) and bad == {3, 7} and not held & bad
    again = kept_out(_d(), "data", FILES, 0)[1]
    assert held == again - {3, 7} and len(again) == 6  # the same draw, 30 % of 20
    assert kept_out(_d(), "data", FILES, 1)[1] != again  # another seed, another holdout


def test_a_share_given_overrides_the_datasets_and_a_bad_rule_is_one_line():
    assert kept_out(_d(), "data", FILES, 0, share=0.0)[1] == set()
    with pytest.raises(UserError, match=r"data.sets.real.group_by='frame': choose none or run"):
        kept_out(_d(group_by="frame"), "data.sets.real", FILES, 0)
    with pytest.raises(UserError, match=r"data.holdout=1.0: must lie in \[0, 1\)"):
        kept_out(_d(holdout=1.0), "data", FILES, 0)
