"""The Cell page's live view and control, measured: frames a second per watcher, idle and while
the sim arm sorts, with one and with three watchers; frame-to-command latency; and the README's
screenshot of the page mid-job.

    .venv/bin/python benchmarks/cell_console.py [--weights checkpoints/demo] [--seconds 6]
        [--out experiments/results/cell_console.md] [--shot FILE.png]

Serves `python -m pickplace.studio page=cell` on a free port over synthetic scenes made now (the
demo's generator settings, 4 scenes) with `weights=` (the demo export, `make demo`) on the sim
arm in real time (`arm.sim.time_scale=1`, so a job lasts long enough to watch), reads
`/api/cell/stream` as a browser does (multipart JPEG) and counts whole frames per watcher. The
medians are of the watchers' rates. The screenshot is headless Chromium's (Debian's chromium).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def watch(url: str, seconds: float, out: list[float]) -> None:
    """Read the MJPEG stream for `seconds`; append its whole frames a second to `out`."""
    n, buf = 0, b""
    with urllib.request.urlopen(url, timeout=10) as r:
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            buf += r.read1(65536)
            while True:  # a part ends where the next boundary starts
                i = buf.find(b"--frame\r\n", 1)
                if i < 0:
                    break
                n, buf = n + 1, buf[i:]
        out.append(n / (time.monotonic() - t0))


def rates(url: str, watchers: int, seconds: float) -> list[float]:
    got: list[float] = []
    ts = [threading.Thread(target=watch, args=(url, seconds, got)) for _ in range(watchers)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return got


def post(base: str, what: str, body: dict | None = None) -> dict:
    req = urllib.request.Request(f"{base}/api/cell/{what}", json.dumps(body or {}).encode(),
                                 {"X-Cell-Client": "bench", "Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def state(base: str) -> dict:
    req = urllib.request.Request(f"{base}/api/cell/state", headers={"X-Cell-Client": "bench"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def scenes(tmp: Path) -> Path:
    from pickplace.data.synth import build, write
    from pickplace.data.synth.settings import look_config

    cfg = look_config("paper", ["n_train=0", "n_train_other=0", "n_scenes=4",
                                "n_scene_objects=48"])
    return write(cfg, build(cfg), tmp / "ds") / "images" / "scenes"


def shoot(base: str, path: Path) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
        pg = b.new_page(viewport={"width": 1400, "height": 860})
        pg.goto(f"{base}/cell")
        pg.wait_for_function("document.getElementById('live').naturalWidth > 0")
        pg.wait_for_function("parseInt(document.getElementById('picks').textContent) >= 3",
                             timeout=120_000)
        path.parent.mkdir(parents=True, exist_ok=True)
        pg.screenshot(path=str(path))
        b.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", default=str(REPO / "checkpoints" / "demo"))
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--out", default=str(REPO / "experiments" / "results" / "cell_console.md"))
    ap.add_argument("--shot", default=str(REPO / "experiments" / "results" / "figures" /
                                          "cell_page.png"))
    a = ap.parse_args()
    if not (Path(a.weights) / "model.onnx").is_file():
        sys.exit(f"cell_console: no export at {a.weights} (make demo)")
    tmp = Path(tempfile.mkdtemp())
    cmd = [sys.executable, "-m", "pickplace.studio", "page=cell", "port=0",
           f"weights={a.weights}", f"source={scenes(tmp)}", f"out={tmp / 'run'}",
           "arm.sim.time_scale=1"]
    p = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                         text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    rows = []
    try:
        line = p.stdout.readline().strip()
        base = line.split(" at ", 1)[1].removesuffix("/cell")
        stream = f"{base}/api/cell/stream"
        for w in (1, 3):
            rows.append(("idle", w, rates(stream, w, a.seconds)))
        post(base, "start", {"continuous": True})
        for w in (1, 3):
            rows.append(("sorting", w, rates(stream, w, a.seconds)))
        shoot(base, Path(a.shot))
        end = time.monotonic() + 300
        while (s := state(base))["latency_ms_median"] is None and time.monotonic() < end:
            time.sleep(1)  # a look's latency is counted once its picks are done
        post(base, "abort")
    finally:
        p.terminate()
        p.wait(15)
        shutil.rmtree(tmp, ignore_errors=True)
    lines = ["| cell | watchers | frames/s per watcher (median) | slowest watcher |",
             "|---|---|---|---|"]
    for what, w, got in rows:
        lines.append(f"| {what} | {w} | {statistics.median(got):.1f} | {min(got):.1f} |")
    lat = s["latency_ms_median"]
    lines += ["", f"Frame to first command (a look's detections, plan and limits check), the "
              f"median of the looks done: {lat:.1f} ms" if lat is not None
              else "No look finished: no frame-to-command time."]
    text = ("*`.venv/bin/python benchmarks/cell_console.py` (the demo export, the sim arm in real "
            f"time, {a.seconds:.0f} s per row, studio.cell.fps=15):*\n\n" + "\n".join(lines) + "\n")
    print(text)
    Path(a.out).write_text(text)
    print(f"wrote {a.out} and {a.shot}")


if __name__ == "__main__":
    main()
