"""look=paper with `markers=true look.tilt_deg=`: the sheet on a desk seen by a tilted camera.

Calibration by markers on the generator's own frames (every scene's four markers found, the true
centres mapped to their cm), exact boxes and centres under the tilt (against the body mapped from
every frame pixel, and against the flat body warped as the image is), the layout untouched by the
tilt, and the re-render of the simulated camera. Scenes are small (25 px/cm) to run in seconds.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.data.synth import build, write
from pickplace.data.synth.camera import apply
from pickplace.data.synth.generate import (
    config_from_dict,
    render_scene,
    scene_layout,
    scene_seeds,
    size_px,
)
from pickplace.data.synth.parts import local_grid, render_local, window
from pickplace.data.synth.settings import config_from
from pickplace.data.synth.sheet import SheetFrame
from pickplace.vision.calibration import (
    IDS,
    apply_homography,
    detect_markers,
    fit_calibration,
)
from tests.conftest import compose_cfg, run_module

SMALL = ["n_train=0", "n_train_other=0", "n_scenes=4", "n_scene_objects=28", "px_per_cm=25",
         "seed=6"]  # seed 6: all four scenes tilted 4.9-9.6 degrees


def _cfg(*extra: str):
    return config_from(compose_cfg("synth", [*SMALL, *extra]))


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    """(cfg, scenes [(stem, image, record, q)], dataset root) with markers, up to 12 degrees."""
    cfg = _cfg("markers=true", "look.tilt_deg=12")
    splits = build(cfg)
    root = write(cfg, splits, tmp_path_factory.mktemp("sheet") / "ds")
    return cfg, splits["scenes"], root


def _frames(cfg):
    """Each scene's (layout, camera) rebuilt from its seed, drawing the stream as build does."""
    counts, seeds = scene_seeds(cfg)
    out = []
    for n, ss in zip(counts, seeds, strict=True):
        lay = scene_layout(cfg, n, ss)
        out.append((lay, SheetFrame(lay.rng, cfg.look, size_px(cfg.workspace_cm, 25.0))))
    return out


def _box(mask: np.ndarray) -> list[int]:
    ys, xs = np.nonzero(mask)
    return [int(xs.min()), int(ys.min()), int(np.ptp(xs) + 1), int(np.ptp(ys) + 1)]


def test_calibrate_finds_the_four_markers_and_the_true_centres_map_to_their_cm(tilted):
    cfg, scenes, root = tilted
    assert min(r["tilt_deg"] for _, _, r, _ in scenes) > 4  # really tilted
    n = 0
    for stem, _, rec, _ in scenes:
        bgr = cv2.imread(str(root / "images" / "scenes" / f"{stem}.jpg"))  # the JPEG, as a user
        found = detect_markers(bgr, "aruco_4x4_50")
        assert sorted(found) == list(IDS), stem
        cal = fit_calibration(found, (rec["width"], rec["height"]), (30.0, 20.0), 3.0)
        assert cal.error_mm[1] < 0.5, cal.error_mm
        # Meta's centres are the generator's px (pixel i covers [i, i + 1)); ArUco's and the
        # calibration's put pixel i's centre at i.
        px = np.array([o["center_px"] for o in rec["objects"]]) - 0.5
        cm = np.array([o["center_cm"] for o in rec["objects"]])
        err = np.linalg.norm(apply_homography(cal.px_to_cm, px) - cm, axis=1)
        assert err.max() < 0.1 and np.median(err) < 0.02, (stem, err.max())
        n += len(err)
    assert n == 28 + 4 * 3


