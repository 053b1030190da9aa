"""predictor_from (pickplace/runtime/load.py): a setting the export ignores is said in one note on
stderr, by predict and deploy alike; a setting that is used, or left at its default, is not.

The exports are real (model.onnx + pickplace.json written by pickplace.export's own code) but
untrained: which settings an export reads does not depend on its weights, and training one takes
half a minute.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from omegaconf import OmegaConf

from pickplace.runtime.load import detections_unused, predictor_from, unused
from tests.conftest import compose_cfg, run_module, untrained_exports


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    """{"mlp": a classify export, "heatnet": a task=detect export}, both untrained."""
    return untrained_exports(tmp_path_factory.mktemp("exports"))


@pytest.fixture(scope="module")
def image(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("img") / "one.png"
    im = np.full((120, 160, 3), 255, np.uint8)
    cv2.rectangle(im, (50, 50), (90, 70), (20, 20, 20), -1)
    cv2.imwrite(str(p), im)
    return p


def _cfg(command: str, overrides: list[str]):
    cfg = compose_cfg(command, overrides)
    return OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])


@pytest.mark.parametrize("command", ["predict", "deploy"])
def test_an_extractor_with_a_learned_detector_is_said(exports, command, capsys):
    w = exports["heatnet"]
    pred = predictor_from(_cfg(command, [f"weights={w}", "extractor=paper"]))
    assert pred.bundle.task == "detect"
    assert capsys.readouterr().err.splitlines() == [
        f"{command}: note: extractor=paper has no effect: weights={w} is a learned detector "
        "(it finds its own boxes)"]


def test_what_an_export_uses_or_the_defaults_are_not_noted(exports):
    heat, mlp = str(exports["heatnet"]), str(exports["mlp"])
    for weights, extra in ((heat, []), (heat, ["reject.threshold=0.4"]),
                           (mlp, ["extractor=paper", "reject.threshold=0.4"]),
                           (mlp, ["reject.enabled=false"])):
        cfg = _cfg("predict", [f"weights={weights}", *extra])
        assert unused(cfg, weights == heat) == [], (weights, extra)


def test_a_threshold_with_the_reject_off_is_said():
    cfg = _cfg("predict", ["weights=W", "reject.enabled=false", "reject.threshold=0.4"])
    assert unused(cfg, detect=False) == [
        "reject.threshold=0.4 has no effect with reject.enabled=false (the plain argmax)"]
    # a heatnet export without a classifier has no reject to turn off; the threshold is its
    # peak threshold then, and is used
    assert unused(cfg, detect=True) == [
        "reject.enabled=false has no effect: weights=W is a learned detector without "
        "classifier= (no reject: each peak is its heat's class)"]
    with_clf = _cfg("predict", ["weights=W", "classifier=C", "reject.enabled=false",
                                "reject.threshold=0.4"])
    assert unused(with_clf, detect=True) == [
        "reject.threshold=0.4 has no effect with reject.enabled=false (the plain argmax)"]


def test_predict_says_it_once_and_still_runs(exports, image, tmp_path):
    w, out = exports["heatnet"], tmp_path / "d.jsonl"
    r = run_module("pickplace.predict", f"weights={w}", f"source={image}", "extractor=paper",
                   "split=val", f"out={out}", timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == [
        f"predict: note: extractor=paper has no effect: weights={w} is a learned detector "
        "(it finds its own boxes)",
        f"predict: note: split=val has no effect: source={image} is no YOLO dataset root "
        "(no data.yaml)"]
    assert out.is_file()


def test_predict_says_an_extractor_is_unused_with_label_boxes(exports, tmp_path):
    from pickplace.data.synth import SynthConfig, build, write

    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=1, n_scene_objects=3,
                      distractors_per_scene=0, touch_share=0.0)
    root = write(cfg, build(cfg), tmp_path / "ds")
    for extra, want in ((["extractor=robust"], [
            "predict: note: extractor=robust has no effect with detector=labels (the label "
            "boxes are classified)"]), ([], [])):
        r = run_module("pickplace.predict", f"weights={exports['mlp']}", f"source={root}",
                       "detector=labels", *extra, f"out={tmp_path}/d.jsonl", timeout=120)
        assert r.returncode == 0, r.stderr
        assert r.stderr.splitlines() == want


def test_a_detections_file_runs_no_model_so_its_settings_are_said():
    cfg = _cfg("deploy", ["source=d.jsonl", "weights=W", "extractor=paper",
                          "reject.enabled=false"])
    assert detections_unused(cfg) == [
        "weights=W extractor=paper reject.enabled=false have no effect: source=d.jsonl holds "
        "detections already (no model runs)"]
    assert detections_unused(_cfg("deploy", ["source=d.jsonl"])) == []
    assert detections_unused(_cfg("deploy", ["source=0", "weights=W"])) == []
