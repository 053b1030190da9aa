"""Three classes end to end: a generator that names DIODE, a classifier of CAP, RES and DIODE,
its export, predict, evaluate per class, and deploy sorting a scene into three bins on the sim."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import run_module

CLASSES = "data.classes=[CAP,RES,DIODE]"
MAP = "look.classes={CAP:[electrolytic_lying,electrolytic_standing,ceramic],RES:[resistor]," \
      "DIODE:[diode]}"
DIODE_BIN = "+arm.bins.DIODE=[0.0,150.0,40.0]"


@pytest.fixture(scope="module")
def three(tmp_path_factory) -> dict[str, Path]:
    """A paper-look dataset with DIODE (the OTHER photos' diodes), and an MLP export of it."""
    w = tmp_path_factory.mktemp("three")
    r = run_module("pickplace.data.synth", f"out={w}/data", "n_train=200", "n_train_other=300",
                   "n_scenes=3", "n_scene_objects=30", "distractors_per_scene=6", MAP)
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.train", f"data.root={w}/data", CLASSES, f"hydra.run.dir={w}/run",
                   f"cache_dir={w}/cache", "data.crops=labels", "data.negatives=false",
                   "optim.iters=3000", "optim.passes=1", "folds=2", "progress=false",
                   "preprocess=center")  # a diode's size tells it from a capacitor's
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.export", f"run={w}/run", f"out={w}/exp")
    assert r.returncode == 0, r.stderr
    return {"w": w, "data": w / "data", "exp": w / "exp"}


def test_the_export_knows_three_classes_and_evaluate_scores_each(three):
    meta = json.loads((three["exp"] / "pickplace.json").read_text())
    assert meta["classes"] == ["CAP", "RES", "DIODE"]
    pred = three["w"] / "pred.jsonl"
    r = run_module("pickplace.predict", f"weights={three['exp']}", f"source={three['data']}",
                   "split=scenes", f"out={pred}", "reject.enabled=false")
    assert r.returncode == 0, r.stderr
    labels = {d["label"] for line in pred.read_text().splitlines()
              for d in json.loads(line)["detections"]}
    assert "DIODE" in labels
    r = run_module("pickplace.evaluate", f"predictions={pred}", f"source={three['data']}",
                   "split=scenes", "classes=[CAP,RES,DIODE]", f"out={three['w']}/ev")
    assert r.returncode == 0, r.stderr
    per = json.loads((three["w"] / "ev" / "metrics.json").read_text())["per_class"]
    assert set(per) == {"CAP", "RES", "DIODE"}
    # a small MLP on a few hundred photos: not the point here, but each class is learnt
    assert per["DIODE"]["objects"] == 11 and per["DIODE"]["correct"] >= 6
    assert min(per[c]["recall"] for c in ("CAP", "RES")) > 0.75


def _scene(three) -> Path:
    return three["data"] / "images" / "scenes" / "scene_000.jpg"


def test_deploy_sorts_a_scene_into_three_bins_on_the_sim(three):
    out = three["w"] / "sort3"
    r = run_module("pickplace.deploy", f"weights={three['exp']}", f"source={_scene(three)}",
                   "arm=sim", f"out={out}", DIODE_BIN, "reject.enabled=false")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert {k for k, v in s["picks_by_label"].items() if v} == {"CAP", "RES", "DIODE"}
    right = [line for line in r.stdout.splitlines() if "sim final state" in line]
    assert right and all(f"'bin:{c}'" in right[0] for c in ("CAP", "RES", "DIODE")), right
    assert s["sim_right_share"] >= 0.6, r.stdout
    assert "DIODE has no bin" not in r.stdout


def test_a_class_with_no_bin_is_said_and_left_on_the_table(three):
    out = three["w"] / "sort2"
    r = run_module("pickplace.deploy", f"weights={three['exp']}", f"source={_scene(three)}",
                   "arm=sim", f"out={out}", "reject.enabled=false", "passes=1")
    assert r.returncode == 0, r.stderr
    assert "deploy: DIODE has no bin in arm.bins: its parts are left on the table" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert "DIODE" not in s["picks_by_label"] and s["left_by_label"].get("DIODE", 0) > 0


def test_a_bin_for_a_class_the_model_does_not_know_is_one_line(three):
    r = run_module("pickplace.deploy", "arm=sim", "+arm.bins.LED=[0.0,150.0,40.0]",
                   f"weights={three['exp']}", f"source={_scene(three)}", f"out={three['w']}/bad")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "deploy: error: arm.bins.LED: the model does not know LED (its classes: CAP, RES, DIODE; "
        "OTHER is the rest)"]


def test_a_class_the_data_does_not_have_is_one_line(three):
    r = run_module("pickplace.train", f"data.root={three['data']}", "data.classes=[CAP,RES,LED]",
                   f"hydra.run.dir={three['w']}/badrun", f"cache_dir={three['w']}/cache",
                   "data.crops=labels", "data.negatives=false", "progress=false")
    assert r.returncode == 2
    assert r.stderr.strip().startswith("train: error: data.classes: no training crop of LED")
    assert len(r.stderr.strip().splitlines()) == 1
