"""The studio's speed against its targets (frames page first paint <= 1 s on 200 frames, a frame's
save <= 100 ms, a frame's proposals <= 0.5 s on one core), each beside a baseline.

    .venv/bin/python benchmarks/studio.py [--data DIR] [--weights DIR ...] [--paints 7]
        [--saves 50] [--frames 30] [--out FILE.md]

One run, one markdown table (median, min-max, n, target, baseline):
- a 200-frame look=tray dataset (1280x720; 168 train + 32 scenes frames) is made under --data, or
  reused when its meta records the same settings;
- proposals in this process, one thread everywhere (cv2.setNumThreads(1), onnxruntime threads=1),
  decoding excluded, one call per frame over --frames frames: the robust extractor, a heatnet export
  and an extractor + classifier export, as `weights=` loads them (`predictor_from`). --weights
  folders are used by their task; else checkpoints/demo for the classifier when there, else real but
  untrained exports (tests/conftest.py's recipe; the heatnet at configs/model/heatnet.yaml's size,
  since time depends on the net's shape, not on its training). Baseline: the extractor alone;
- the real command, `python -m pickplace.studio data=yolo data.root=DIR port=0 ...`, pinned to one
  core when os.sched_setaffinity exists (this process and the browser on the others); GET of a
  frame while the warm-up thread still proposes (proposals made by the request), the warm-up of
  all 200 frames, then GET of a frame (cached), GET /api/frames and GET /api/review over the 200
  proposed frames, on one keep-alive connection (as the page's fetches);
- the frames page in headless Debian chromium (playwright), a fresh context each load, one
  unmeasured load first: from navigation start to the grid holding every card and the progress
  line saying "of 200 frames reviewed" (the page's performance.now()), its first contentful
  paint, when the thumbnails in view are in, and (the studio's page) when /api/frames answered:
  the rest of the grid's time is the page's own script and layout. Baseline: the same page as a
  static HTML file (its CSS, 200 <img> cards, the counts written in) from `python -m http.server`
  pinned to the studio's core;
- PUT of a frame (its boxes + one drawn box) over HTTP, on --saves frames. Baselines: json.dumps +
  open/write of the same audit document in this process (no lock, no re-read, no rename), and a
  PUT on a frame not in the dataset (404 before any work: the HTTP round trip alone), on the
  keep-alive connection and on a fresh one each.
The machine is shared and noisy: read the medians.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import quote, urlsplit

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from pickplace.atomic import write_file  # noqa: E402

N_TRAIN, N_SCENES = 168, 32  # 200 frames
PX_PER_CM = 40.0  # configs/data/tray.yaml's: the scale the extractor filters sizes at
DEMO = ROOT / "checkpoints" / "demo"
READY = """n => {
  const ok = document.querySelectorAll('#grid .card').length === n &&
    (document.getElementById('progress')?.textContent || '').includes(`of ${n} frames reviewed`);
  if (ok && window.__ready === undefined) window.__ready = performance.now();
  return ok;
}"""
PAINT = """() => {
  const p = performance.getEntriesByType('paint').find(e => e.name === 'first-contentful-paint');
  return [p ? p.startTime : null, window.__ready];
}"""
THUMBS = """() => {
  const seen = [...document.querySelectorAll('#grid img')]
    .filter(i => i.getBoundingClientRect().top < innerHeight);
  const ok = seen.length > 0 && seen.every(i => i.complete && i.naturalWidth > 0);
  if (ok && window.__thumbs === undefined) window.__thumbs = performance.now();
  return ok;
}"""
LISTED = """() => {
  const r = performance.getEntriesByType('resource').find(e => e.name.includes('/api/frames'));
  return [r ? r.responseEnd : null, window.__thumbs];
}"""


def log(msg: str) -> None:
    print(f"studio bench: {msg}", file=sys.stderr, flush=True)


# ---- the dataset ---------------------------------------------------------------------------

def dataset(out: Path) -> Path:
    """200 look=tray frames at `out`, made unless its meta records the same settings."""
    from pickplace.data.synth import build, write
    from pickplace.data.synth.generate import config_dict
    from pickplace.data.synth.settings import look_config

    cfg = look_config("tray", [f"n_train={N_TRAIN}", f"n_scenes={N_SCENES}"])
    meta = out / "meta" / "train.json"
    if meta.is_file() and json.loads(meta.read_text()).get("config") == config_dict(cfg):
        log(f"reusing {out}")
        return out.resolve()
    log(f"making {N_TRAIN + N_SCENES} look=tray frames at {out} (once)")
    t0 = time.perf_counter()
    write(cfg, build(cfg), out)
    log(f"made in {time.perf_counter() - t0:.0f} s")
    return out.resolve()


def frame_list(root: Path) -> list[tuple[str, str]]:
    """Every (split, name), in the studio's own index order (splits sorted, names sorted)."""
    return [(s, p.name) for s in sorted(p.name for p in (root / "images").iterdir())
            for p in sorted((root / "images" / s).glob("*.jpg"))]


