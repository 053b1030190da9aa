"""look=tray with `markers=true`: the four markers on labels over the tray plane, in the scenes.

Frames are small (640 x 360 at 18-22 px/cm, a 20 x 11 cm workspace, 2.5 cm markers).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pickplace.data.synth import build
from pickplace.data.synth.camera import apply
from pickplace.data.synth.settings import config_from
from pickplace.vision.calibration import IDS, apply_homography, detect_markers, fit_calibration
from tests.conftest import compose_cfg, run_module

MARKED = ["look=tray", "look.image_px=[640,360]", "look.scale_px_per_cm=[18,22]",
          "look.tray_cm=[18,22]", "n_train=2", "n_scenes=3", "n_scene_objects=24",
          "markers=true", "workspace_cm=[20,11]", "marker_cm=2.5", "seed=2",
          "look.motion_blur_share=0"]  # calibrate on a still frame: a smear blurs the corners


@pytest.fixture(scope="module")
def marked():
    cfg = config_from(compose_cfg("synth", MARKED))
    return cfg, build(cfg)


def _decode(img: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(img, np.uint8), cv2.IMREAD_COLOR)


def test_every_scene_calibrates_and_the_true_centres_map_to_their_cm(marked):
    _, splits = marked
    for _, img, rec, _ in splits["scenes"]:
        found = detect_markers(_decode(img), "aruco_4x4_50")
        assert sorted(found) == list(IDS), rec["file"]
        cal = fit_calibration(found, (640, 360), (20.0, 11.0), 2.5)
        assert cal.error_mm[1] < 1.0, cal.error_mm
        px = np.array([o["center_px"] for o in rec["objects"]]) - 0.5  # ArUco: centre at i
        cm = np.array([o["center_cm"] for o in rec["objects"]])
        err = np.linalg.norm(apply_homography(cal.px_to_cm, px) - cm, axis=1)
        assert err.max() < 0.1, (rec["file"], err.max())
        # center_cm is in the marked workspace's cm, and the record maps it to center_px.
        h = np.array(rec["cm_to_px"])
        u, v = apply(h, cm[:, 0], cm[:, 1])
        assert np.allclose(np.stack([u, v], 1), px + 0.5, atol=1e-3)
    # Training frames stay as they were: no markers.
    assert all(detect_markers(_decode(img), "aruco_4x4_50") == {}
               for _, img, _, _ in splits["train"])


def test_parts_keep_off_the_marker_labels(marked):
    cfg, splits = marked
    squares = cfg.marker_spec.squares_cm(0.3)
    for _, _, rec, _ in splits["scenes"]:
        to_cm = np.linalg.inv(np.array(rec["cm_to_px"]))
        for o in rec["objects"]:
            x, y, bw, bh = o["bbox"]
            c = apply_homography(to_cm, [[x, y], [x + bw, y], [x + bw, y + bh], [x, y + bh]])
            for x0, y0, x1, y1 in squares:
                assert (c[:, 0].max() < x0 or c[:, 0].min() > x1 or c[:, 1].max() < y0
                        or c[:, 1].min() > y1), (rec["file"], o)


def test_markers_that_would_leave_the_frame_are_one_line(tmp_path):
    r = run_module("pickplace.data.synth", "look=tray", "markers=true", "n_train=1",
                   "n_scenes=1", "n_scene_objects=3", f"out={tmp_path}/ds")
    (line,) = r.stderr.strip().splitlines()
    assert r.returncode == 2 and line.startswith("synth: error: markers=true: the markers at "
                                                 "workspace_cm=[30.0, 20.0]'s corners leave")
    assert not (tmp_path / "ds").exists()