def test_the_calibrate_command_reads_a_generated_frame(tilted, tmp_path):
    _, scenes, root = tilted
    frame = root / "images" / "scenes" / f"{scenes[0][0]}.jpg"
    out = tmp_path / "cal.json"
    r = run_module("pickplace.calibrate", f"source={frame}", f"out={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["image_size"] == [scenes[0][2]["width"], scenes[0][2]["height"]]
    assert d["reprojection_error_mm"]["max"] < 0.5


def test_the_record_holds_a_true_perspective_and_the_centres_map_both_ways(tilted):
    cfg, scenes, _ = tilted
    for (lay, f), (_, img, rec, _) in zip(_frames(cfg), scenes, strict=True):
        h = np.array(rec["cm_to_px"])
        want = f.m @ np.diag([25.0, 25.0, 1.0])
        assert np.allclose(h, want / want[2, 2], rtol=1e-7, atol=1e-9)
        assert rec["tilt_deg"] == pytest.approx(f.tilt, abs=1e-3) and rec["tilt_deg"] <= 12
        assert (rec["width"], rec["height"]) == f.size == img.shape[1::-1]
        if rec["tilt_deg"] > 3:  # not affine: a cm covers different px across the frame
            assert np.abs(h[2, :2]).max() > 1e-5
        for o, p in zip(rec["objects"], lay.parts, strict=True):
            assert o["center_cm"] == pytest.approx([p.cx / 25, p.cy / 25], abs=1e-5)
            (u,), (v,) = apply(h, *(np.array([c]) for c in o["center_cm"]))
            assert (u, v) == pytest.approx(o["center_px"], abs=1e-3)
            x, y, bw, bh = o["bbox"]
            assert x <= u <= x + bw and y <= v <= y + bh


def test_each_box_is_its_body_seen_from_every_pixel_and_as_warped(tilted):
    """The box against (a) the body's signed distance at every frame pixel's plane point (no
    window that could clip it) and (b) the flat body drawn at the sheet's pixels and warped by
    the frame's homography, as the image itself is."""
    cfg, scenes, _ = tilted
    diffs = []
    for (lay, f), (_, _, rec, _) in zip(_frames(cfg), scenes, strict=True):
        w, h = f.size
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
        px, py = (a.astype(np.float32) for a in apply(f.m_inv, xx + 0.5, yy + 0.5))
        sw, sh = size_px(cfg.workspace_cm, 25.0)
        warp = (np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]]) @ f.m
                @ np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]]))
        for o, p in zip(rec["objects"], lay.parts, strict=True):
            ca, sa = np.cos(p.angle), np.sin(p.angle)
            rot = lambda dx, dy: (dx * ca + dy * sa, -dx * sa + dy * ca)  # noqa: E731, B023
            sd, _, _ = render_local(p, *rot(px - p.cx, py - p.cy))
            assert o["bbox"] == _box(sd <= 0), (rec["file"], o["kind"])
            flat, win = np.zeros((sh, sw), np.float32), window(p, sh, sw)
            sd, _, _ = render_local(p, *local_grid(p, *win))
            flat[win] = np.clip(0.5 - sd, 0, 1)  # as scene.draw draws the body on the sheet
            seen = cv2.warpPerspective(flat, warp, f.size)
            diffs.append(np.subtract(_box(seen >= 0.5), o["bbox"]))
    # OpenCV samples at 1/32 px with fixed-point weights: a thin body's tip may cross the 0.5
    # line a pixel either way (136 of the 160 box numbers match, one is 2 px off): never more.
    diffs = np.abs(np.array(diffs))
    assert diffs.max() <= 2 and np.mean(diffs == 0) > 0.8, np.bincount(diffs.ravel())


def test_the_tilt_moves_no_part_on_the_sheet():
    """Tilt is drawn after the layout: the tilted scenes hold the flat scenes' parts, in cm."""
    flat = build(_cfg())["scenes"]
    tilted = build(_cfg("look.tilt_deg=12"))["scenes"]
    for (_, a, ra, _), (_, b, rb, _) in zip(flat, tilted, strict=True):
        assert [o["center_cm"] for o in ra["objects"]] == [o["center_cm"] for o in rb["objects"]]
        assert [o["kind"] for o in ra["objects"]] == [o["kind"] for o in rb["objects"]]
        assert "cm_to_px" not in ra and b.shape[0] > a.shape[0] and b.shape[1] > a.shape[1]


def test_parts_keep_off_the_markers(tilted):
    cfg, scenes, _ = tilted
    squares = cfg.marker_spec.squares_cm(0.3)
    for _, _, rec, _ in scenes:
        to_cm = np.linalg.inv(np.array(rec["cm_to_px"]))
        for o in rec["objects"]:
            x, y, bw, bh = o["bbox"]
            c = apply_homography(to_cm, [[x, y], [x + bw, y], [x + bw, y + bh], [x, y + bh]])
            for x0, y0, x1, y1 in squares:  # the box's cm bounds miss every marker's square
                assert (c[:, 0].max() < x0 or c[:, 0].min() > x1 or c[:, 1].max() < y0
                        or c[:, 1].min() > y1), (rec["file"], o)


def test_the_simulated_camera_rerenders_a_framed_scene(tilted):
    cfg, scenes, root = tilted
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    assert meta["config"]["markers"] is True and meta["config"]["look"]["tilt_deg"] == 12
    assert config_from_dict(meta["config"]) == cfg  # what the sim camera re-renders from
    counts, seeds = scene_seeds(cfg)
    stem, img, rec, q = scenes[1]
    again = render_scene(cfg, 1, counts[1], seeds[1])
    assert again[0] == stem and np.array_equal(again[1], img) and again[2] == rec
    some = render_scene(cfg, 1, counts[1], seeds[1], keep=[0, 2])
    assert some[2]["objects"] == [rec["objects"][0], rec["objects"][2]]
    assert some[2]["cm_to_px"] == rec["cm_to_px"] and some[3] == q


def test_defaults_leave_the_new_settings_out_of_meta(tmp_path):
    cfg = _cfg()
    root = write(cfg, build(cfg), tmp_path / "ds")
    meta = json.loads(Path(root / "meta" / "scenes.json").read_text())
    assert "markers" not in meta["config"] and "marker_cm" not in meta["config"]
    assert "tilt_deg" not in meta["config"]["look"]
    assert all("cm_to_px" not in r for r in meta["images"])
