"""The cell's sources: a camera index takes the video's path; problems show before a port opens."""

from __future__ import annotations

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
    made = camera(3)
    assert is_stream("0")
    got = []
    for name, get in jobs("0", Seen(), frames=5):
        frame = get()
        if frame is None:
            break
        got.append((name, frame[1][0]["frame"]))
    # job 0 reads frame 0; before job 1 the frame buffered while the arm moved is dropped
    assert got == [("0#frame0", 0), ("0#frame1", 2)]
    assert made[0].grabs == 2 and made[0].released


def test_a_camera_that_gives_nothing_or_does_not_open_is_one_line(camera):
    camera(0)
    (name, get), = list(jobs("0", Seen(), frames=1))
    with pytest.raises(UserError, match="no frame could be read"):
        get()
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