# ---- proposals, in this process --------------------------------------------------------------

def _train_config(overrides: list[str]) -> dict:
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from pickplace.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("train", overrides=overrides, return_hydra_config=True)
    return OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]),
                                  resolve=True)


def untrained_exports(base: Path) -> dict[str, Path]:
    """{"classifier", "heatnet"}: real exports (written by the export code) of untrained nets;
    tests/conftest.py's recipe, but the heatnet at its configured size."""
    import torch
    from omegaconf import OmegaConf

    from pickplace.models import MLP
    from pickplace.models.heatnet import HeatNet
    from pickplace.training import checkpoint
    from pickplace.training.export import export, export_checkpoint
    from pickplace.training.kfold import classify_arch

    torch.manual_seed(0)
    torch.set_num_threads(1)
    cfg = _train_config([])
    size, classes = int(cfg["preprocess"]["size"]), list(cfg["data"]["classes"])
    hidden = int(cfg["hidden"])
    ck = {"task": "classify", "model": "mlp",
          "arch": classify_arch(OmegaConf.create(cfg), hidden, size * size, len(classes)),
          "state_dict": MLP(size * size, hidden, len(classes)).state_dict(),
          "hidden": hidden, "input_size": size, "preprocess": dict(cfg["preprocess"]),
          "classes": classes, "thresholds": {c: 0.5 for c in classes}, "config": cfg,
          "metrics": {"cv_accuracy_mean": 0.5}}
    (base / "run").mkdir(parents=True)
    checkpoint.save(base / "run" / "model.pt", ck)  # the one writer, its format
    mlp = export(base / "run", base / "classifier")
    dcfg = _train_config(["task=detect"])
    m = dcfg["model"]
    net = HeatNet(len(classes), tuple(m["channels"]), int(m["blocks"]))
    dk = {"state_dict": net.state_dict(), "classes": classes, "config": dcfg,
          "px_per_cm": float(m["px_per_cm"]), "thresholds": {c: 0.3 for c in classes},
          "metrics": {"steps": 0, "held_out": None, "train_seconds": 0.0}}
    heat = export_checkpoint({**dk, "task": "detect"}, base / "run", base / "heatnet")
    return {"classifier": mlp, "heatnet": heat}


def exports(given: list[Path], work: Path) -> dict[str, tuple[Path, str]]:
    """{"classifier"|"heatnet": (folder, where it came from)}."""
    out: dict[str, tuple[Path, str]] = {}
    for d in given:
        meta = d / "pickplace.json"
        if not meta.is_file():
            raise SystemExit(f"studio bench: --weights {d}: no pickplace.json (not an export)")
        kind = "heatnet" if json.loads(meta.read_text()).get("task") == "detect" else "classifier"
        out[kind] = (d, f"--weights {d}")
    if "classifier" not in out and (DEMO / "pickplace.json").is_file():
        out["classifier"] = (DEMO, "checkpoints/demo")
    if len(out) < 2:
        log("building untrained exports (time does not depend on training)")
        made = untrained_exports(work / "exports")
        for k, p in made.items():
            out.setdefault(k, (p, "untrained, real export"))
    return out


