"""The studio's Capture page: frames from a camera or a video file into the served dataset.

`POST /api/capture` `{"source": "0" | "<video path>", "split", "count", "every", "label", "who"}`
takes `count` frames, one every `every` seconds of the source (a video's own timestamps; a
camera's wall time), into `<root>/images/<split>/capture_<UTC yyyymmddThhmmss>_<kkk>.jpg` and
indexes them. With `label` K ("every part here is K": teach by showing) each frame's proposals
become K boxes in the audit, unchecked and from "proposal", with the frame boxing K in full.
`GET /api/capture/preview?source=` is one JPEG frame; `GET /capture` the page.

A bad request is 400 `{"error": one line}` and writes nothing. Nothing is written outside
`images/<split>/` and the audit file; a source path is only read, never served.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import cv2
import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from pickplace.atomic import cannot_write, write_file
from pickplace.data.audit import AuditBox, FrameAudit, save_frame
from pickplace.studio.dataset import StudioData

STATIC = Path(__file__).resolve().parent / "static"
SPLIT = re.compile(r"[A-Za-z0-9_-]+")
FIELDS = ("source", "split", "count", "every", "label", "who")
MAX_COUNT = 1000
IDLE_S = 3.0  # a camera unused this long is closed (its light goes off once the page is shut)


@dataclass(frozen=True)
class Ask:
    """A checked capture request."""

    source: str
    split: str
    count: int
    every: float
    label: str | None
    who: str


def parse_ask(body, data: StudioData) -> Ask:
    """The request body, checked; ValueError with one line naming the culprit."""
    if not isinstance(body, Mapping):
        raise ValueError("expected a JSON object with source, split, count, every, label")
    extra = sorted(set(body) - set(FIELDS))
    if extra:
        raise ValueError(f"unknown field(s): {', '.join(extra)}")
    source = _source(body.get("source", "0"))
    split = body.get("split", "train")
    if not isinstance(split, str) or not SPLIT.fullmatch(split):
        raise ValueError(f"split={split!r}: expected letters, digits, _ or - only")
    count = body.get("count", 10)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_COUNT:
        raise ValueError(f"count={count!r}: expected a whole number 1..{MAX_COUNT}")
    every = body.get("every", 1.0)
    if isinstance(every, bool) or not isinstance(every, int | float) or not (
            math.isfinite(every) and every > 0):
        raise ValueError(f"every={every!r}: expected seconds > 0")
    label = body.get("label")
    if label is not None and label not in data.classes:
        raise ValueError(f"label={label!r}: not a class of {data.root.name} "
                         f"({', '.join(data.classes)})")
    if label is not None and data.propose is None:  # no boxes would claim "no part here"
        raise ValueError(f"label={label}: this studio makes no proposals (a proposals file "
                         "has none for new frames); capture with no label")
    who = body.get("who") or ""
    if not isinstance(who, str):
        raise ValueError(f"who={who!r}: expected a string")
    return Ask(source, split, count, float(every), label, who)


def _source(v) -> str:
    if isinstance(v, int) and not isinstance(v, bool):
        v = str(v)
    if not isinstance(v, str) or not v.strip():
        raise ValueError(f"source={v!r}: expected a camera index (0) or a video file's path")
    return v.strip()


def is_camera(source: str) -> bool:
    return source.isdigit()


def open_video(source: str) -> cv2.VideoCapture | None:
    """A video file opened for reading, or None. Only an existing file: a source is never a URL
    or an image-sequence pattern for OpenCV to go and fetch."""
    p = Path(source).expanduser()
    if not p.is_file():
        return None
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        cap.release()
        return None
    return cap


class Camera:
    """The one camera the studio holds open, shared by preview and capture (a device is opened
    once: a second open of it fails while the first streams), and closed IDLE_S after its
    last use."""

    def __init__(self):
        self._lock = threading.Lock()
        self._cap: cv2.VideoCapture | None = None
        self._index: int | None = None
        self._last = 0.0
        self._closer: threading.Thread | None = None

    @contextmanager
    def use(self, index: int, wait: float = -1) -> Iterator[cv2.VideoCapture | None]:
        """The camera opened (None if it does not open); TimeoutError when another holds it
        longer than `wait` seconds."""
        if not self._lock.acquire(timeout=wait):
            raise TimeoutError(index)
        try:
            if self._index != index:
                self._close()
                cap = cv2.VideoCapture(index)
                if cap.isOpened():
                    # the newest frame, not one queued since the last preview
                    cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
                    self._cap, self._index = cap, index
                else:
                    cap.release()
            yield self._cap
        finally:
            self._last = time.monotonic()
            if self._cap is not None and (self._closer is None or not self._closer.is_alive()):
                self._closer = threading.Thread(target=self._close_when_idle, daemon=True)
                self._closer.start()
            self._lock.release()

    def _close(self) -> None:
        if self._cap is not None:
            self._cap.release()
        self._cap, self._index = None, None

    def _close_when_idle(self) -> None:
        while True:
            time.sleep(IDLE_S / 3)
            with self._lock:
                if self._cap is None:
                    return
                if time.monotonic() - self._last > IDLE_S:
                    self._close()
                    return


def frames(cap: cv2.VideoCapture, count: int, every: float, camera: bool
           ) -> Iterator[np.ndarray]:
    """Up to `count` frames, the k-th at `k * every` s: a camera's wall time since its first
    frame, or a video's timestamps (the first frame within half a frame of the time). Stops
    early where the source ends."""
    fps = cap.get(cv2.CAP_PROP_FPS) if not camera else 0.0
    fps = fps if math.isfinite(fps) and fps > 0 else 0.0
    half = 0.5 / fps if fps else 0.0
    start, i, k = None, 0, 0
    while k < count and cap.grab():  # grab without decoding: skipped frames cost little
        if camera:
            now = time.monotonic()
        else:
            ms = cap.get(cv2.CAP_PROP_POS_MSEC)  # the grabbed frame's own timestamp
            now = ms / 1000 if ms > 0 or i == 0 or not fps else i / fps
        start = now if start is None else start  # a video's first frame need not be at 0
        i += 1
        if now - start + half >= k * every:
            ok, bgr = cap.retrieve()
            if not ok:
                return
            yield bgr
            k += 1


def stamp_for(folder: Path) -> str:
    """Now in UTC, one second later for each capture of the same second already there, so a
    capture never replaces a frame."""
    t = datetime.now(UTC)
    while any(folder.glob(f"capture_{t:%Y%m%dT%H%M%S}_*")):
        t += timedelta(seconds=1)
    return f"{t:%Y%m%dT%H%M%S}"


def _as_label(p: Mapping, label: str) -> dict:
    """A proposal taught to be `label`: its score is its own for `label` where it has one; its
    probabilities for the other classes no longer say anything."""
    probs = p.get("probs") or {}
    score = probs.get(label) if label in probs else p.get("score") if p.get("label") == label \
        else None
    return {"bbox": list(p["bbox"]), "label": label, "score": score}


def _box(bbox, label: str, score, w: int, h: int) -> AuditBox | None:
    """The proposal's box inside the image (the audit refuses one outside it), or None."""
    x, y, bw, bh = (float(v) for v in bbox)
    x0, y0, x1, y1 = max(0.0, x), max(0.0, y), min(float(w), x + bw), min(float(h), y + bh)
    if x1 <= x0 or y1 <= y0:
        return None
    return AuditBox(label, (x0, y0, x1 - x0, y1 - y0), "proposal", score, False)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _error(msg: str, status: int = 400) -> JSONResponse:
    return JSONResponse({"error": msg}, status_code=status)


