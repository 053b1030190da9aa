"""The studio's FastAPI app: the JSON API the page uses (the names are contracts) and the page.

`GET /api/frames`, `GET /api/frames/{split}/{name}`, `PUT /api/frames/{split}/{name}` (boxes and
the classes the frame boxes in full, into the audit file), `GET /api/review` (every open
disagreement, worst first), `POST /api/review` (one decision: `{"id", "decision":
add|junk|other|skip, "label"}`), `GET /image/{split}/{name}`, and the pages `/`, `/editor`,
`/review`; with a cell (page=cell), `/cell` and `/api/cell/*` (studio/cell.py).
With a token, every request must carry it (`Authorization: Bearer T`, or `?token=T` for what a
page loads by URL, such as its images): 401 otherwise. A frame not in the dataset's index is 404
(so no path outside the root is ever served); a malformed PUT is 400 and writes nothing.
"""

from __future__ import annotations

import hmac
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

from pickplace.studio.capture import make_capture_router
from pickplace.studio.dataset import StudioData, counts_by_class

STATIC = Path(__file__).resolve().parent / "static"
PAGES = {"/": "frames.html", "/editor": "editor.html", "/review": "review.html"}


def make_app(data: StudioData | None, token: str | None = None, cell=None) -> FastAPI:
    """The app over `data` (None: no dataset, the Cell pages alone) and, with `cell` (the
    APIRouters of studio/cell.py and studio/calibrate.py), the Cell and Calibrate pages."""
    app = FastAPI(title="pickplace studio", docs_url=None, redoc_url=None, openapi_url=None)

    @app.middleware("http")
    async def need_token(request: Request, call_next):
        if token is not None:
            given = request.query_params.get("token") or ""
            auth = request.headers.get("authorization", "")
            if auth.lower().startswith("bearer "):
                given = auth[7:]
            if not hmac.compare_digest(given.encode(), token.encode()):
                return JSONResponse({"error": "a token is required"}, status_code=401)
        return await call_next(request)

    app.get("/studio.js")(lambda: FileResponse(STATIC / "studio.js",
                                                media_type="text/javascript"))
    for router in cell or []:
        app.include_router(router)
    pages = (["frames", "editor", "review", "capture"] if data is not None else []) + (
        ["cell", "calibrate"] if cell else [])
    app.get("/api/pages")(lambda: {"pages": pages})  # what the nav bar links to
    if data is None:
        return app
    _dataset_routes(app, data)
    return app


def _dataset_routes(app: FastAPI, data: StudioData) -> None:
    def missing(split: str, name: str) -> JSONResponse:
        return JSONResponse({"error": f"no frame {split}/{name}"}, status_code=404)

    @app.get("/api/frames")
    def frames():
        listing = data.listing()
        return {"root": str(data.root), "classes": data.classes, "frames": listing,
                "boxes": counts_by_class(listing),
                "reviewed": sum(f["reviewed"] for f in listing)}

    @app.get("/api/frames/{split}/{name}")
    def frame(split: str, name: str):
        f = data.frame(split, name)
        return f if f is not None else missing(split, name)

    @app.put("/api/frames/{split}/{name}")
    async def save(split: str, name: str, request: Request):
        if data.path(split, name) is None:
            return missing(split, name)
        try:
            body = await request.json()
        except ValueError:
            return JSONResponse({"error": "the body is not JSON"}, status_code=400)
        try:
            saved = data.save(split, name, body)
        except ValueError as e:
            return JSONResponse({"error": str(e)}, status_code=400)
        return {"saved": f"{split}/{name}", "boxes": len(saved.boxes),
                "exhaustive": list(saved.exhaustive)}

    @app.get("/api/review")
    def queue():
        return data.queue()

    @app.post("/api/review")
    async def decide(request: Request):
        try:
            body = await request.json()
        except ValueError:
            return JSONResponse({"error": "the body is not JSON"}, status_code=400)
        try:
            return data.decide(body)
        except ValueError as e:
            return JSONResponse({"error": str(e)}, status_code=400)
        except LookupError as e:
            return JSONResponse({"error": str(e.args[0])}, status_code=404)

    @app.get("/image/{split}/{name}")
    def image(split: str, name: str):
        p = data.path(split, name)
        return FileResponse(p) if p is not None else missing(split, name)

    app.include_router(make_capture_router(data))  # POST /api/capture, its preview, /capture

    def page(file: str):
        return lambda: HTMLResponse((STATIC / file).read_text())

    for url, file in PAGES.items():
        app.get(url, response_class=HTMLResponse)(page(file))