def proposal_times(root: Path, frames: list[tuple[str, str]], n: int, ex: dict
                   ) -> dict[str, list[float]]:
    """Seconds per frame of each proposer (decoding excluded), and of decoding."""
    import cv2
    from omegaconf import OmegaConf

    from pickplace.runtime.load import predictor_from
    from pickplace.studio.proposals import export_proposals, extractor_proposals
    from pickplace.vision.extractors import make_extractor
    from pickplace.vision.image import read_image

    cv2.setNumThreads(1)
    proposers = {"robust": extractor_proposals(make_extractor({"name": "robust"}, PX_PER_CM))}
    for kind in ("heatnet", "classifier"):
        pred = predictor_from(OmegaConf.create({"weights": str(ex[kind][0]), "threads": 1,
                                                "detector": "auto"}), "studio")
        proposers[kind] = export_proposals(pred)
    picked = frames[:: max(len(frames) // n, 1)][:n]
    times: dict[str, list[float]] = {k: [] for k in (*proposers, "decode")}
    for split, name in picked:
        t0 = time.perf_counter()
        bgr = read_image(root / "images" / split / name)
        times["decode"].append(time.perf_counter() - t0)
        for k, fn in proposers.items():
            if len(times[k]) == 0:
                fn(bgr)  # warm-up: allocations, onnxruntime's first run
            t0 = time.perf_counter()
            fn(bgr)
            times[k].append(time.perf_counter() - t0)
    return times


# ---- the server ----------------------------------------------------------------------------

def pinned(core: int | None):
    return None if core is None else (lambda: os.sched_setaffinity(0, {core}))


def start(cmd: list[str], core: int | None, work: Path, tag: str
          ) -> tuple[subprocess.Popen, str, float]:
    """A server subprocess (on `core`), its first stdout line and when that came."""
    with open(work / f"{tag}.stderr", "w") as err:  # the child keeps its own copy
        p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT),
                                  "PYTHONUNBUFFERED": "1"}, preexec_fn=pinned(core))
    line = p.stdout.readline().strip()
    if not line:
        p.wait(10)
        raise SystemExit(f"studio bench: {tag} did not start: "
                         f"{(work / f'{tag}.stderr').read_text()[-2000:]}")
    return p, line, time.perf_counter()


def stop(p: subprocess.Popen) -> None:
    p.terminate()
    try:
        p.wait(10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


class Client:
    """One keep-alive HTTP connection (as a page's fetches use); each call timed."""

    def __init__(self, url: str):
        u, self.url = urlsplit(url), url
        self.conn = http.client.HTTPConnection(u.hostname, u.port, timeout=120)

    def call(self, method: str, path: str, body=None) -> tuple[int, object, float]:
        data = None if body is None else json.dumps(body).encode()
        head = {"Content-Type": "application/json"} if data is not None else {}
        for again in (True, False):
            t0 = time.perf_counter()
            try:
                self.conn.request(method, path, data, head)
                r = self.conn.getresponse()
                raw = r.read()
                break
            except (BrokenPipeError, ConnectionResetError, http.client.RemoteDisconnected):
                self.conn.close()  # the server closed an idle keep-alive: once more, anew
                if not again:
                    raise
        dt = time.perf_counter() - t0
        return r.status, json.loads(raw) if raw else None, dt

    def get(self, path: str) -> tuple[object, float]:
        status, d, dt = self.call("GET", path)
        if status != 200:
            raise SystemExit(f"studio bench: GET {path}: {status} {d}")
        return d, dt


def frame_url(split: str, name: str) -> str:
    return f"/api/frames/{quote(split)}/{quote(name)}"


def timed_gets(c: Client, path: str, n: int) -> list[float]:
    return [c.get(path)[1] for _ in range(n)]


def wait_proposed(c: Client, n_frames: int, since: float, expect: float, limit: float = 120
                  ) -> float:
    """When (perf_counter) GET /api/review first says every frame is proposed. Each poll is a
    whole queue, on the warm-up's core: none before `expect` s after `since`, then every 0.5 s."""
    time.sleep(max(0.0, since + expect - time.perf_counter()))
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < limit:
        if c.get("/api/review")[0]["proposed"] == n_frames:
            return time.perf_counter()
        time.sleep(0.5)
    raise SystemExit(f"studio bench: the warm-up did not propose {n_frames} frames in {limit} s")


# ---- the browser ---------------------------------------------------------------------------

def page_loads(url: str, n_frames: int, n: int) -> tuple[dict[str, list[float]], str]:
    """Navigation start -> grid complete, first contentful paint, /api/frames in (the studio's
    page only), the thumbnails in view loaded (s); n fresh contexts after one unmeasured; and
    the browser's version."""
    from playwright.sync_api import sync_playwright

    got: dict[str, list[float]] = {"ready": [], "fcp": [], "listed": [], "thumbs": [], "wall": []}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium"),
                                    args=["--no-sandbox"])
        try:
            for i in range(n + 1):
                ctx = browser.new_context(viewport={"width": 1280, "height": 800})
                page = ctx.new_page()
                t0 = time.perf_counter()
                page.goto(url, wait_until="commit")
                page.wait_for_function(READY, arg=n_frames, timeout=60_000)
                wall = time.perf_counter() - t0
                page.wait_for_function(THUMBS, timeout=60_000)
                fcp, ready = page.evaluate(PAINT)
                listed, thumbs = page.evaluate(LISTED)
                ctx.close()
                if i == 0:
                    continue  # the browser's own first-load costs (caches, font set-up)
                got["wall"].append(wall)
                got["ready"].append(ready / 1000)
                got["thumbs"].append(thumbs / 1000)
                for k, v in (("fcp", fcp), ("listed", listed)):
                    if v is not None:
                        got[k].append(v / 1000)
            version = browser.version
        finally:
            browser.close()
    return got, version