def _jpeg(bgr: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", bgr)
    if not ok:
        raise ValueError("OpenCV cannot encode this frame as JPEG")
    return buf.tobytes()


def _unwritable(data: StudioData, ask: Ask) -> str | None:
    folder = data.root / "images" / ask.split
    if not folder.resolve().is_relative_to(data.root):  # a symlink out: not ours to fill
        return f"split={ask.split}: {folder} leads out of the dataset"
    why = cannot_write(folder, "folder")
    if why:
        return f"split={ask.split}: cannot write {folder} ({why.removeprefix(f'{folder}: ')})"
    if ask.label is not None:
        why = cannot_write(data.audit_path, "file")
        if why:
            return f"cannot write the audit file {data.audit_path} ({why})"
    return None


def make_capture_router(data: StudioData) -> APIRouter:
    """The Capture page's API and the page itself, to include in the studio's app."""
    router = APIRouter()
    camera = Camera()
    busy = threading.Lock()  # one capture at a time: one camera, and names that never collide

    @contextmanager
    def opened(source: str, wait: float = -1):
        if is_camera(source):
            with camera.use(int(source), wait) as cap:
                yield cap
            return
        cap = open_video(source)
        try:
            yield cap
        finally:
            if cap is not None:
                cap.release()

    def keep(ask: Ask, folder: Path, name: str, bgr: np.ndarray) -> dict:
        buf = _jpeg(bgr)
        path = write_file(folder / name, buf)
        data.add(ask.split, path)
        # proposals of the frame as saved, so they match what the editor shows
        saved = cv2.imdecode(np.frombuffer(buf, np.uint8), cv2.IMREAD_COLOR)
        props = data.proposals(ask.split, name, saved)
        n = 0
        if ask.label is not None:
            props[:] = [_as_label(p, ask.label) for p in props]  # the kept list: teach the review
            h, w = saved.shape[:2]
            boxes = tuple(b for p in props
                          if (b := _box(p["bbox"], ask.label, p["score"], w, h)) is not None)
            save_frame(data.audit_path, ask.split, name,
                       FrameAudit(w, h, boxes, (ask.label,), (), ask.who, _now()))
            n = len(boxes)
        return {"split": ask.split, "name": name, "boxes": n, "proposals": len(props)}

    def run(ask: Ask) -> JSONResponse | dict:
        why = _unwritable(data, ask)
        if why:
            return _error(why)
        folder = data.root / "images" / ask.split
        with opened(ask.source) as cap:
            if cap is None:
                return _error(f"source={ask.source}: cannot open")
            stamp, got = stamp_for(folder), []
            for k, bgr in enumerate(frames(cap, ask.count, ask.every, is_camera(ask.source))):
                got.append(keep(ask, folder, f"capture_{stamp}_{k:03d}.jpg", bgr))
        return {"captured": got, "left_unread": ask.count - len(got)}

    @router.post("/api/capture")
    async def capture(request: Request):
        try:
            body = await request.json()
        except ValueError:
            return _error("the body is not JSON")
        try:
            ask = parse_ask(body, data)
        except ValueError as e:
            return _error(str(e))
        if not busy.acquire(blocking=False):
            return _error("a capture is running already; wait for it to finish", 409)
        try:  # a capture takes count x every seconds: off the event loop
            return await run_in_threadpool(run, ask)
        except ValueError as e:
            return _error(str(e))
        finally:
            busy.release()

    @router.get("/api/capture/preview")
    def preview(source: str = "0"):
        try:
            src = _source(source)
            with opened(src, wait=1.0) as cap:
                ok, bgr = cap.read() if cap is not None else (False, None)
                if cap is None or not ok:
                    return _error(f"source={src}: cannot open")
                return Response(_jpeg(bgr), media_type="image/jpeg",
                                headers={"Cache-Control": "no-store"})
        except ValueError as e:
            return _error(str(e))
        except TimeoutError:
            return _error(f"source={source}: the camera is busy capturing", 409)

    @router.get("/capture", response_class=HTMLResponse)
    def page():
        return HTMLResponse((STATIC / "capture.html").read_text())

    return router

