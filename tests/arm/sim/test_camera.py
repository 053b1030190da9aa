"""The sim camera: a scene re-rendered without the parts taken, and the passes it drives."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from pickplace.arm.planner import Transform, body_yaw_arm
from pickplace.arm.sim.camera import Camera, poses_in_image, still_in_place
from pickplace.arm.sim.process import scene_objects
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.synth.generate import config_dict, config_from_dict, scene_layout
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


def test_capture_at_draws_a_moved_part_where_it_lies_now(ds):
    """The physics world's look: every part at its own pose gives the stored frame (to
    rounding); part 0 moved 3 cm right and turned shows there, its old place bare."""
    image = ds / "images" / "scenes" / "scene_001.jpg"
    cam = Camera.for_image(image)
    objs = json.loads((ds / "meta" / "scenes.json").read_text())["images"][1]["objects"]
    lay = scene_layout(cam.cfg, cam.counts[1], cam.seeds[1])
    s = cam.cfg.look.px_per_cm
    poses = {k: (p.cx / s, p.cy / s, float(np.degrees(p.angle))) for k, p in enumerate(lay.parts)}
    stored = cv2.imread(str(image)).astype(int)
    same = cam.capture_at(poses).astype(int)
    assert np.abs(same - stored).max() <= 8 and (same == stored).mean() > 0.95
    x, y, w, h = objs[0]["bbox"]
    free = next(dx for dx in (3.0, -3.0, 0.0) if all(
        abs(poses[0][0] + dx - c[0]) > 1.2 or abs(poses[0][1] - c[1]) > 1.2
        for c in (poses[k][:2] for k in range(1, len(objs)))))
    moved = dict(poses)
    moved[0] = (poses[0][0] + free, poses[0][1], poses[0][2] + 90.0)
    img = cam.capture_at(moved).astype(int)
    nx = x + int(round(free * s))
    assert img[y:y + h, x:x + w].mean() > stored[y:y + h, x:x + w].mean() + 10  # bare now
    assert img[y:y + h, nx:nx + w].mean() < stored[y:y + h, nx:nx + w].mean() - 10  # it's here
    off = dict(poses)
    off[0] = (-10.0, -10.0, 0.0)  # pushed off the workspace: out of the picture, no error
    assert cam.capture_at(off).shape == stored.shape
    r = lay.parts[0].length / 2 / s
    for edge in ((-r - 0.05, 5.0), (5.0, -r - 0.05), (30.0 + r + 0.05, 5.0)):
        off[0] = (*edge, 0.0)  # just over an edge: leads in view, no body (a make cell crash)
        assert cam.capture_at(off).shape == stored.shape


def test_poses_in_image_inverts_the_transform_that_placed_the_parts():
    tr = Transform((-150.0, 120.0), 30.0, 10.0, True)
    centers = [[5.0, 4.0], [12.0, 9.0], [20.0, 15.0]]
    truth = [{"label": "RES", "center_cm": c, "angle_deg": 10.0 * k}
             for k, c in enumerate(centers)]
    scene = {"objects": scene_objects(truth, tr, 2.0, "s")}
    moved = [*tr.apply([6.0, 4.5])]
    state = {"objects": [
        {"id": "s#0", "where": "table", "xyz": [*moved, 1.2],
         "body_yaw": body_yaw_arm(40.0, tr)},
        {"id": "s#1", "where": "bin:RES", "xyz": [250.0, 80.0, 1.0], "body_yaw": 0.0},
        {"id": "s#2", "where": "table", "xyz": scene["objects"][2]["xyz"],
         "body_yaw": scene["objects"][2]["body_yaw"]}]}
    got = poses_in_image(state, scene, "s", centers)
    assert set(got) == {0, 2}  # the one in a bin is not drawn
    assert got[0][:2] == pytest.approx((6.0, 4.5), abs=1e-6)
    assert got[0][2] % 180 == pytest.approx(40.0, abs=1e-6)
    assert got[2][:2] == pytest.approx(tuple(centers[2]), abs=1e-6)
    assert got[2][2] % 180 == pytest.approx(20.0, abs=1e-6)