STATIC_HEAD = """<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>static baseline</title><style>{css}</style></head><body>
<header><strong>pickplace studio</strong><span id="root">{root}</span>
<span id="progress">{progress}</span></header><div id="grid">
"""
CARD = ('<div class="card" data-frame="{key}"><img loading="lazy" src="/images/{url}">'
        '<div class="meta"><div class="name">{key}</div><div class="counts">{counts}</div>'
        '<div class="state todo">not reviewed</div></div></div>\n')


def static_page(root: Path, listing: dict, folder: Path) -> Path:
    """The frames page's shape as a plain file: its CSS, every card and the counts written in;
    `images` a link to the dataset's."""
    css = (ROOT / "pickplace" / "studio" / "static" / "frames.html").read_text()
    css = css.split("<style>", 1)[1].split("</style>", 1)[0]
    fr = listing["frames"]
    progress = f"{sum(f['reviewed'] for f in fr)} of {len(fr)} frames reviewed; {len(fr)} shown"
    parts = [STATIC_HEAD.format(css=css, root=root, progress=progress)]
    for f in fr:
        counts = ", ".join(f"{k} {v}" for k, v in f["boxes"].items()) or "no boxes"
        parts.append(CARD.format(key=f"{f['split']}/{f['name']}", counts=counts,
                                 url=f"{quote(f['split'])}/{quote(f['name'])}"))
    parts.append("</div></body></html>\n")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html").write_text("".join(parts))
    (folder / "images").symlink_to(root / "images")
    return folder


# ---- saves ---------------------------------------------------------------------------------

def saves(c: Client, frames: list[tuple[str, str]], bodies: dict, audit: Path
          ) -> tuple[list[float], list[float], list[float]]:
    """Seconds of: each PUT, the plain json.dumps + write of the same audit document, a PUT on
    no frame (404) on the keep-alive connection, and the same on a fresh connection each."""
    put = []
    for split, name in frames:
        status, d, dt = c.call("PUT", frame_url(split, name), bodies[(split, name)])
        if status != 200:
            raise SystemExit(f"studio bench: PUT {split}/{name}: {status} {d}")
        put.append(dt)
    saved = json.loads(audit.read_text())["frames"]
    plain, kept, out = [], {}, audit.with_name("plain.json")
    for split, name in frames:  # the document each save wrote: every frame saved so far
        key = f"{split}/{name}"
        kept[key] = saved[key]
        t0 = time.perf_counter()
        text = json.dumps({"version": 1, "frames": kept}, sort_keys=True, indent=1) + "\n"
        with open(out, "w") as f:
            f.write(text)
        plain.append(time.perf_counter() - t0)
    floor, fresh = [], []
    for i in range(len(frames)):
        path = frame_url("train", f"missing_{i}.jpg")
        status, _, dt = c.call("PUT", path, bodies[frames[i]])
        one = Client(c.url)  # a new TCP connection: the first response of each is quick-ACKed
        status2, _, dt2 = one.call("PUT", path, bodies[frames[i]])
        one.conn.close()
        assert status == status2 == 404, (status, status2)
        floor.append(dt)
        fresh.append(dt2)
    return put, plain, floor, fresh


def save_bodies(c: Client, frames: list[tuple[str, str]]) -> tuple[dict, list[float]]:
    """Each frame's PUT body (its boxes + one drawn box), from a timed GET of the frame."""
    bodies, ts = {}, []
    for split, name in frames:
        f, dt = c.get(frame_url(split, name))
        ts.append(dt)
        box = {"label": "CAP", "bbox": [12.0, 14.0, 40.0, 28.0], "from": "drawn"}
        bodies[(split, name)] = {"boxes": [*f["boxes"], box], "exhaustive": f["exhaustive"],
                                 "who": "bench"}
    return bodies, ts


# ---- the table -----------------------------------------------------------------------------

