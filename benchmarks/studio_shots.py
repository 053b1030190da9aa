"""The studio's README screenshots: the frame editor and the review queue, in headless Chromium.

    .venv/bin/python benchmarks/studio_shots.py [--out experiments/results/figures]

Serves `data/tray` when it exists (else a small tray-look set made in a temp folder) with
`python -m pickplace.studio`, a proposals file made from its labels the way a model disagrees
with them (most boxes confirmed, some called the other class, some not seen at all) and an audit
in which one part of the first frame lost its box (so the queue has a `missing` item too), then
saves `studio_editor.png` and `studio_review.png` (1280x800) and prints their paths. The dataset
is only read.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from pickplace.data.audit import AuditBox, FrameAudit, save_frame
from pickplace.data.yolo import read_data_yaml, read_labels, split_images
from pickplace.vision.image import read_image

REPO = Path(__file__).resolve().parents[1]
SIZE = {"width": 1280, "height": 800}
N_FRAMES = 4  # frames given proposals: enough for a queue, quick to serve


def tray_root(tmp: Path) -> Path:
    """data/tray, or a few tray-look frames made now."""
    if (REPO / "data" / "tray" / "data.yaml").is_file():
        return REPO / "data" / "tray"
    from pickplace.data.synth import build, write
    from pickplace.data.synth.settings import look_config

    cfg = look_config("tray", ["n_train=0", "n_train_other=0", f"n_scenes={N_FRAMES}",
                               f"n_scene_objects={16 * N_FRAMES}", "distractors_per_scene=3"])
    return write(cfg, build(cfg), tmp / "tray")


def frames(root: Path) -> list[tuple[str, Path]]:
    """The first frames with boxes, scenes first (the split a person reviews)."""
    splits = sorted((p.name for p in (root / "images").iterdir() if p.is_dir()),
                    key=lambda s: (s != "scenes", s))
    out = [(s, p) for s in splits for p in split_images(root, s)]
    return out[:N_FRAMES]


def model_view(boxes, classes: list[str], rng: random.Random) -> list[dict]:
    """Detections as a classifier gives them for the labelled parts of one frame: mostly
    confident and right, every 10th part called another class, every 13th unseen."""
    out = []
    for i, b in enumerate(boxes):
        if i % 13 == 4:
            continue  # the model misses this part: its box is "unsupported"
        label = own = b.class_name(classes)
        if i % 10 == 2 and own != "OTHER":  # the model calls it another class: a "conflict"
            label = next((c for c in classes if c not in (own, "OTHER")), own)
        p = rng.uniform(0.72, 0.97)
        rest = (1 - p) / max(len(classes) - 1, 1)
        x, y, w, h = b.bbox
        j = [rng.uniform(-2, 2) for _ in range(4)]
        out.append({"bbox": [round(x + j[0]), round(y + j[1]), max(round(w + j[2]), 2),
                             max(round(h + j[3]), 2)], "label": label, "score": round(p, 3),
                    "probs": {c: round(p if c == label else rest, 3) for c in classes}})
    return out


def prepare(root: Path, work: Path) -> tuple[Path, Path, str]:
    """The proposals file, the audit and the editor's frame (`split/name`)."""
    classes = read_data_yaml(root)["names"]
    rng = random.Random(0)
    lines, first = [], None
    for split, p in frames(root):
        h, w = read_image(p).shape[:2]
        boxes = read_labels(root, split, p, w, h)
        lines.append(json.dumps({"image": p.name, "detections": model_view(boxes, classes, rng)}))
        if first is None:
            first = (split, p, w, h, boxes)
    if first is None:
        raise SystemExit(f"{root}: no frames")
    props = work / "proposals.jsonl"
    props.write_text("\n".join(lines) + "\n")
    audit = work / "audit.json"
    split, p, w, h, boxes = first
    # one part's box lost: the proposal on it becomes a "missing" item
    kept = [AuditBox(b.class_name(classes), tuple(float(v) for v in b.bbox), "label")
            for i, b in enumerate(boxes) if i != 1]
    save_frame(audit, split, p.name, FrameAudit(w, h, tuple(kept), tuple(classes)))
    return props, audit, f"{split}/{p.name}"


def shoot(url: str, frame: str, out: Path) -> list[Path]:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs Debian's chromium (apt-get install chromium)")
    base = url.split("?")[0].rstrip("/")
    editor, review = out / "studio_editor.png", out / "studio_review.png"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport=SIZE)
        page.goto(f"{base}/editor?frame={frame}")
        page.wait_for_selector("canvas#view[data-ready='1']")
        # the part that lost its box: the view zooms to it, its proposal selected
        page.click("#items li[data-kind=missing]")
        page.wait_for_timeout(200)
        page.screenshot(path=str(editor))
        page.goto(f"{base}/review")
        page.wait_for_selector("canvas#crop[data-ready='1']")
        for _ in range(40):  # skip (client-side) to the first conflict: the page's most telling
            if page.get_attribute("body", "data-kind") == "conflict":
                break
            page.keyboard.press("k")
            page.wait_for_timeout(100)
        page.wait_for_timeout(200)
        page.screenshot(path=str(review))
        browser.close()
    return [editor, review]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "experiments" / "results" / "figures")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        root = tray_root(work)
        props, audit, frame = prepare(root, work)
        p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "data=yolo",
                              f"data.root={root}", "port=0", f"studio.audit={audit}",
                              f"studio.proposals={props}"], cwd=REPO, stdout=subprocess.PIPE,
                             text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
        try:
            line = p.stdout.readline().strip()
            if " at " not in line:
                raise SystemExit(f"the studio did not start: {line!r}")
            for path in shoot(line.split(" at ", 1)[1], frame, args.out):
                print(path)
        finally:
            p.terminate()
            p.wait(10)


if __name__ == "__main__":
    main()
