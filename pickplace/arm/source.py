"""What the cell looks at: still images (a file, a folder, a YOLO root), a video or a camera, or
the detections JSONL that predict writes.

Each job is a `(name, get)` pair; `get()` takes the frame and detects in it, returning
`(perf_counter when the frame was in hand, detections)`. Taking the frame is left to the cell so
that it happens after the arm is connected and homed: the frame-to-first-command time then holds
no set-up. A video and a camera take one path: each job reads the next frame, and a stream with no
frame left gives `None` (the cell stops there). With `keep_frames` (a recorded run) `get()` also
gives the frame, `(t, detections, bgr)`; a JSONL's is its image read from disk, or None when it is
gone. Otherwise no frame outlives its detection. Everything that can be checked before the cell
opens a port (the weights, the file, the camera) is checked when `jobs` is called.
"""

from __future__ import annotations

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
         keep_frames: bool = False) -> Iterator[Job]:
    """The jobs of `source` in order; `predictor` (None only for a .jsonl) detects in frames."""
    keep = (lambda bgr: (bgr,)) if keep_frames else (lambda bgr: ())  # get()'s third item
    src = str(source)
    p = Path(src).expanduser()
    if p.suffix == ".jsonl":
        from pickplace.detections import read_jsonl

        try:
            recs = read_jsonl(p)
        except ValueError as e:
            raise UserError(f"source={src}: {e}") from None
        def given(r: dict):
            bgr = keep(_image(r["image"])) if keep_frames else ()  # read before the clock starts
            return time.perf_counter(), r["detections"], *bgr

        return iter([(r["image"], lambda r=r: given(r)) for r in recs])
    if predictor is None:
        raise UserError("weights=DIR (an export folder) is required unless source= is a .jsonl")
    if is_stream(src):
        return _stream(src, p, predictor, frames, keep)
    from pickplace.data.sources import list_source
    from pickplace.vision.image import read_image

    files, _, _ = list_source(src, split)

    def load(f: Path):
        try:
            bgr = read_image(f)
        except ValueError as e:
            raise UserError(str(e)) from None
        return time.perf_counter(), predictor.frame(bgr), *keep(bgr)

    return iter([(str(f), lambda f=f: load(f)) for f in files])


def _image(path: str):
    """A JSONL record's image, for the record; None where it is gone."""
    import cv2

    return cv2.imread(path) if Path(path).is_file() else None


def _stream(src: str, p: Path, predictor, frames: int, keep) -> Iterator[Job]:
    import cv2

    live = src.isdigit()
    if not live and not p.is_file():
        raise FileNotFoundError(f"source={src}: no such video file")
    cap = cv2.VideoCapture(int(src) if live else str(p))
    if not cap.isOpened():
        raise UserError(f"source={src}: cannot open this camera or video")

    def read(k: int):
        if live and k:
            cap.grab()  # a camera buffers frames while the arm moves: drop the stale one
        ok, bgr = cap.read()
        if not ok:
            if k == 0:
                raise UserError(f"source={src}: no frame could be read")
            return None  # the video ended, or the camera went away
        return time.perf_counter(), predictor.frame(bgr), *keep(bgr)

    def gen():
        try:
            for k in range(frames):
                yield f"{src}#frame{k}", lambda k=k: read(k)
        finally:
            cap.release()

    return gen()
