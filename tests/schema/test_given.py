"""pickplace/schema/given.py: which keys the user typed, and the notes for those that the rest
of the config makes useless."""

from __future__ import annotations

import pytest

from pickplace.schema.given import given, notes, typed
from tests.conftest import compose_cfg

DETECT = ("with task=detect (heatnet trains on whole frames: no crops, no folds; its thresholds "
          "come from task.threshold and the held-out frames)")


def test_given_reads_keys_groups_and_their_sub_keys():
    ovs = ["extractor=paper", "+x.y=1", "reject.precision=0.9", "hidden=10", "hidden=12"]
    assert given("extractor", ovs) and given("x", ovs) and given("x.y", ovs)
    assert given("reject", ovs) and given("reject.precision", ovs)
    assert not given("reject.threshold", ovs) and not given("hid", ovs)
    assert typed("hidden", ovs) == "hidden=12"  # the last one wins, as in Hydra
    assert not given("hidden")  # outside a Hydra job: nothing was typed


@pytest.mark.parametrize("ovs, want", [
    (["task=detect", "hidden=10"], [f"hidden=10 has no effect {DETECT}"]),
    (["task=detect", "extractor=paper", "reject.precision=0.9"],
     [f"extractor=paper reject.precision=0.9 have no effect {DETECT}"]),
    (["task=detect", "optim.steps=5", "seed=3"], []),  # heatnet reads those
    (["hidden=10", "extractor=paper", "preprocess=center"], []),  # the MLP on crops reads them
])
def test_train_notes(ovs, want):
    assert notes("train", compose_cfg("train", ovs), ovs) == want


def test_extract_notes():
    ovs = ["debug_image=4"]
    assert notes("extract", compose_cfg("extract", ovs), ovs) == [
        "debug_image=4 has no effect without debug=true (no stage pictures are saved)"]
    ovs = ["debug_image=4", "debug=true"]
    assert notes("extract", compose_cfg("extract", ovs), ovs) == []

