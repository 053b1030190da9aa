"""The cell's camera owns the workspace (arm/workspace.py): a synthetic still's own meta (its
scale, or a framed frame's homography) places each detection in cm, not the export's scale;
the choice is said in one line, and a model trained far from the cell's scale is noted."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pickplace.arm.workspace import CellWorkspace, given, scale_note, scene_workspace
from pickplace.data.synth import build, write
from pickplace.data.synth.settings import look_config
from pickplace.runtime.bundle import load_bundle
from pickplace.runtime.predictor import Predictor
from pickplace.vision.locate import cm_to_frame, frame_to_cm
from tests.conftest import compose_cfg, run_module, untrained_exports


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("ws")
    plain = look_config("paper", ["n_train=2", "n_train_other=0", "n_scenes=2",
                                  "n_scene_objects=16"])
    framed = look_config("paper", ["n_train=2", "n_train_other=0", "n_scenes=2",
                                   "n_scene_objects=16", "markers=true"])
    small = look_config("paper", ["n_train=2", "n_train_other=0", "n_scenes=1",
                                  "n_scene_objects=8", "px_per_cm=20"])  # a coarser camera
    return {"plain": write(plain, build(plain), base / "plain"),
            "small": write(small, build(small), base / "small"),
            "framed": write(framed, build(framed), base / "framed"),
            "exports": untrained_exports(base / "exports")}


def objects(root):
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    return [(root / "images" / "scenes" / im["file"], im["objects"], (im["height"], im["width"], 3))
            for im in meta["images"]]


@pytest.mark.parametrize("kind", ["plain", "framed"])
def test_a_scene_meta_gives_each_part_its_cm(sets, kind):
    for image, objs, shape in objects(sets[kind]):
        ws = scene_workspace(image)
        assert ws is not None and (ws.calibration is not None) == (kind == "framed")
        for o in objs:
            cm = frame_to_cm(ws, shape, o["center_px"])
            assert np.allclose(cm, o["center_cm"], atol=0.01), (o, cm)
            # and back: where the live view draws the tool
            assert np.allclose(cm_to_frame(ws, shape, o["center_cm"]), o["center_px"], atol=0.2)


def test_not_a_synthetic_still_has_none(tmp_path):
    (tmp_path / "a.jpg").write_bytes(b"")
    assert scene_workspace(tmp_path / "a.jpg") is None


def test_the_cell_places_parts_by_the_scene_not_the_export(sets, capsys):
    """The untrained export finds blobs (its extractor) wherever they are; their cm are right
    only by the framed frame's own homography."""
    from pickplace.vision.image import read_image

    pred = Predictor(load_bundle(sets["exports"]["mlp"]))
    image, objs, _ = objects(sets["framed"])[0]
    bgr = read_image(image)
    truth = np.array([o["center_cm"] for o in objs])

    def worst(dets):  # each part's distance to the detection nearest it, the worst, in cm
        cm = np.array([d["center_cm"] for d in dets])
        return max(np.linalg.norm(cm - t, axis=1).min() for t in truth)

    off = worst(pred.frame(bgr))  # the export's scale: the frame's origin taken for the sheet's
    cw = CellWorkspace(pred, chosen=False, sim=True)
    cw.look(str(image), stream=False)
    assert worst(pred.frame(bgr)) < 0.15 < 1.0 < off
    said = capsys.readouterr().out
    assert said.count("deploy: workspace: each synthetic scene's own") == 1
    cw.look(str(image), stream=False)  # said once a run
    assert "workspace" not in capsys.readouterr().out
    # a stream (or a real arm) has no scene meta: the export's, said as a guess
    cw.look(str(image), stream=True)
    assert "no calibration given: the export's" in capsys.readouterr().out
    assert abs(worst(pred.frame(bgr)) - off) < 1e-6


def test_a_chosen_workspace_is_kept():
    cfg = compose_cfg("deploy")
    assert not given(cfg.workspace)
    assert given(compose_cfg("deploy", ["workspace=default"]).workspace)
    assert given(compose_cfg("deploy", ["workspace.calibration=x.json"]).workspace)


def test_a_scale_far_from_the_models_is_noted():
    assert scale_note(37.8, 40.0) is None
    note = scale_note(20.0, 37.8)
    assert note.startswith("note: the model was trained on frames of 20.00 px/cm, this cell's "
                           "are 37.80 px/cm (x1.89): parts look bigger")
    assert "smaller" in scale_note(40.0, 20.0)


def test_deploy_says_which_workspace_it_uses(sets, tmp_path):
    heat = f"weights={sets['exports']['heatnet']}"  # its training frames: 40 px/cm (real photos)
    image, _, _ = objects(sets["plain"])[0]
    r = run_module("pickplace.deploy", heat, f"source={image}", "dry_run=true", f"out={tmp_path}")
    assert r.returncode == 0, r.stderr
    assert ("deploy: workspace: each synthetic scene's own (its meta: 37.80 px/cm); the export's "
            "40.00 px/cm is the model's input scale only") in r.stdout
    assert "note:" not in r.stdout  # 37.8 against 40: near enough
    r = run_module("pickplace.deploy", heat, f"source={image}", "dry_run=true", f"out={tmp_path}",
                   "workspace=default")
    assert r.returncode == 0, r.stderr
    assert "deploy: workspace: 37.80 px/cm, as given" in r.stdout
    image, _, _ = objects(sets["small"])[0]
    r = run_module("pickplace.deploy", heat, f"source={image}", "dry_run=true", f"out={tmp_path}")
    assert r.returncode == 0, r.stderr
    assert ("deploy: note: the model was trained on frames of 40.00 px/cm, this cell's are "
            "20.00 px/cm (x0.50): parts look smaller") in r.stdout


@pytest.mark.parametrize("mirror", [False, True])
def test_the_transform_inverts(mirror):
    from pickplace.arm.planner import Transform

    t = Transform((-150.0, 120.0), 33.0, 9.5, mirror)
    for ws in ((0.0, 0.0), (12.3, 4.5), (30.0, 20.0)):
        assert t.to_ws(t.apply(ws)) == pytest.approx(ws)
