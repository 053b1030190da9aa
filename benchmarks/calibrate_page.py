"""The Calibrate page's README screenshot, made as a person would: a synthetic framed scene with
its four markers (`markers=true`: the sheet on a desk, tilted) as the camera, the markers found
and the calibration written, then the sim arm jogged onto the four workspace corners and each
noted ("here"), the fit and its residuals shown.

    .venv/bin/python benchmarks/calibrate_page.py [--shot FILE.png]
        [--out experiments/results/calibrate_page.md]

It prints the page's reprojection error and the hand-eye fit as the page shows them, and writes
them to `--out` for the Calibrate page's docs. The
corners are where `configs/arm/grbl.yaml`'s transform puts them (the sim's truth), reached with
the page's go-to fields, as a person types coordinates read off a ruler.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shot", default=str(REPO / "experiments" / "results" / "figures" /
                                          "calibrate_page.png"))
    ap.add_argument("--out", type=Path,
                    default=REPO / "experiments" / "results" / "calibrate_page.md")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    from pickplace.arm.handeye import corners_cm
    from pickplace.arm.planner import Transform

    sim = Transform((-150.0, 120.0), 0.0, 10.0, False)  # configs/arm/grbl.yaml's
    tmp = Path(tempfile.mkdtemp())
    subprocess.run([sys.executable, "-m", "pickplace.data.synth", "markers=true", "n_train=2",
                    "n_train_other=0", "n_scenes=1", "n_scene_objects=12",
                    f"out={tmp / 'ds'}"], cwd=REPO, check=True, capture_output=True)
    frame = tmp / "ds" / "images" / "scenes" / "scene_000.jpg"
    p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "page=calibrate", "port=0",
                          f"source={frame}", f"out={tmp / 'run'}",
                          f"studio.calibrate.out={tmp / 'cal.json'}",
                          f"studio.handeye.out={tmp / 'arm.json'}"], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        base = p.stdout.readline().strip().split(" at ", 1)[1].removesuffix("/calibrate")
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=shutil.which("chromium"),
                                   args=["--no-sandbox"])
            pg = b.new_page(viewport={"width": 1340, "height": 900})
            pg.goto(f"{base}/calibrate")
            pg.wait_for_function("document.getElementById('error').textContent.includes('median')")
            pg.click("#write-cal")
            pg.wait_for_function("document.getElementById('cal-msg').textContent.length > 0")
            pg.click("#connect")
            pg.wait_for_function("document.getElementById('pos').textContent !== '–'")
            for k, ws in enumerate(corners_cm((30.0, 20.0))):
                x, y = sim.apply(ws)
                pg.fill("#gx", f"{x:.1f}")
                pg.fill("#gy", f"{y:.1f}")
                pg.fill("#gz", "2")
                pg.click("#go")
                pg.wait_for_function(f"document.getElementById('pos').textContent === "
                                     f"'{x:.1f}, {y:.1f}, 2.0'")
                pg.click(f"#here-{k}")
            pg.wait_for_function("document.getElementById('fit').textContent.startsWith('fit')")
            pg.wait_for_timeout(1200)  # the frame's next refresh
            pg.evaluate("window.scrollTo(0, 0)")
            Path(a.shot).parent.mkdir(parents=True, exist_ok=True)
            pg.screenshot(path=a.shot)
            shown = [f"calibration: {pg.text_content('#error')} | {pg.text_content('#cal-msg')}",
                     f"hand-eye: {pg.text_content('#fit')}"]
            # the files lie in a new temp folder each run: said as such, so reruns compare
            shown = [line.replace(str(tmp), "<a temp folder>") for line in shown]
            print("\n".join(shown))
            pg.click("#disconnect")
            b.close()
    finally:
        p.terminate()
        p.wait(15)
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"wrote {a.shot}")
    sys.path.insert(0, str(REPO / "benchmarks"))
    from results import write

    write(a.out, "*`.venv/bin/python benchmarks/calibrate_page.py` (what the page shows once the "
          "markers are found and the four corners noted):*\n\n```text\n" + "\n".join(shown)
          + "\n```\n")


if __name__ == "__main__":
    main()
