"""The sim camera: a scene re-rendered without the parts taken, and the passes it drives."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from pickplace.arm.sim.camera import Camera, still_in_place
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.synth.generate import config_dict, config_from_dict
from tests.conftest import run_module, tiny_export


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    """Training photos, and a scene where most parts touch another (merged blobs hide parts)."""
    cfg = SynthConfig(n_train=40, n_scenes=2, n_scene_objects=24, touch_share=0.6,
                      n_train_other=0, distractors_per_scene=0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("cam") / "ds")


def test_config_round_trips_through_meta(ds):
    meta = json.loads((ds / "meta" / "scenes.json").read_text())
    cfg = config_from_dict(meta["config"])
    assert cfg == SynthConfig(n_train=40, n_scenes=2, n_scene_objects=24, touch_share=0.6,
                              n_train_other=0, distractors_per_scene=0)
    assert config_dict(cfg) == meta["config"]


def test_capture_of_every_part_is_the_stored_frame_and_a_taken_part_is_gone(ds):
    image = ds / "images" / "scenes" / "scene_001.jpg"
    cam = Camera.for_image(image)
    objs = json.loads((ds / "meta" / "scenes.json").read_text())["images"][1]["objects"]
    assert cam is not None and cam.n_objects == len(objs)
    stored = cv2.imread(str(image))
    assert np.array_equal(cam.capture(list(range(len(objs)))), stored)  # bit for bit
    after = cam.capture(list(range(1, len(objs))))  # part 0 taken away
    x, y, w, h = objs[0]["bbox"]
    diff = np.abs(after.astype(int) - stored.astype(int)).max(axis=2)
    assert diff[y:y + h, x:x + w].mean() > 20  # where it lay, the sheet shows
    assert after[y:y + h, x:x + w].mean() > stored[y:y + h, x:x + w].mean()
    assert (diff == 0).mean() > 0.9  # elsewhere the frame is untouched (same light and noise)


def test_no_camera_for_frames_it_cannot_render(ds, tmp_path):
    assert Camera.for_image(ds / "images" / "train" / "train_0000.jpg") is None  # not a scene
    assert Camera.for_image(tmp_path / "photo.jpg") is None  # no meta beside it
    meta = json.loads((ds / "meta" / "scenes.json").read_text())
    del meta["config"]  # a dataset written before scenes could be re-rendered
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "scenes.json").write_text(json.dumps(meta))
    (tmp_path / "images" / "scenes").mkdir(parents=True)
    assert Camera.for_image(tmp_path / "images" / "scenes" / "scene_000.jpg") is None


def test_still_in_place_tells_taken_kept_and_moved_parts():
    scene = {"objects": [{"id": f"s#{k}", "xyz": [10.0 * k, 0.0, 2.0]} for k in range(4)]}
    state = {"objects": [
        {"id": "s#0", "where": "bin:CAP", "xyz": [-250, 80, 2]},
        {"id": "s#1", "where": "table", "xyz": [10.0, 0.0, 2.0]},
        {"id": "s#2", "where": "table", "xyz": [55.0, 5.0, 2.0]},  # dropped off its place
        {"id": "s#3", "where": "table", "xyz": [30.0, 0.0, 2.0]},
    ]}
    assert still_in_place(state, scene, "s") == ([1, 3], ["s#2"])


def test_deploy_looks_again_and_sorts_what_the_first_look_missed(ds, tmp_path):
    tiny_export(ds, tmp_path)
    image = ds / "images" / "scenes" / "scene_000.jpg"
    got = {}
    for passes in (1, 3):
        out = tmp_path / f"p{passes}"
        r = run_module("pickplace.deploy", f"weights={tmp_path}/exp", f"source={image}",
                       f"out={out}", f"passes={passes}")
        assert r.returncode == 0, r.stderr
        state = json.loads((out / "sim" / "scene_000.state.json").read_text())
        got[passes] = (sum(o["where"] != "table" for o in state["objects"]), r.stdout)
    moved1, out1 = got[1]
    moved3, out3 = got[3]
    assert "pass 2" not in out1 and "pass 2: looking again" in out3
    assert moved3 > moved1  # the second look found parts the first one could not
    lines = (tmp_path / "p3" / "journal.jsonl").read_text().splitlines()
    jobs = {e["job"] for e in map(json.loads, lines) if e["event"] == "pick"}
    assert len(jobs) >= 2  # each look is its own journalled job
