"""The cell's sources: a camera index takes the video's path; problems show before a port opens."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.arm.source import is_stream, jobs
from pickplace.errors import UserError


class FakeCamera:
    """cv2.VideoCapture for a camera index: frame k is filled with k; it gives `n` frames."""

    def __init__(self, n: int, opened: bool = True):
        self.k, self.n, self.opened, self.released, self.grabs = 0, n, opened, False, 0

    def isOpened(self):  # OpenCV's name
        return self.opened

    def grab(self):
        self.grabs += 1
        self.k += 1
        return self.k <= self.n

    def read(self):
        if self.k >= self.n:
            return False, None
        self.k += 1
        return True, np.full((4, 4, 3), self.k - 1, np.uint8)

    def release(self):
        self.released = True


class Seen:
    """A predictor stand-in: the frame's fill value is its one detection."""

    def frame(self, bgr):
        return [{"label": "CAP", "frame": int(bgr[0, 0, 0])}]


@pytest.fixture
def camera(monkeypatch):
    made = []

    def use(n, opened=True):
        def capture(index):
            assert index == 0  # an index, not a path: a camera
            made.append(FakeCamera(n, opened))
            return made[-1]

        monkeypatch.setattr(cv2, "VideoCapture", capture)
        return made

    return use


def test_a_camera_reads_a_fresh_frame_per_job_and_ends_when_it_gives_none(camera):
    made = camera(5)
    assert is_stream("0")
    got = []
    for name, get in jobs("0", Seen(), frames=5):
        frame = get()
        if frame is None:
            break
        got.append((name, frame[1][0]["frame"]))
    # frame 0 is read when the jobs are made (a camera that gives none is refused then) and
    # dropped; before each job the frame buffered while the arm moved is dropped too
    assert got == [("0#frame0", 2), ("0#frame1", 4)]
    assert made[0].grabs == 3 and made[0].released


def test_a_camera_that_gives_nothing_or_does_not_open_is_one_line(camera):
    camera(0)
    with pytest.raises(UserError, match="no frame could be read"):
        jobs("0", Seen(), frames=1)  # before the cell opens anything
    camera(3, opened=False)
    with pytest.raises(UserError, match="cannot open this camera"):
        jobs("0", Seen())


def test_problems_show_when_the_jobs_are_made(tmp_path):
    """Before the cell opens a journal or a port: the weights, the file, a bad detections line."""
    with pytest.raises(UserError, match="weights=DIR"):
        jobs(tmp_path / "a.jpg", None)
    with pytest.raises(FileNotFoundError, match="no such video file"):
        jobs(tmp_path / "clip.mp4", Seen())
    bad = tmp_path / "d.jsonl"
    bad.write_text("{not json\n")
    with pytest.raises(UserError, match="d.jsonl:1"):
        jobs(bad, None)


class Mean:
    """A predictor stand-in: the frame's mean grey level is its one detection."""

    def frame(self, bgr):
        return [{"label": "CAP", "grey": float(bgr.mean())}]


def _jpeg(path, grey: int):
    cv2.imwrite(str(path), np.full((48, 64, 3), grey, np.uint8))
    return path


def test_an_unreadable_image_in_a_folder_is_one_line_and_skipped(tmp_path, capsys):
    _jpeg(tmp_path / "a.jpg", 60)
    good = (tmp_path / "a.jpg").read_bytes()
    (tmp_path / "b.jpg").write_bytes(good[: len(good) // 2])  # truncated
    _jpeg(tmp_path / "c.jpg", 180)
    skipped = []
    got = [(Path(n).name, get()[1][0]["grey"]) for n, get in jobs(tmp_path, Mean(),
                                                                     skipped=skipped)]
    assert [n for n, _ in got] == ["a.jpg", "c.jpg"]
    assert got[0][1] == pytest.approx(60, abs=2) and got[1][1] == pytest.approx(180, abs=2)
    assert skipped == [str(tmp_path / "b.jpg")]
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"deploy: skipped {tmp_path / 'b.jpg'}: "
                                               "cannot decode image (")


def test_no_readable_image_is_one_error_line_at_the_first_job(tmp_path, capsys):
    (tmp_path / "a.jpg").write_bytes(b"not an image")
    (tmp_path / "b.png").write_bytes(b"")
    todo = jobs(tmp_path, Mean())  # a folder: each image is read as its job comes
    with pytest.raises(UserError, match=r"none of its 2 images could be read \(the first: "):
        next(iter(todo))
    assert capsys.readouterr().err == ""  # the one line is the error's
    with pytest.raises(UserError, match="a.jpg: cannot decode image"):
        next(iter(jobs(tmp_path / "a.jpg", Mean())))  # a single file


def test_a_video_with_a_corrupt_frame_reads_past_it(tmp_path, capsys):
    video = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 5, (64, 48))
    if not w.isOpened():
        pytest.skip("this OpenCV cannot write MJPG")
    for grey in (40, 120, 200):
        w.write(np.full((48, 64, 3), grey, np.uint8))
    w.release()
    data = bytearray(video.read_bytes())
    soi = [i for i in range(len(data) - 2) if data[i:i + 3] == b"\xff\xd8\xff"]
    assert len(soi) == 3
    eoi = data.rindex(b"\xff\xd9", soi[1], soi[2]) + 2
    data[soi[1]:eoi] = bytes(eoi - soi[1])  # frame 1: no JPEG left in it
    video.write_bytes(bytes(data))
    skipped = []
    got = []
    for _, get in jobs(video, Mean(), frames=4, skipped=skipped):
        frame = get()
        if frame is None:
            break
        got.append(frame[1][0]["grey"])
    assert got == [pytest.approx(40, abs=3), pytest.approx(200, abs=3)]
    assert skipped == [f"{video} frame 1"]
    assert f"deploy: skipped {video} frame 1: cannot decode this frame" in capsys.readouterr().err


def test_a_jsonl_without_labels_is_refused_once(tmp_path):
    """extract's output (label null) is not a plan: one line, not one complaint per detection."""
    det = {"label": None, "score": None, "bbox": [0, 0, 4, 4], "center_px": [2, 2],
           "center_cm": [1.0, 1.0]}
    f = tmp_path / "ext.jsonl"
    f.write_text("".join(json.dumps({"image": f"i{k}.jpg", "width": 8, "height": 8,
                                     "detections": [det, det]}) + "\n" for k in range(3)))
    with pytest.raises(UserError, match=r"its detections have no labels \(an extract output\?\): "
                                        "classify them with predict first"):
        jobs(f, None)
    f.write_text(json.dumps({"image": "i.jpg", "width": 8, "height": 8,
                             "detections": [det, {**det, "label": "CAP"}]}) + "\n")
    with pytest.raises(UserError, match="1 of its 2 detections have no label"):
        jobs(f, None)
