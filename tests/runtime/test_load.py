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
from tests.conftest import compose_cfg, run_module


def _train_config(overrides: list[str]) -> dict:
    cfg = compose_cfg("train", overrides)
    return OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]),
                                  resolve=True)


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    """{"mlp": a classify export, "heatnet": a task=detect export}, both untrained."""
    import torch

    from pickplace.export import export
    from pickplace.models import MLP
    from pickplace.models.heatnet import HeatNet
    from pickplace.training.detect_export import export_detector

    base = tmp_path_factory.mktemp("exports")
    torch.manual_seed(0)
    cfg = _train_config([])
    size, classes = int(cfg["preprocess"]["size"]), list(cfg["data"]["classes"])
    ck = {"model": "mlp", "state_dict": MLP(size * size, 5, len(classes)).state_dict(),
          "hidden": 5, "input_size": size, "preprocess": dict(cfg["preprocess"]),
          "classes": classes, "thresholds": {c: 0.5 for c in classes}, "config": cfg,
          "metrics": {"cv_accuracy_mean": 0.5}}
    (base / "run").mkdir()
    torch.save(ck, base / "run" / "model.pt")
    mlp = export(base / "run", base / "mlp")
    dcfg = _train_config(["task=detect", "model.channels=[4,8,8,8]", "model.blocks=0"])
    dk = {"state_dict": HeatNet(2, (4, 8, 8, 8), 0).state_dict(), "classes": ["CAP", "RES"],
          "config": dcfg, "px_per_cm": 20.0, "thresholds": {"CAP": 0.3, "RES": 0.3},
          "metrics": {"steps": 0, "held_out": None, "train_seconds": 0.0}}
    heat = export_detector(dk, base / "run", base / "heatnet", 17, None)
    return {"mlp": mlp, "heatnet": heat}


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
