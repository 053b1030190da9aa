"""What the cell console looks at, live: a source's current frame, and its jobs on demand.

Deploy walks its source once (`source.jobs`); a console is asked again and again, "one job on
the current frame" or "every job left", and shows the frame in between. Stills (an image, a
folder, a YOLO root, a detections JSONL) keep a cursor: the current still is shown, a job takes
it and moves on, wrapping at the end. A stream (a camera or a video) is read all the time by a
thread, so the view is live and a job takes the newest frame (never one the camera buffered
while the arm moved); a video plays at its own rate and starts again at its end, standing in
for a camera. The user's mistakes (no such file, a camera that gives no frame) are raised by
`feed_for`, before the page opens.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from pickplace.arm.source import Job, is_stream, labelled
from pickplace.errors import UserError

PREVIEW_HZ = 5.0  # a stream's detections while no job runs, at most this often


class Feed:
    stream = False
    skipped: list[str]

    def want_preview(self, on: bool) -> None:
        """Whether detections are wanted on the frames shown between jobs (a stream's)."""

    def jobs(self, continuous: bool, frames: int) -> tuple[Iterator[Job], bool]:
        raise NotImplementedError  # pragma: no cover

    def current(self) -> np.ndarray | None:
        raise NotImplementedError  # pragma: no cover

    def name(self) -> str:
        raise NotImplementedError  # pragma: no cover

    def preview(self) -> list[dict] | None:
        """Detections given with the current frame (a JSONL's), else None."""
        return None

    def again(self) -> None:
        """After a stopped job: a stream's next frame is a fresh look, nothing to go back to."""


class Stills(Feed):
    """A cursor over still images (or a JSONL's records: frames with their detections)."""

    def __init__(self, names: list[str], predictor, given: list[list[dict]] | None = None):
        self.names, self.predictor, self.given = names, predictor, given
        self.k = 0
        self.last: int | None = None  # the still the last job took
        self.skipped = []
        self._shown: tuple[int, np.ndarray | None] | None = None

    def jobs(self, continuous: bool, frames: int) -> tuple[Iterator[Job], bool]:
        no_model(self.predictor if self.given is None else True)
        ks = list(range(self.k, len(self.names))) if continuous else [self.k]
        return self._each(ks), False

    def _each(self, ks: list[int]) -> Iterator[Job]:
        from pickplace.vision.image import read_image

        for k in ks:
            self.k, self.last = (k + 1) % len(self.names), k
            name = self.names[k]
            try:
                bgr = read_image(name)
            except ValueError as e:
                if self.given is None:  # a JSONL's detections are sorted without their image
                    print(f"deploy: skipped {e}")
                    self.skipped.append(name)
                    continue
                bgr = None
            if self.given is not None:
                yield name, lambda k=k, bgr=bgr: (time.perf_counter(), self.given[k], bgr)
            else:
                yield name, lambda bgr=bgr: (time.perf_counter(), self.predictor.frame(bgr), bgr)

    def again(self) -> None:
        """Back to the still whose job stopped: the next job resumes it."""
        if self.last is not None:
            self.k = self.last

    def current(self) -> np.ndarray | None:
        if self._shown is None or self._shown[0] != self.k:
            import cv2

            self._shown = (self.k, cv2.imread(self.names[self.k]))
        return self._shown[1]

    def name(self) -> str:
        return self.names[self.k]

    def preview(self) -> list[dict] | None:
        return self.given[self.k] if self.given is not None else None


class Stream(Feed):
    """A camera or a video, read by a thread; the newest frame is the current one."""

    stream = True

    def __init__(self, src: str, predictor):
        import cv2

        self.src, self.predictor = src, predictor
        self.live = src.isdigit()
        if not self.live and not Path(src).is_file():
            raise UserError(f"source={src}: no such video file")
        self.cap = cv2.VideoCapture(int(src) if self.live else src)
        ok, first = self.cap.read() if self.cap.isOpened() else (False, None)
        if not ok:
            raise UserError(f"source={src}: cannot open this camera or video, or no frame came")
        self.fps = float(self.cap.get(cv2.CAP_PROP_FPS) or 0) or 25.0
        self.frame, self.n = first, 0
        self.skipped = []
        self.lock = threading.Lock()
        self.stop = threading.Event()
        # While no job runs, detections are drawn live too: a thread detects in the newest frame
        # at most PREVIEW_HZ times a second (the view draws them on the frames that follow).
        self.idle = threading.Event()
        self.dets: tuple[float, list[dict]] | None = None
        threading.Thread(target=self._read, name="cell-feed", daemon=True).start()
        if predictor is not None:
            threading.Thread(target=self._detect, name="cell-preview", daemon=True).start()

    def _read(self) -> None:
        import cv2

        due = time.monotonic()
        while not self.stop.is_set():
            ok, bgr = self.cap.read()
            if not ok:
                if self.live:  # the camera went away: the last frame stays, said once
                    print(f"deploy: source={self.src}: no more frames from the camera")
                    return
                self.cap.set(cv2.CAP_PROP_POS_FRAMES, 0)  # a video plays again from its start
                continue
            with self.lock:
                self.frame, self.n = bgr, self.n + 1
            if not self.live:  # a file is read as fast as the disk goes: play it at its rate
                due += 1.0 / self.fps
                time.sleep(max(0.0, due - time.monotonic()))

    def _detect(self) -> None:
        while not self.stop.is_set():
            if not self.idle.wait(0.5):
                continue
            t = time.monotonic()
            dets = self.predictor.frame(self.current())
            self.dets = (time.monotonic(), dets)
            time.sleep(max(0.0, 1.0 / PREVIEW_HZ - (time.monotonic() - t)))

    def want_preview(self, on: bool) -> None:
        (self.idle.set if on else self.idle.clear)()

    def preview(self) -> list[dict] | None:
        d = self.dets
        return d[1] if d is not None and self.idle.is_set() and time.monotonic() - d[0] < 2 \
            else None

    def jobs(self, continuous: bool, frames: int) -> tuple[Iterator[Job], bool]:
        no_model(self.predictor)
        n = frames if not continuous else 10**9  # continuous: until aborted

        def gen():
            for k in range(n):
                yield f"{self.src}#frame{k}", self._take

        return gen(), True

    def _take(self) -> tuple[float, list[dict], Any]:
        bgr = self.current()
        return time.perf_counter(), self.predictor.frame(bgr), bgr

    def current(self) -> np.ndarray | None:
        with self.lock:
            return self.frame

    def name(self) -> str:
        return f"{self.src}#live"


def no_model(predictor) -> None:
    if predictor is None:
        raise UserError("no model to sort with: start the studio with weights=DIR (an export "
                        "folder), or source= a detections .jsonl")


def feed_for(source: str, predictor, split: str | None = None) -> Feed:
    """The feed of `source` (as deploy's `source=`); a UserError for what cannot be used."""
    src = str(source)
    if src.endswith(".jsonl"):
        from pickplace.detections import read_jsonl

        try:
            recs = read_jsonl(Path(src).expanduser())
        except ValueError as e:
            raise UserError(f"source={src}: {e}") from None
        labelled(src, recs)
        return Stills([r["image"] for r in recs], None, [r["detections"] for r in recs])
    if is_stream(src):
        return Stream(src, predictor)
    from pickplace.data.sources import list_source

    files, _, _ = list_source(src, split)
    if not files:
        raise UserError(f"source={src}: no images there")
    return Stills([str(f) for f in files], predictor)
