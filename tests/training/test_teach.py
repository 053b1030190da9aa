"""Teaching heatnet a new class: the run it starts from (task.init) and the OTHER boxes of data
that never named the new class (unsure: taught nothing of it inside them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from pickplace.errors import UserError
from pickplace.models.heatnet import PRIOR, HeatNet
from pickplace.training.detect import make_net, start_from
from pickplace.training.detect_data import load_frames
from pickplace.vision.heatmap import build_targets
from tests.conftest import compose_cfg, run_module

SMALL = ["look=tray", "look.image_px=[320,192]", "look.scale_px_per_cm=[18,22]",
         "look.tray_cm=[14,16]", "look.train_objects=[4,6]", "n_scenes=0",
         "n_scene_objects=0", "look.tilt_deg=0"]
NET = ["model.channels=[4,8,8,8]", "model.blocks=0"]


@pytest.fixture(scope="module")
def two_sets(tmp_path_factory) -> dict[str, Path]:
    """A tray set that names CAP, RES, OTHER (its diodes are OTHER) and a set of diodes only
    that names DIODE and OTHER, as the studio's Capture makes one."""
    w = tmp_path_factory.mktemp("teach")
    r = run_module("pickplace.data.synth", *SMALL, f"out={w}/tray", "n_train=3",
                   "distractors_per_scene=4")
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.data.synth", *SMALL, f"out={w}/new", "n_train=2",
                   "look.classes={DIODE:[diode]}", "look.kinds={diode:1}", "seed=3")
    assert r.returncode == 0, r.stderr
    return {"tray": w / "tray", "new": w / "new", "w": w}


def _cfg(sets, *extra):
    return compose_cfg("train", [
        "task=detect", "+experiment=teach", "~data.sets.real", "data.classes=[CAP,RES,DIODE]",
        f"data.sets.tray.root={sets['tray']}", f"data.sets.new.root={sets['new']}",
        "data.sets.new.audit=null", "data.sets.new.px_per_cm=20", "task.init=unused", *NET,
        *extra])


def test_other_boxes_of_data_that_never_named_the_class_are_unsure_of_it(two_sets):
    train, _ = load_frames(_cfg(two_sets), log=None)
    tray = [f for f in train if f.set == "tray"]
    new = [f for f in train if f.set == "new"]
    assert tray and new
    for f in tray:
        # every part boxed (it names OTHER): DIODE is taught absent outside the OTHER boxes
        assert f.labelled.tolist() == [True, True, True, True]
        other = f.unsure.any(1)
        assert other.sum() == 4  # its four distractors, now no peak of any channel
        assert (f.cls[other] == -1).all() and set(f.cls[~other].tolist()) <= {0, 1}
        assert f.unsure[other].tolist() == [[False, False, True, True]] * 4
    for f in new:
        # names DIODE and OTHER only: CAP and RES are absent too, every part is a DIODE peak
        assert f.labelled.tolist() == [True, True, True, True]
        assert set(f.cls.tolist()) == {2} and not f.unsure.any()
    # inside an unsure box the DIODE and OTHER channels learn nothing; elsewhere all is kept
    f = tray[0]
    t = build_targets(f.image.shape[:2], f.boxes, f.cls, f.angles, f.labelled, 4, 0.54,
                      unsure=f.unsure)
    x, y, bw, bh = f.boxes[f.unsure.any(1)][0]
    cx, cy = int((x + bw / 2) // 4), int((y + bh / 2) // 4)
    assert t.keep[:2, cy, cx].tolist() == [1.0, 1.0] and t.keep[2:, cy, cx].tolist() == [0, 0]
    assert t.keep[:2].min() == 1.0 and 0 < t.keep[2:].mean() < 1


def test_a_dataset_whose_classes_are_all_trained_has_nothing_unsure(two_sets):
    cfg = compose_cfg("train", ["task=detect", "data=tray", f"data.root={two_sets['tray']}", *NET])
    train, _ = load_frames(cfg, log=None)
    assert all(f.unsure is None and f.labelled.all() for f in train)
    assert any((f.cls == 2).any() for f in train)  # OTHER peaks, as before


@pytest.mark.parametrize("init_new", ["other", "fresh"])
def test_start_from_keeps_every_channel_it_had_and_starts_the_new_one(two_sets, tmp_path,
                                                                     init_new):
    torch.manual_seed(1)
    old = HeatNet(3, (4, 8, 8, 8), 0)
    cfg = _cfg(two_sets, f"task.init={tmp_path}", f"task.init_new={init_new}")
    ck = {"task": "detect", "classes": ["CAP", "RES"], "channels": ["CAP", "RES", "OTHER"],
          "state_dict": old.state_dict(),
          "config": {"model": {"channels": [4, 8, 8, 8], "blocks": 0, "px_per_cm": 20.0}}}
    torch.save(ck, tmp_path / "model.pt")
    net = make_net(cfg, 4)
    line = start_from(cfg, net, ["CAP", "RES", "DIODE", "OTHER"])
    how = "from OTHER" if init_new == "other" else "fresh"
    assert line.endswith(f"(channels CAP, RES, OTHER); new: DIODE ({how})")
    w, b, ow, ob = net.head.weight, net.head.bias, old.head.weight, old.head.bias
    for new_i, old_i in ((0, 0), (1, 1), (3, 2)):
        assert torch.equal(w[new_i], ow[old_i]) and b[new_i] == ob[old_i]
    assert torch.equal(w[4:], ow[3:]) and torch.equal(b[4:], ob[3:])  # the regressions
    if init_new == "other":  # the part it knew as neither class
        assert torch.equal(w[2], ow[2]) and b[2] == ob[2]
    else:  # a fresh head's prior
        assert b[2].item() == pytest.approx(-np.log((1 - PRIOR) / PRIOR))
        assert not torch.equal(w[2], ow[2])
    assert torch.equal(net.stem[0][0].weight, old.stem[0][0].weight)


KEYS = {"state_dict": {}, "classes": ["CAP", "RES"]}  # what checkpoint.load asks of any file


@pytest.mark.parametrize("init, ck, says", [
    ("missing", None, "no model.pt there"),
    ("dir", {"task": "classify", **KEYS}, "not a task=detect run"),
    ("dir", {"task": "detect", **KEYS, "config": {"model": {"channels": [8, 8, 8, 8],
                                                            "blocks": 0, "px_per_cm": 20.0}}},
     "its model.channels=[8, 8, 8, 8] but this run's is [4, 8, 8, 8]"),
    ("dir", {"task": "detect", **KEYS, "config": {"model": {"channels": [4, 8, 8, 8],
                                                            "blocks": 0, "px_per_cm": 20.0}}},
     "a checkpoint without heatnet's weights"),
    ("dir", {"task": "detect", **KEYS, "version": 99}, "newer than this pickplace reads"),
    ("dir", {"task": "detect"}, "not a pickplace checkpoint"),
])
def test_a_bad_run_to_start_from_is_one_line(two_sets, tmp_path, init, ck, says):
    if ck is not None:
        torch.save(ck, tmp_path / "model.pt")
    where = tmp_path if init == "dir" else tmp_path / "nowhere"
    cfg = _cfg(two_sets, f"task.init={where}")
    with pytest.raises(UserError, match=says.replace("[", r"\[").replace("]", r"\]")):
        start_from(cfg, make_net(cfg, 4), ["CAP", "RES", "DIODE", "OTHER"])
