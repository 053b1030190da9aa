"""What the cell looks at: still images (a file, a folder, a YOLO root), a video or a camera, or
the detections JSONL that predict writes.

Each job is a `(name, get)` pair; `get()` detects in the job's frame, returning
`(perf_counter when the frame was in hand, detections)`. Detecting is left to the cell so that it
happens after the arm is connected and homed: the frame-to-first-command time then holds no
set-up. A video and a camera take one path: each job reads the next frame, and a stream with no
frame left gives `None` (the cell stops there). With `keep_frames` (a recorded run) `get()` also
gives the frame, `(t, detections, bgr)`; a JSONL's is its image read from disk, or None when it is
gone. Otherwise no frame outlives its detection.

An unreadable frame is said on stderr (one line naming it), added to `skipped` and passed over,
as extract and predict do: a folder's images are decoded one at a time as the cell asks for the
next job (before it connects for it), a stream's bad frame is read past. A source with no
readable frame at all is the user's error, and so is everything else that can be checked before
the cell opens a port (the weights, the file, the camera, a JSONL without labels): it is raised
when `jobs` is called, or at the first job, before the cell has written anything.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from pickplace.errors import UserError

VIDEO = {".mp4", ".avi", ".mkv", ".mov", ".m4v", ".mpg", ".webm"}
Job = tuple[str, Callable[[], "tuple[float, list[dict]] | tuple[float, list[dict], Any] | None"]]


def is_stream(source: str | Path) -> bool:
    """A camera index or a video file: one table watched over several frames."""
    src = str(source)
    return src.isdigit() or Path(src).suffix.lower() in VIDEO


def jobs(source: str | Path, predictor, frames: int = 1, split: str | None = None,
         keep_frames: bool = False, skipped: list[str] | None = None) -> Iterator[Job]:
    """The jobs of `source` in order; `predictor` (None only for a .jsonl) detects in frames.
    Each unreadable frame passed over is appended to `skipped` (a path, or `VIDEO frame N`)."""
    keep = (lambda bgr: (bgr,)) if keep_frames else (lambda bgr: ())  # get()'s third item
    skipped = [] if skipped is None else skipped
    src = str(source)
    p = Path(src).expanduser()
    if p.suffix == ".jsonl":
        from pickplace.detections import read_jsonl

        try:
            recs = read_jsonl(p)
        except ValueError as e:
            raise UserError(f"source={src}: {e}") from None
        labelled(src, recs)

        def given(r: dict):
            bgr = keep(_image(r["image"])) if keep_frames else ()  # read before the clock starts
            return time.perf_counter(), r["detections"], *bgr

        return iter([(r["image"], lambda r=r: given(r)) for r in recs])
    if predictor is None:
        raise UserError("weights=DIR (an export folder) is required unless source= is a .jsonl")
    if is_stream(src):
        return _stream(src, p, predictor, frames, keep, skipped)
    from pickplace.data.sources import list_source

    files, _, _ = list_source(src, split)
    return _stills(src, files, predictor, keep, skipped)


def labelled(src: str, records: list[dict]) -> None:
    """Refuse a JSONL whose detections have no label (extract's output): the cell would leave
    each of them on the table, one complaint per frame, where the file is simply not classified."""
    n = sum(len(r["detections"]) for r in records)
    bare = sum(d.get("label") is None for r in records for d in r["detections"])
    if not records:
        raise UserError(f"source={src}: no records in this detections file")
    if bare and bare == n:
        raise UserError(f"source={src}: its detections have no labels (an extract output?): "
                        "classify them with predict first")
    if bare:
        raise UserError(f"source={src}: {bare} of its {n} detections have no label: "
                        "classify them with predict first")


def _stills(src: str, files: list[Path], predictor, keep, skipped: list[str]) -> Iterator[Job]:
    """A job per readable image, decoded when the cell asks for it (one frame in memory); the
    skips are said once a readable image turns up, and a source with none is one line."""
    from pickplace.data.sources import read_each

    for f, bgr in read_each(files, "deploy", skipped, source=src):
        yield str(f), lambda bgr=bgr: (time.perf_counter(), predictor.frame(bgr), *keep(bgr))


def _image(path: str):
    """A JSONL record's image, for the record; None where it is gone."""
    import cv2

    return cv2.imread(path) if Path(path).is_file() else None


class _Frames:
    """A capture's frames, read past the ones that cannot be decoded (each said and kept in
    `skipped`). A video is read on while its frame count says frames are left; a camera (or a
    video that does not know its count) gets one more try, after which it has gone away."""

    def __init__(self, cap, src: str, live: bool, skipped: list[str]):
        import cv2

        self.cap, self.src, self.skipped = cap, src, skipped
        self.count = 0 if live else int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self.n = 0  # reads tried

    def next(self):
        failed = []
        while True:
            ok, bgr = self.cap.read()
            self.n += 1
            if ok:
                for i in failed:  # only now is it a bad frame, not the end of the stream
                    print(f"deploy: skipped {self.src} frame {i}: cannot decode this frame",
                          file=sys.stderr)
                    self.skipped.append(f"{self.src} frame {i}")
                return bgr
            failed.append(self.n - 1)
            if not (self.n < self.count if self.count > 0 else len(failed) < 2):
                return None


def _stream(src: str, p: Path, predictor, frames: int, keep,
            skipped: list[str]) -> Iterator[Job]:
    import cv2

    live = src.isdigit()
    if not live and not p.is_file():
        raise FileNotFoundError(f"source={src}: no such video file")
    cap = cv2.VideoCapture(int(src) if live else str(p))
    if not cap.isOpened():
        raise UserError(f"source={src}: cannot open this camera or video")
    got = _Frames(cap, src, live, skipped)
    # One frame now, before the cell writes anything: a stream that gives none is the user's
    # error. A video's is its first job's frame; a camera's is stale once the arm has homed.
    first = got.next()
    if first is None:
        cap.release()
        raise UserError(f"source={src}: no frame could be read")
    held = [] if live else [first]

    def read(k: int):
        if live:
            cap.grab()  # a camera buffers frames while the arm moves: drop the stale one
        bgr = held.pop() if held else got.next()
        if bgr is None:
            return None  # the video ended, or the camera went away
        return time.perf_counter(), predictor.frame(bgr), *keep(bgr)

    def gen():
        try:
            for k in range(frames):
                yield f"{src}#frame{k}", lambda k=k: read(k)
        finally:
            cap.release()

    return gen()
