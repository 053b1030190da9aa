"""The Calibrate page's API: the camera's markers on the cell's live frame (pixels -> cm) and the
hand-eye fit from jogging the arm onto the workspace corners (cm -> arm). The names are contracts.

`GET /api/calibrate?markers=&marker_cm=&size_cm=W,H`: the markers found on the current frame,
their ids and the reprojection error of the fit (mm). `GET /api/calibrate/frame.jpg` (same
query): the frame with the markers and the fitted workspace outline drawn. `POST
/api/calibrate/write` (`{"markers", "marker_cm", "size_cm"}`): writes the calibration file to
`studio.calibrate.out` (as `python -m pickplace.calibrate` writes it) and the cell uses it from
then on.

`GET /api/handeye`: the jog session (open, position, limits, step sizes), the four corners with
the arm position noted for each and, from three, the fit with each point's residual (mm).
`POST /api/handeye/open` (`{"confirm"}`), `/jog` (`{"dx","dy","dz"}` mm, or `{"x","y","z"}`),
`/here` (`{"corner": 0-3}`: the arm is on that marker's outer corner now), `/write` (the arm
transform file, to `studio.handeye.out`), `/close`. Every jog is limits-checked before it is
sent; a jog outside them is 400 and nothing moves. No request names a path: the files go where
the config says, so nothing is ever written outside what the person configured.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import HTMLResponse, JSONResponse, Response

from pickplace.arm.console import Busy, Console
from pickplace.arm.handeye import CORNERS, corners_cm, fit_pairs, write_transform
from pickplace.errors import UserError
from pickplace.studio.cell import STATIC, Lease, json_body

VIEW_W = 800


def _settings(q, defaults: dict) -> tuple[str, float, tuple[float, float]]:
    """markers, marker_cm, size_cm from a query or body, else the configured ones."""
    markers = str(q.get("markers") or defaults["markers"])
    try:
        marker_cm = float(q.get("marker_cm") or defaults["marker_cm"])
        size = q.get("size_cm") or defaults["size_cm"]
        size_cm = tuple(float(v) for v in (size.split(",") if isinstance(size, str) else size))
    except (TypeError, ValueError):
        raise ValueError("marker_cm and size_cm=W,H must be numbers") from None
    if len(size_cm) != 2 or min(size_cm) <= 0 or marker_cm <= 0 or 2 * marker_cm > min(size_cm):
        raise ValueError("size_cm must be two positive numbers and marker_cm at most half the "
                         "shorter side")
    from pickplace.vision.calibration import DICTIONARIES

    if markers not in DICTIONARIES:
        raise ValueError(f"markers={markers}: not an ArUco dictionary this knows")
    return markers, marker_cm, size_cm  # type: ignore[return-value]


def measure(bgr: np.ndarray, markers: str, marker_cm: float, size_cm) -> dict:
    """The markers in `bgr` and, with all four, the calibration and its error."""
    from pickplace.vision.calibration import CORNER_NAMES, IDS, detect_markers, fit_calibration

    found = detect_markers(bgr, markers)
    h, w = bgr.shape[:2]
    out = {"image_size": [w, h], "markers": markers, "marker_cm": marker_cm,
           "size_cm": list(size_cm),
           "found": [{"id": int(i), "corner": CORNER_NAMES[i] if i in IDS else None,
                      "corners_px": np.asarray(c).round(2).tolist()}
                     for i, c in sorted(found.items())],
           "missing": [int(i) for i in IDS if i not in found], "ok": False}
    try:
        cal = fit_calibration(found, (w, h), size_cm, marker_cm, markers)
    except UserError as e:
        out["why"] = str(e)
        return out
    out.update(ok=True, reprojection_error_mm={"median": cal.error_mm[0], "max": cal.error_mm[1]},
               px_per_cm=cal.px_per_cm, calibration=cal)
    return out


def draw(bgr: np.ndarray, m: dict) -> np.ndarray:
    """The frame with each marker outlined and its id, and the fitted workspace outline."""
    k = VIEW_W / bgr.shape[1]
    img = cv2.resize(bgr, (VIEW_W, round(bgr.shape[0] * k)), interpolation=cv2.INTER_AREA)
    for f in m["found"]:
        pts = (np.asarray(f["corners_px"]) * k).round().astype(np.int32)
        col = (40, 170, 40) if f["corner"] else (0, 140, 255)
        cv2.polylines(img, [pts], True, col, 2, cv2.LINE_AA)
        cv2.putText(img, f"{f['id']}", tuple(int(v) for v in pts.mean(axis=0)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2, cv2.LINE_AA)
    if m["ok"]:
        from pickplace.vision.calibration import apply_homography

        cm_to_px = np.linalg.inv(m["calibration"].px_to_cm)
        ws = apply_homography(cm_to_px, corners_cm(m["size_cm"])) * k
        cv2.polylines(img, [ws.round().astype(np.int32)], True, (255, 120, 0), 2, cv2.LINE_AA)
    return img


def make_calibrate_router(console: Console, lease: Lease, cal: dict, handeye: dict) -> APIRouter:
    """`cal`: studio.calibrate (markers, marker_cm, size_cm, out); `handeye`: studio.handeye
    (out, steps)."""
    r = APIRouter()
    here: dict[int, list[float]] = {}  # corner -> the arm xyz noted there
    size = {"cm": tuple(float(v) for v in cal["size_cm"])}  # the corners' cm: the last written

    def bad(status: int, why: str, **more) -> JSONResponse:
        return JSONResponse({"error": why, **more}, status_code=status)

    def frame() -> np.ndarray | None:
        return console.feed.current()

    @r.get("/calibrate", response_class=HTMLResponse)
    def page():
        return HTMLResponse((STATIC / "calibrate.html").read_text())

    def measured(q) -> tuple[np.ndarray, dict] | JSONResponse:
        """(the current frame, its markers measured with `q`'s settings), or the refusal."""
        bgr = frame()
        if bgr is None:
            return bad(409, "no frame from the source yet")
        try:
            return bgr, measure(bgr, *_settings(q, cal))
        except ValueError as e:
            return bad(400, str(e))

    @r.get("/api/calibrate")
    def markers(request: Request):
        got = measured(request.query_params)
        if isinstance(got, JSONResponse):
            return got
        m = {k: v for k, v in got[1].items() if k != "calibration"}
        return {**m, "out": str(cal["out"]), "in_use": console.calibration_in_use()}

    @r.get("/api/calibrate/frame.jpg")
    def view(request: Request):
        got = measured(request.query_params)
        if isinstance(got, JSONResponse):
            return got
        bgr, m = got
        ok, buf = cv2.imencode(".jpg", draw(bgr, m), [cv2.IMWRITE_JPEG_QUALITY, 85])
        return Response(buf.tobytes(), media_type="image/jpeg",
                        headers={"Cache-Control": "no-store"})

    def mine(request: Request) -> JSONResponse | None:
        if not lease.take(request.headers.get("x-cell-client")):
            return bad(409, "controlled by another tab")
        return None

    @r.post("/api/calibrate/write")
    async def write(request: Request):
        if (no := mine(request)) is not None:
            return no
        try:
            b = await json_body(request)
        except ValueError as e:
            return bad(400, str(e))
        if console.status == "running" and console.what == "job":
            return bad(409, "a job is running: write the calibration between jobs")
        got = await run_in_threadpool(measured, b)  # marker detection: off the event loop
        if isinstance(got, JSONResponse):
            return got
        m = got[1]
        if not m["ok"]:
            return bad(409, m["why"])
        from pickplace.vision.calibration import write_calibration

        out = write_calibration(cal["out"], m["calibration"], console.source)
        size["cm"] = tuple(m["size_cm"])
        console.use_calibration(str(out))
        return {"written": str(out), "reprojection_error_mm": m["reprojection_error_mm"],
                "px_per_cm": m["px_per_cm"], "in_use": console.calibration_in_use()}

    def fitted() -> dict | None:
        if len(here) < 3:
            return None
        ks = sorted(here)
        try:
            f = fit_pairs([corners_cm(size["cm"])[k] for k in ks], [here[k] for k in ks])
        except ValueError as e:
            return {"error": str(e)}
        f["corners"] = ks
        return f

    def handeye_state(request: Request | None = None) -> dict:
        st = console.state()
        lim = console.lay.limits
        cs = corners_cm(size["cm"])
        return {"open": console.jogging is not None, "state": st["state"], "fault": st["fault"],
                "position": st["arm"]["position"] if console.jogging is not None else None,
                "limits": {"x": list(lim.x), "y": list(lim.y), "z": list(lim.z),
                           "reach": list(lim.reach) if lim.reach else None},
                "steps": [float(v) for v in handeye["steps"]], "confirm": st["confirm"],
                "corners": [{"corner": i, "name": CORNERS[i], "ws_cm": list(cs[i]),
                             "arm": here.get(i)} for i in range(4)],
                "fit": fitted(), "out": str(handeye["out"]),
                "control": lease.who(request.headers.get("x-cell-client")) if request else None}

    @r.get("/api/handeye")
    def state(request: Request):
        return handeye_state(request)

    @r.post("/api/handeye/open")
    async def open_(request: Request):
        if (no := mine(request)) is not None:
            return no
        try:
            b = await json_body(request)
            # homing takes seconds: in a worker thread, so an Abort is heard meanwhile
            await run_in_threadpool(console.jog_open, b.get("confirm") is True)
        except PermissionError as e:
            return bad(409, f"{e}: confirm first", confirm=str(e))
        except (Busy, ValueError) as e:
            return bad(409, str(e))
        except Exception as e:  # an arm that will not home: the page says why
            return bad(409, f"the arm did not connect: {e}")
        return handeye_state(request)

    @r.post("/api/handeye/jog")
    async def jog(request: Request):
        if (no := mine(request)) is not None:
            return no
        try:
            b = await json_body(request)
            pos = console.jogging.runner.pos if console.jogging is not None else None
            if pos is None:
                raise Busy("connect the arm for jogging first")
            try:  # an axis not given (or null: an empty field) stays where it is
                if any(b.get(k) is not None for k in ("x", "y", "z")):
                    xyz = [pos[i] if b.get(a) is None else float(b[a])
                           for i, a in enumerate("xyz")]
                else:
                    xyz = [pos[i] + float(b.get(f"d{a}") or 0.0) for i, a in enumerate("xyz")]
            except (TypeError, ValueError):
                raise ValueError("x, y, z and dx, dy, dz must be numbers (mm)") from None
            await run_in_threadpool(console.jog_to, xyz)  # the move: an Abort is heard meanwhile
        except ValueError as e:
            return bad(400, str(e))
        except Busy as e:
            return bad(409, str(e))
        except Exception as e:  # a fault: the session is closed, the page says why
            return bad(409, f"fault: {e}")
        return handeye_state(request)

    @r.post("/api/handeye/here")
    async def mark(request: Request):
        if (no := mine(request)) is not None:
            return no
        try:
            k = int((await json_body(request)).get("corner"))
        except (TypeError, ValueError):
            return bad(400, "corner must be 0, 1, 2 or 3")
        if k not in range(4):
            return bad(400, "corner must be 0, 1, 2 or 3")
        if console.jogging is None:
            return bad(409, "connect the arm for jogging first")
        here[k] = [float(v) for v in console.jogging.runner.pos]
        return handeye_state(request)

    @r.post("/api/handeye/write")
    def write_handeye(request: Request):
        if (no := mine(request)) is not None:
            return no
        f = fitted()
        if f is None or "error" in f:
            return bad(409, f["error"] if f else "note at least 3 corners first")
        f = {k: v for k, v in f.items() if k != "corners"}
        path = write_transform(Path(handeye["out"]), f)
        return {**handeye_state(request), "written": str(path)}

    @r.post("/api/handeye/close")
    def close(request: Request):  # a plain def: FastAPI runs it in a worker thread
        if (no := mine(request)) is not None:
            return no
        console.jog_close()
        return handeye_state(request)

    return r
