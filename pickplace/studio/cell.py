"""The Cell page's API over a `Console` (pickplace/arm/console.py); the names are contracts.

`GET /api/cell/state`, `POST /api/cell/start` (`{"source"?, "continuous"?, "confirm"?}`),
`POST /api/cell/pause`, `/resume`, `/abort`, `/home`, `GET /api/cell/stream` (the live view)
and the page `/cell`.

The live view is MJPEG (`multipart/x-mixed-replace`), not a WebSocket: an `<img>` shows it with
no script and no decoder, every browser and `curl` read it, and a watcher that falls behind
simply gets the newest frame next. The state the page prints beside it is JSON it polls.

One arm, many watchers: any tab sees the stream and the state; one controls. The first tab to
press a control holds it (its `X-Cell-Client` id) while it keeps asking for the state; another
tab gets 409 "controlled by another tab" for everything but Abort, which anyone may press while
anything moves. A tab that has not been heard from for `lease_s` gives control up.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import cv2
import numpy as np
from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import HTMLResponse, JSONResponse, StreamingResponse

from pickplace.arm.console import Busy, Console
from pickplace.arm.record import draw_look
from pickplace.errors import UserError

STATIC = Path(__file__).resolve().parent / "static"
BOUNDARY = "frame"
VIEW_W = 800  # the live view's width in pixels (the frame is scaled to it)


class Lease:
    """Which tab controls the cell: the last one to control it, while it keeps polling."""

    def __init__(self, lease_s: float):
        self.lease_s, self.holder, self.seen = lease_s, None, 0.0
        self.lock = threading.Lock()

    def who(self, client: str | None) -> str:
        """"you", "another" or "nobody", as `client` sees it; hearing from the holder renews."""
        with self.lock:
            now = time.monotonic()
            if self.holder is not None and now - self.seen > self.lease_s:
                self.holder = None
            if self.holder is None:
                return "nobody"
            if client == self.holder:
                self.seen = now
                return "you"
            return "another"

    def take(self, client: str | None) -> bool:
        if not client:
            return False
        if self.who(client) == "another":
            return False
        with self.lock:
            self.holder, self.seen = client, time.monotonic()
        return True


class View:
    """The live view's frames: one thread draws the console's view `fps` times a second while
    anyone watches (one drawing however many watch), each watcher takes every new JPEG."""

    def __init__(self, console: Console, fps: float):
        self.c, self.dt = console, 1.0 / fps
        self.jpeg, self.n, self.asked = b"", 0, 0.0
        self.cond = threading.Condition()
        self.thread: threading.Thread | None = None

    def next(self, last: int, wait_s: float = 1.0) -> tuple[int, bytes]:
        """The first frame after number `last` (within `wait_s`, else the newest)."""
        with self.cond:
            self.asked = time.monotonic()
            if self.thread is None or not self.thread.is_alive():
                self.thread = threading.Thread(target=self._draw, name="cell-view", daemon=True)
                self.thread.start()
            self.cond.wait_for(lambda: self.n > last, wait_s)
            return self.n, self.jpeg

    def _draw(self) -> None:
        due = time.monotonic()
        while time.monotonic() - self.asked < 2.0:  # nobody watching for 2 s: stop drawing
            try:
                jpeg = self.render()
            except Exception as e:  # the view goes on, saying why, whatever one frame did
                jpeg = placeholder(f"the view could not be drawn: {type(e).__name__}: {e}")
            with self.cond:
                self.jpeg, self.n = jpeg, self.n + 1
                self.cond.notify_all()
            due = max(due + self.dt, time.monotonic() - self.dt)  # a deadline: drawing takes time
            time.sleep(max(0.0, due - time.monotonic()))

    def render(self) -> bytes:
        v = self.c.view()
        s = self.c.state()
        img = v.get("frame")
        if img is None:
            img = np.full((450, VIEW_W, 3), 60, np.uint8)
        scale = VIEW_W / img.shape[1]
        out = draw_look(img, v.get("dets") or [], v.get("picks") or [], v.get("done") or set(),
                        scale, v.get("active"), scores=True)
        if v.get("tool_px") is not None:  # the tool, where the cell thinks it is
            x, y = (round(c * scale) for c in v["tool_px"])
            z = s["arm"]["position"][2]
            cv2.drawMarker(out, (x, y), (255, 200, 0), cv2.MARKER_TILTED_CROSS, 18, 2, cv2.LINE_AA)
            cv2.putText(out, f"tool z{z:.0f}" if z is not None else "tool", (x + 10, y - 8),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 200, 0), 1, cv2.LINE_AA)
        hud(out, s, v)
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, 80])
        return buf.tobytes() if ok else b""


async def json_body(request: Request, refuse=None):
    """The request's JSON object ({} for none); a malformed one raises ValueError, or with
    `refuse` is answered 400 by it."""
    raw = await request.body()
    try:
        b = json.loads(raw) if raw.strip() else {}
        why = None if isinstance(b, dict) else "the body must be a JSON object"
    except ValueError:
        why = "the body is not JSON"
    if why is None:
        return b
    if refuse is None:
        raise ValueError(why)
    return refuse(400, why)


def placeholder(text: str) -> bytes:
    img = np.full((450, VIEW_W, 3), 60, np.uint8)
    cv2.putText(img, text[:110], (10, 225), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (80, 80, 230), 1,
                cv2.LINE_AA)
    return cv2.imencode(".jpg", img)[1].tobytes()


def hud(img: np.ndarray, s: dict, v: dict) -> None:
    """A strip along the top: the state, the pick in progress, the line in flight, the clock
    (so a frozen view shows as a frozen clock)."""
    arm = s["arm"]
    text = (f"{s['state'].upper()}  {s['picks_done']}/{s['picks_planned']} picks"
            + (f"  pick {s['pick']}" if s.get("pick") else "")
            + (f"  > {arm['in_flight']}" if arm.get("in_flight") else "")
            + f"  {time.strftime('%H:%M:%S')}.{int(time.time() * 10) % 10}")
    cv2.rectangle(img, (0, 0), (img.shape[1], 22), (30, 30, 30), -1)
    col = {"fault": (60, 60, 230), "paused": (0, 200, 255), "running": (90, 220, 90)}.get(
        s["state"], (230, 230, 230))
    cv2.putText(img, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, col, 1, cv2.LINE_AA)


def make_cell_router(console: Console, lease: Lease, fps: float = 15.0) -> APIRouter:
    r = APIRouter()
    view = View(console, fps)

    def client(request: Request) -> str | None:
        return request.headers.get("x-cell-client")

    def refuse(status: int, why: str, **more) -> JSONResponse:
        return JSONResponse({"error": why, **more}, status_code=status)

    @r.get("/api/cell/state")
    def state(request: Request):
        return {**console.state(), "control": lease.who(client(request))}

    def control(request: Request, act):
        if not lease.take(client(request)):
            return refuse(409, "controlled by another tab" if client(request)
                          else "a control needs the X-Cell-Client header (the page sends it)")
        try:
            act()
        except PermissionError as e:  # a real port: the page asks the person, then sends confirm
            return refuse(409, f"{e}: confirm first", confirm=str(e))
        except (Busy, UserError) as e:
            return refuse(409, str(e))
        return {**console.state(), "control": "you"}

    @r.post("/api/cell/start")
    async def start(request: Request):
        b = await json_body(request, refuse)
        if isinstance(b, JSONResponse):
            return b
        src = b.get("source")
        if src is not None and str(src) != console.source:
            return refuse(400, f"source={src}: this cell watches {console.source} (restart the "
                          "studio with source= to change it)")
        return control(request, lambda: console.start(b.get("continuous") is True,
                                                      b.get("confirm") is True))

    @r.post("/api/cell/home")
    async def home(request: Request):
        b = await json_body(request, refuse)
        if isinstance(b, JSONResponse):
            return b
        return control(request, lambda: console.home(b.get("confirm") is True))

    @r.post("/api/cell/pause")
    def pause(request: Request):
        return control(request, console.pause)

    @r.post("/api/cell/resume")
    def resume(request: Request):
        return control(request, console.resume)

    @r.post("/api/cell/abort")
    def abort():  # anyone, always: the one button that must never be refused
        stopped = console.abort()
        return {**console.state(), "aborted": stopped}

    @r.get("/api/cell/stream")
    async def stream(request: Request):
        async def frames():
            last = 0
            while not await request.is_disconnected():
                n, jpeg = await run_in_threadpool(view.next, last)
                if n > last and jpeg:
                    last = n
                    yield (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                           f"Content-Length: {len(jpeg)}\r\n\r\n").encode() + jpeg + b"\r\n"

        return StreamingResponse(frames(), media_type=f"multipart/x-mixed-replace; "
                                 f"boundary={BOUNDARY}", headers={"Cache-Control": "no-store"})

    @r.get("/api/cell/frame.jpg")
    def still():  # one frame of the view (a screenshot, a test)
        from fastapi.responses import Response

        try:
            jpeg = view.render()
        except Exception as e:
            jpeg = placeholder(f"the view could not be drawn: {type(e).__name__}: {e}")
        return Response(jpeg, media_type="image/jpeg")

    r.get("/cell", response_class=HTMLResponse)(
        lambda: HTMLResponse((STATIC / "cell.html").read_text()))
    return r

