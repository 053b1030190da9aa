"""Calibration by markers on tilted synthetic frames (target: median <= 0.2 cm).

    .venv/bin/python benchmarks/calibrate.py [--tilt 10] [--out experiments/results/calibrate.md]

Builds the 32 default synthetic scenes with `markers=true look.tilt_deg=10` (each frame tilted
uniformly in [0, 10] degrees towards a random side) into a temp folder, calibrates every frame
from its JPEG with `python -m pickplace.calibrate`'s own functions (detect_markers,
fit_calibration), and maps each object's true image centre (meta center_px) to cm three ways:
  calibrated     the frame's marker homography;
  flat, scale    ignoring the tilt: the nominal px_per_cm from where the untilted camera puts the
                 workspace, what the system does without a calibration;
  flat, fitted   ignoring the tilt but fitted to the markers: the best scale, rotation and shift
                 through the same 16 marker corners (what a flat-camera calibration can do).
Each is compared with the object's true center_cm; the table gives the median and p90 of that
centre error in cm over all objects, and the markers' reprojection error in mm.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from pickplace.data.synth import build, write
from pickplace.data.synth.settings import look_config
from pickplace.data.synth.sheet import frame_margin_px
from pickplace.vision.calibration import (
    IDS,
    apply_homography,
    detect_markers,
    fit_calibration,
    marker_corners_cm,
)

TARGET_CM = 0.2


def similarity(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The least-squares scale, rotation and shift taking `src` (N, 2) to `dst`, as a 3x3
    (OpenCV's estimateAffinePartial2D is robust only: it would fit a subset of the corners)."""
    x, y = src[:, 0], src[:, 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    a = np.concatenate([np.stack([x, -y, one, zero], 1), np.stack([y, x, zero, one], 1)])
    (c, s, tx, ty), *_ = np.linalg.lstsq(a, np.concatenate([dst[:, 0], dst[:, 1]]), rcond=None)
    return np.array([[c, -s, tx], [s, c, ty], [0, 0, 1.0]])


def errors(root: Path, cfg) -> tuple[dict[str, list[float]], list[float], int]:
    """Per method the centre errors (cm) of every object; the reprojection medians (mm); and how
    many frames had all four markers found."""
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    s, size_cm, m_cm = cfg.look.px_per_cm, cfg.workspace_cm, cfg.marker_cm
    want = np.concatenate([marker_corners_cm(size_cm, m_cm)[i] for i in IDS])
    out: dict[str, list[float]] = {"calibrated": [], "flat, scale": [], "flat, fitted": []}
    reproj, found_all = [], 0
    for rec in meta["images"]:
        bgr = cv2.imread(str(root / "images" / "scenes" / rec["file"]))
        found = detect_markers(bgr, "aruco_4x4_50")
        found_all += sorted(found) == list(IDS)
        cal = fit_calibration(found, (rec["width"], rec["height"]), size_cm, m_cm)
        reproj.append(cal.error_mm[0])
        # Meta's px put pixel i's centre at i + 0.5; ArUco's, and so the calibration's, at i.
        px = np.array([o["center_px"] for o in rec["objects"]], np.float64)
        cm = np.array([o["center_cm"] for o in rec["objects"]], np.float64)
        out["calibrated"] += list(np.linalg.norm(apply_homography(cal.px_to_cm, px - 0.5) - cm,
                                                 axis=1))
        w_px = round(size_cm[0] * s)
        margin = frame_margin_px(float(s), float(cfg.look.tilt_deg), w_px, round(size_cm[1] * s))
        assert rec["width"] == w_px + 2 * margin  # the untilted view of the workspace
        out["flat, scale"] += list(np.linalg.norm((px - margin) / s - cm, axis=1))
        sim = similarity(np.concatenate([found[i] for i in IDS]), want)
        out["flat, fitted"] += list(np.linalg.norm(apply_homography(sim, px - 0.5) - cm, axis=1))
    return out, reproj, found_all


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tilt", type=float, default=10.0, help="look.tilt_deg (max tilt, degrees)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] /
                    "experiments" / "results" / "calibrate.md", help="the markdown it prints")
    args = ap.parse_args()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line)
        lines.append(line)

    overrides = ["markers=true", f"look.tilt_deg={args.tilt:g}"]
    # No training photos: the scenes draw from their own streams, so they are the default's.
    cfg = look_config("paper", [*overrides, "n_train=0", "n_train_other=0"])
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        root = write(cfg, build(cfg), Path(d) / "ds")
        t_build = time.perf_counter() - t0
        meta = json.loads((root / "meta" / "scenes.json").read_text())
        tilts = [r["tilt_deg"] for r in meta["images"]]
        t1 = time.perf_counter()
        errs, reproj, found_all = errors(root, cfg)
        t_cal = (time.perf_counter() - t1) / len(tilts)
    n_obj = len(errs["calibrated"])
    say(f"calibration by markers: {len(tilts)} scenes, {n_obj} objects, tilt "
        f"{min(tilts):.1f}-{max(tilts):.1f} deg (median {np.median(tilts):.1f}); all four "
        f"markers found in {found_all}/{len(tilts)} frames; reprojection error median "
        f"{np.median(reproj):.3f} mm (worst frame {max(reproj):.3f} mm)")
    say("| px -> cm | median centre error | p90 | max |")
    say("|---|---|---|---|")
    for name, e in errs.items():
        e = np.asarray(e)
        say(f"| {name} | {np.median(e):.3f} cm | {np.percentile(e, 90):.3f} cm | "
            f"{e.max():.3f} cm |")
    med = float(np.median(errs["calibrated"]))
    say(f"target: calibrated median <= {TARGET_CM} cm: {'met' if med <= TARGET_CM else 'MISSED'}"
        f"; build {t_build:.1f} s, calibrate {1000 * t_cal:.0f} ms a frame")
    import results

    head = (f"*`.venv/bin/python benchmarks/calibrate.py --tilt {args.tilt:g}` (synth "
            f"{' '.join(overrides)}):*")
    print(head)
    summary, table, target = lines[0], lines[1:-1], lines[-1]
    text = "\n\n".join([head, summary + ".", "\n".join(table), target + "."]) + "\n"
    results.write(args.out, text)


if __name__ == "__main__":
    main()