def fmt(s: float) -> str:
    if s >= 1:
        return f"{s:.2f} s"
    return f"{1000 * s:.1f} ms" if s >= 0.01 else f"{1000 * s:.2f} ms"


def row(figure: str, xs: list[float], target: float | None = None, base: str = "—") -> str:
    med = statistics.median(xs)
    spread = f"{fmt(min(xs))}–{fmt(max(xs))}" if len(xs) > 1 else "—"
    tgt = "—" if target is None else (f"<= {fmt(target)}: "
                                      + ("met" if med <= target else "MISSED"))
    return f"| {figure} | {fmt(med)} | {spread} | {len(xs)} | {tgt} | {base} |"


def beside(what: str, xs: list[float], ours: list[float] | None = None) -> str:
    """A baseline cell: what it is, its median, and ours as a multiple of it."""
    med = statistics.median(xs)
    ratio = f", ours {statistics.median(ours) / med:.1f}x" if ours else ""
    return f"{what}: {fmt(med)} (n={len(xs)}){ratio}"


def cores() -> tuple[int | None, set[int] | None]:
    """(the server's core, this process's cores) when affinity can be set; (None, None) else."""
    if not hasattr(os, "sched_setaffinity"):
        return None, None
    have = sorted(os.sched_getaffinity(0))
    server = have[-1]
    return server, set(have[:-1]) or {server}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path,
                    default=Path(tempfile.gettempdir()) / "pickplace-bench" / "studio-tray200",
                    help="where the 200-frame dataset is made once and reused")
    ap.add_argument("--weights", type=Path, action="append", default=[],
                    help="an export (heatnet or classifier) to time; repeatable")
    ap.add_argument("--paints", type=int, default=7, help="page loads per page")
    ap.add_argument("--saves", type=int, default=50)
    ap.add_argument("--frames", type=int, default=30, help="frames the proposers are timed on")
    ap.add_argument("--out", type=Path, help="also write the table here (markdown)")
    args = ap.parse_args(argv)
    if shutil.which("chromium") is None:
        raise SystemExit("studio bench: needs Debian's chromium (apt-get install chromium)")
    t_run = time.perf_counter()
    server_core, mine = cores()
    if mine is not None:
        os.sched_setaffinity(0, mine)  # before any thread starts: all of them inherit it
    load0 = os.getloadavg()
    root = dataset(args.data)
    frames = frame_list(root)
    n = len(frames)
    with tempfile.TemporaryDirectory(prefix="studio-bench-") as tmp:
        work = Path(tmp)
        ex = exports(args.weights, work)
        log(f"timing proposals on {args.frames} frames")
        prop = proposal_times(root, frames, args.frames, ex)

        log("starting the studio")
        audit = work / "audit.json"
        t0 = time.perf_counter()
        srv, line, t_line = start([sys.executable, "-m", "pickplace.studio", "data=yolo",
                                   f"data.root={root}", f"data.px_per_cm={PX_PER_CM}", "port=0",
                                   f"studio.audit={audit}"], server_core, work, "studio")
        t_start = t_line - t0
        try:
            url = line.split(" at ", 1)[1]
            c = Client(url)
            # The index's last frames: the warm-up thread reaches them last, so these GETs
            # make their proposals (beside the warm-up, on the same core).
            late = frames[-10:][::-1]
            first = [c.get(frame_url(*f))[1] for f in late]
            proposed_then = c.get("/api/review")[0]["proposed"]
            if proposed_then >= n:  # the warm-up's n - 10 first frames done, and ours
                log("note: the warm-up had reached the late frames: 'first GET' may be cached")
            log("waiting for the warm-up to propose every frame")
            expect = n * (statistics.median(prop["decode"]) + statistics.median(prop["robust"]))
            t_warm = wait_proposed(c, n, t_line, expect) - t_line
            review = timed_gets(c, "/api/review", 10)
            listing_t = timed_gets(c, "/api/frames", 10)
            listing = c.get("/api/frames")[0]
            picked = frames[:: max(n // args.saves, 1)][: args.saves]
            bodies, cached = save_bodies(c, picked)

            log(f"loading the frames page {args.paints + 1} times")
            paint, version = page_loads(url, n, args.paints)
            folder = static_page(root, listing, work / "static")
            base_srv, base_line, _ = start([sys.executable, "-u", "-m", "http.server", "0",
                                         "--bind", "127.0.0.1", "--directory", str(folder)],
                                        server_core, work, "http.server")
            try:
                port = base_line.split(" port ", 1)[1].split()[0]
                base, _ = page_loads(f"http://127.0.0.1:{port}/", n, args.paints)
            finally:
                stop(base_srv)

            log(f"saving {len(picked)} frames")
            put, plain, floor, fresh = saves(c, picked, bodies, audit)
        finally:
            stop(srv)

    pin = (f"the studio pinned to core {server_core}; this process, chromium and the HTTP "
           f"clients on {sorted(mine)}" if server_core is not None
           else "no os.sched_setaffinity here: nothing pinned")
    src = {k: v[1] for k, v in ex.items()}
    robust = prop["robust"]
    md = [
        "## Studio speed",
        "",
        f"Machine: os.cpu_count()={os.cpu_count()}, load average {load0[0]:.2f} / {load0[1]:.2f}"
        f" / {load0[2]:.2f} (1/5/15 min) at the start, "
        f"{' / '.join(f'{v:.2f}' for v in os.getloadavg())} at the end; {pin}. "
        "Shared and noisy: read the medians.",
        f"Dataset: {n} look=tray frames, 1280x720 ({N_TRAIN} train + {N_SCENES} scenes), "
        f"{root}. Browser: headless chromium {version} (playwright), a fresh context per load, "
        "1280x800 viewport, one unmeasured load first. Proposals: one thread, decoding excluded; "
        f"heatnet: {src['heatnet']}; classifier: {src['classifier']}.",
        "",
        "| figure | median | min–max | n | target | baseline |",
        "|---|---|---|---|---|---|",
        row(f"frames page: navigation start to {n} cards + progress line", paint["ready"], 1.0,
            beside("same page as a static file (http.server)", base["ready"], paint["ready"])),
        row("frames page: wall time, goto to that state", paint["wall"], 1.0,
            beside("static file", base["wall"], paint["wall"])),
        row("frames page: first contentful paint", paint["fcp"], None,
            beside("static file", base["fcp"], paint["fcp"])),
        row("frames page: navigation start to the /api/frames response", paint["listed"]),
        row("frames page: navigation start to the thumbnails in view loaded", paint["thumbs"],
            None, beside("static file", base["thumbs"], paint["thumbs"])),
        row(f"GET /api/frames ({n} frames, all proposed)", listing_t),
        row("save: PUT /api/frames/{split}/{name} (boxes + 1)", put, 0.1,
            beside("plain json.dumps + write of the same audit, in-process", plain, put)),
        row("PUT on a frame not in the dataset (404: HTTP alone), keep-alive", floor),
        row("the same, a fresh connection each", fresh),
        row("proposals: robust extractor, one core", robust, 0.5, "(the baseline)"),
        row("proposals: heatnet export (predictor_from)", prop["heatnet"], 0.5,
            beside("robust extractor", robust, prop["heatnet"])),
        row("proposals: extractor + classifier export", prop["classifier"], 0.5,
            beside("robust extractor", robust, prop["classifier"])),
        row("decoding one frame (read_image; the server does it per GET)", prop["decode"]),
        row("GET a frame, first time, beside the warm-up (makes its proposals)", first, 0.5,
            beside("decode + robust extractor", [a + b for a, b in zip(prop["decode"], robust,
                                                                        strict=False)], first)),
        row("GET a frame, proposals cached", cached),
        row(f"GET /api/review ({n} frames proposed)", review),
        row(f"warm-up: all {n} frames proposed, from the printed line", [t_warm], None,
            f"{n} x (decode + robust) medians: "
            f"{fmt(n * (statistics.median(prop['decode']) + statistics.median(robust)))}"),
        row("studio start: spawn to its printed line", [t_start]),
        "",
    ]
    ka, fr = statistics.median(floor), statistics.median(fresh)
    if ka > 0.02 and ka > 4 * fr:  # the signature of Nagle's algorithm meeting delayed ACKs
        md += [f"Note: a response on a kept-alive connection (as the page's fetches) waits "
               f"{fmt(ka - fr)} more than on a fresh one: the 40 ms of Nagle + delayed ACK, i.e. "
               "the studio's connections lack TCP_NODELAY (asyncio sets it only on sockets made "
               "with proto=IPPROTO_TCP). Every keep-alive figure above carries it.", ""]
    md.append(f"Whole run: {time.perf_counter() - t_run:.0f} s.")
    text = "\n".join(md) + "\n"
    print(text, end="")
    if args.out is not None:
        write_file(args.out, text.encode())
        log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
