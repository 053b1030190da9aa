"""`record=true`: every look's annotated frame and the bins, as record.png and record.mp4."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.arm import record as rec
from pickplace.arm.record import CAPTION_H, COLS, DONE, RING, TILE_W, UNDONE, Recorder, draw_look
from pickplace.arm.types import Pick
from pickplace.data.synth import SynthConfig, build, write
from pickplace.detections import COLOURS
from tests import test_deploy
from tests.conftest import run_module, tiny_export

scene = test_deploy.scene  # the fixture: one scene of 8 parts and 2 distractors, its truth JSONL


def deploy(*args):
    return run_module("pickplace.deploy", *args, timeout=180)


def looks_in(stdout: str) -> list[str]:
    """The looks a run made, in order: one 'NAME: N detections' line each."""
    return re.findall(r"^deploy: (\S+): \d+ detections", stdout, re.M)


def grid(n_looks: int, w: int, h: int) -> tuple[int, int]:
    """(height, width) of the contact sheet: the looks and the bins tile, COLS to a row."""
    th = 2 * round(TILE_W * h / w / 2) + CAPTION_H
    cols = min(COLS, n_looks + 1)
    return math.ceil((n_looks + 1) / cols) * th, cols * TILE_W


def frames_of(video: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(video))
    assert cap.isOpened()
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    cap.release()
    return out


def near(px: np.ndarray, colour, tol: int = 60) -> bool:
    return int(np.abs(px.astype(int) - np.array(colour)).max()) <= tol


@pytest.fixture(scope="module")
def touching(tmp_path_factory):
    """Two synthetic scenes where most parts touch (so a second look finds more), a tiny export."""
    base = tmp_path_factory.mktemp("record")
    cfg = SynthConfig(n_train=40, n_scenes=2, n_scene_objects=16, touch_share=0.6,
                      n_train_other=0, distractors_per_scene=0)
    root = write(cfg, build(cfg), base / "ds")
    tiny_export(root, base)
    return {"root": root, "scenes": root / "images" / "scenes", "weights": base / "exp"}


def test_draw_look_draws_the_box_the_centre_and_the_picks_where_the_detection_says():
    img = np.full((120, 200, 3), 255, np.uint8)
    dets = [{"label": "CAP", "score": 0.9, "bbox": [20, 30, 60, 40], "center_px": [50, 50],
             "center_cm": [1.0, 2.0]},
            {"label": "RES", "score": 0.9, "bbox": [130, 60, 30, 30], "center_px": [145, 75],
             "center_cm": [5.0, 3.0]}]
    picks = [Pick("p0", "CAP", (1.0, 2.0), (-100.0, 140.0, 2.0), (0, 0, 0)),
             Pick("p1", "RES", (5.0, 3.0), (-60.0, 150.0, 2.0), (0, 0, 0))]
    out = draw_look(img, dets, picks, {"p0"})
    assert img.min() == 255  # the input is left as it was
    assert near(out[30, 25], COLOURS["CAP"]) and near(out[69, 79], COLOURS["CAP"])  # box edges
    assert near(out[50, 50], COLOURS["CAP"])  # the centre's cross
    assert near(out[50 - RING, 50], DONE) and near(out[75 - RING, 145], UNDONE)  # the rings
    assert near(out[105, 100], (255, 255, 255), 0)  # nowhere near a part: untouched
    half = draw_look(img, dets, picks, {"p0"}, scale=0.5)  # a tile: drawn at the tile's scale
    assert half.shape == (60, 100, 3) and near(half[15, 11], COLOURS["CAP"])
    assert near(half[25 - RING, 25], DONE)


def test_the_recorder_writes_a_sheet_and_a_video_of_its_looks(tmp_path, monkeypatch):
    r = Recorder(tmp_path)
    frame = np.full((300, 400, 3), 200, np.uint8)
    dets = [{"label": "CAP", "bbox": [10, 10, 30, 30], "center_px": [25, 25],
             "center_cm": [1.0, 1.0]}]
    pick = Pick("p0", "CAP", (1.0, 1.0), (0.0, 100.0, 2.0), (0, 0, 0))
    for k in range(5):
        r.look(f"a/scene.jpg#pass{k}", frame if k else None, dets, [pick], {"p0"} if k else ())
    summary = {"picks_by_label": {"CAP": 4}, "sim_present": 5, "sim_right": 4}
    assert r.finish(summary, [{"counts": {"bin:CAP": 4, "table": 1}}]) == [
        tmp_path / "record.png", tmp_path / "record.mp4"]
    sheet = cv2.imread(str(tmp_path / "record.png"))
    assert sheet.shape[:2] == grid(5, 400, 300)  # 6 tiles: 4 in a row, then 2
    assert sheet[-1, -1].tolist() == [255, 255, 255]  # the last row's empty places
    assert len(frames_of(tmp_path / "record.mp4")) == 6  # a frame a look, the bins last
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.mp4", "record.png"]  # no temp
    lines = rec.bins_lines(r.moved, summary, [{"counts": {}}], {"CAP": (-250, 80, 40)})
    assert "CAP: 4 picked -> bin CAP at -250,80,40" in lines  # the looks' own tally
    assert "sim: 4/5 in the right bin (80.0 %)" in lines and "sim: 0 in a wrong bin" in lines

    class Shut:  # an OpenCV built without an mp4v encoder
        def __init__(self, *a):
            pass

        def isOpened(self):  # OpenCV's name
            return False

    monkeypatch.setattr(rec.cv2, "VideoWriter", Shut)
    (tmp_path / "record.mp4").unlink()
    assert r.finish(summary, []) == [tmp_path / "record.png"]
    assert not (tmp_path / "record.mp4").exists()


def test_passes_2_records_each_look_of_each_scene(touching, tmp_path):
    r = deploy(f"weights={touching['weights']}", f"source={touching['scenes']}",
               f"out={tmp_path}", "passes=2", "record=true")
    assert r.returncode == 0, r.stderr
    looks = looks_in(r.stdout)
    # both scenes looked at, at most twice, and at least one second look to record
    assert {Path(n.split("#")[0]).name for n in looks} == {"scene_000.jpg", "scene_001.jpg"}
    assert len(looks) <= 4 and any(n.endswith("#pass2") for n in looks), r.stdout
    assert f"deploy: record: {len(looks)} looks" in r.stdout
    h, w = cv2.imread(str(touching["scenes"] / "scene_000.jpg")).shape[:2]
    sheet = cv2.imread(str(tmp_path / "record.png"))
    assert sheet is not None and sheet.shape[:2] == grid(len(looks), w, h)
    video = frames_of(tmp_path / "record.mp4")
    assert len(video) == len(looks) + 1
    assert video[0].shape[:2] == (sheet.shape[0] // math.ceil((len(looks) + 1) / COLS), TILE_W)


def rings(out: Path, scene) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """The first tile of out's record.png, the photo at the tile's size, and where each part's
    pick ring passes (one pixel on it, above the centre)."""
    sheet = cv2.imread(str(out / "record.png"))
    frame = cv2.imread(str(scene["image"]))
    s = TILE_W / frame.shape[1]
    th = 2 * round(TILE_W * frame.shape[0] / frame.shape[1] / 2)
    plain = cv2.resize(frame, (TILE_W, th), interpolation=cv2.INTER_AREA)
    dets = json.loads(scene["jsonl"].read_text())["detections"]
    at = [(round(d["center_px"][1] * s) - RING, round(d["center_px"][0] * s))
          for d in dets if d["label"] != "OTHER"]
    return sheet[:th, :TILE_W], plain, at


def test_the_tile_rings_each_pick_done_where_its_part_lies(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "record=true")
    assert r.returncode == 0, r.stderr
    tile, plain, at = rings(tmp_path, scene)
    assert len(at) == scene["n"] == 8
    # every part picked is ringed green (done) on the tile, where the photo has no green
    assert all(near(tile[y, x], DONE) and not near(plain[y, x], DONE) for y, x in at)
    diff = np.abs(tile.astype(int) - plain.astype(int)).max(axis=2)
    assert (diff < 10).mean() > 0.8  # elsewhere, the photo
    assert len(frames_of(tmp_path / "record.mp4")) == 2  # the one look, then the bins


def test_a_run_stopped_by_a_fault_is_recorded_with_the_picks_not_done(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm.sim.faults.fail_after=45",
               "record=true")
    assert r.returncode == 3
    n_done = int(re.search(r"(\d+) of 8 picks of \S+ done", r.stderr)[1])
    assert 0 < n_done < 8
    tile, _, at = rings(tmp_path, scene)
    green = sum(near(tile[y, x], DONE) for y, x in at)
    red = sum(near(tile[y, x], UNDONE) for y, x in at)
    assert (green, red) == (n_done, 8 - n_done)
    assert not (tmp_path / "summary.json").exists()  # the record does not pretend it finished
    assert len(frames_of(tmp_path / "record.mp4")) == 2


def test_record_false_writes_neither_file_and_says_the_same(scene, tmp_path):
    def run(out: Path, *more: str) -> list[str]:
        r = deploy(f"source={scene['jsonl']}", f"out={out}", *more)
        assert r.returncode == 0, r.stderr
        return [re.sub(r"[\d.]+ ms", "ms", ln) for ln in r.stdout.splitlines()]

    off, on = run(tmp_path / "off"), run(tmp_path / "on", "record=true")
    assert not (tmp_path / "off" / "record.png").exists()
    assert not (tmp_path / "off" / "record.mp4").exists()
    assert [ln for ln in on if not ln.startswith("deploy: record:")] == off
    assert test_deploy._tx(tmp_path / "off") == test_deploy._tx(tmp_path / "on")  # same bytes


def test_a_dry_run_records_nothing(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}/o", "dry_run=true", "record=true")
    assert r.returncode == 0, r.stderr
    assert "nothing sent" in r.stdout and "record" not in r.stdout
    assert not (tmp_path / "o").exists()


def test_a_video_source_records_each_frame(touching, tmp_path):
    scenes = sorted(touching["scenes"].glob("scene_*.jpg"))
    first = cv2.imread(str(scenes[0]))
    video = tmp_path / "cam.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 5,
                        (first.shape[1], first.shape[0]))
    for p in scenes:
        w.write(cv2.imread(str(p)))
    w.release()
    r = deploy(f"weights={touching['weights']}", f"source={video}", f"out={tmp_path}/o",
               "frames=2", "record=true")
    assert r.returncode == 0, r.stderr
    assert looks_in(r.stdout) == [f"{video}#frame0", f"{video}#frame1"]
    sheet = cv2.imread(str(tmp_path / "o" / "record.png"))
    assert sheet.shape[:2] == grid(2, first.shape[1], first.shape[0])
    assert len(frames_of(tmp_path / "o" / "record.mp4")) == 3
