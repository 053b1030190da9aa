"""look.classes and look.kinds: the generator names its own classes and draws chosen kinds."""

from __future__ import annotations

from collections import Counter

import pytest

from pickplace.data.synth import build, generate
from pickplace.data.synth.settings import config_from
from pickplace.errors import UserError
from tests.conftest import compose_cfg

DIODE = "look.classes={CAP:[electrolytic_lying,electrolytic_standing,ceramic],RES:[resistor]," \
        "DIODE:[diode]}"


def _objs(cfg) -> Counter:
    return Counter((o["label"], o["class_id"], o["kind"]) for items in build(cfg).values()
                   for _, _, rec, _ in items for o in rec["objects"])


@pytest.mark.parametrize("look", ["paper", "tray"])
def test_named_classes_label_each_kind_and_the_rest_are_other(look):
    small = ["n_train=4", "n_train_other=2", "n_scenes=2", "n_scene_objects=12",
             "distractors_per_scene=6"]
    base = config_from(compose_cfg("synth", [f"look={look}", *small]))
    cfg = config_from(compose_cfg("synth", [f"look={look}", *small, DIODE]))
    assert cfg.names == ["CAP", "RES", "DIODE", "OTHER"]
    got = _objs(cfg)
    ids = {lab: cid for lab, cid, _ in got}
    assert ids == {"CAP": 0, "RES": 1, "DIODE": 2, "OTHER": 3}
    assert {k for lab, _, k in got if lab == "DIODE"} == {"diode"}
    assert {k for lab, _, k in got if lab == "OTHER"} == {"transistor"}
    # the same parts where they were: naming classes changes the labels only
    was = _objs(base)
    assert sum(was.values()) == sum(got.values())
    assert Counter(k for (_, _, k), n in was.items() for _ in range(n)) == \
        Counter(k for (_, _, k), n in got.items() for _ in range(n))


def test_kinds_draw_only_those_and_meta_keeps_both_settings(tmp_path):
    cfg = config_from(compose_cfg("synth", ["look=tray", "n_train=2", "n_scenes=0",
                                             "n_scene_objects=0", DIODE, "look.kinds={diode:1}"]))
    splits = build(cfg)
    assert {o["kind"] for _, _, r, _ in splits["train"] for o in r["objects"]} == {"diode"}
    out = generate.write(cfg, splits, tmp_path / "d")
    meta = (out / "meta" / "train.json").read_text()
    back = generate.config_from_dict(__import__("json").loads(meta)["config"])
    assert back == cfg
    assert "names:\n  0: CAP\n  1: RES\n  2: DIODE\n  3: OTHER" in (out / "data.yaml").read_text()


def test_defaults_leave_meta_as_it_was():
    d = generate.config_dict(config_from(compose_cfg("synth", [])))
    assert "classes" not in d["look"] and "kinds" not in d["look"]


@pytest.mark.parametrize("bad, says", [
    ("look.classes={CAP:[dode]}", "look.classes.CAP: 'dode' is not a part kind"),
    ("look.classes={OTHER:[diode]}", "look.classes: 'OTHER' is not a class name"),
    ("look.classes={A:[diode],B:[diode]}", "look.classes: diode is in both A and B"),
    ("look.kinds={diode:0}", "look.kinds: give one kind a share above 0"),
    ("look.kinds={led:1}", "look.kinds: 'led' is not a part kind"),
])
def test_bad_classes_and_kinds_are_one_line(bad, says):
    with pytest.raises(UserError, match=says.replace("(", r"\(")):
        config_from(compose_cfg("synth", ["look=tray", bad]))
