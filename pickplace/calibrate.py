"""`python -m pickplace.calibrate source=IMAGE|CAMERA_INDEX markers=aruco_4x4_50 marker_cm=3
workspace.size_cm=[30,20] out=FILE`: the camera's pixels -> workspace cm from four ArUco markers.
`python -m pickplace.calibrate print=markers.pdf|markers.png [paper=a4|letter]`: the four markers
to print first, at their true size (pickplace/vision/marker_sheet.py).

The markers' convention is in `pickplace/vision/calibration.py` (and configs/calibrate.yaml); the
file written is what extract, predict and deploy take as `workspace.calibration=FILE`. The second
step, workspace cm -> arm coordinates, stays the point-pair fit of `arm.transform` (README).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from pickplace.atomic import write_file
from pickplace.cli import hydra_main
from pickplace.errors import UserError
from pickplace.vision.calibration import detect_markers, fit_calibration, write_calibration
from pickplace.vision.image import read_image
from pickplace.vision.marker_sheet import DPI, sheet

SETTLE_FRAMES = 10  # a webcam's first frames are dark or unsharp while its exposure settles


def grab(source: str) -> np.ndarray:
    """One BGR frame: the image file `source`, or the latest of a few from camera `source`."""
    if not source.isdigit():
        if not Path(source).expanduser().is_file():
            raise UserError(f"source={source}: no such image file")
        try:
            return read_image(Path(source).expanduser())
        except ValueError as e:
            raise UserError(f"source={e}") from None
    import cv2

    log = cv2.utils.logging
    quiet = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_ERROR)  # a camera that will not open warns per backend tried
    cap = cv2.VideoCapture(int(source))
    log.setLogLevel(quiet)
    try:
        if not cap.isOpened():
            raise UserError(f"source={source}: cannot open camera {source}")
        bgr = None
        for _ in range(SETTLE_FRAMES):
            ok, frame = cap.read()
            bgr = frame if ok else bgr
        if bgr is None:
            raise UserError(f"source={source}: camera {source} gave no frame")
        return bgr
    finally:
        cap.release()


def print_sheet(cfg: DictConfig) -> None:
    """The marker page as PNG (its dpi recorded, so a viewer prints it at size) or PDF (one
    page of exactly the paper's size): either prints true to size at 100 %."""
    from PIL import Image

    out = Path(cfg["print"])
    page = Image.fromarray(sheet(cfg.markers, float(cfg.marker_cm), str(cfg.paper), DPI))
    buf = io.BytesIO()
    if out.suffix.lower() == ".pdf":
        page.save(buf, format="PDF", resolution=float(DPI))
    else:
        page.save(buf, format="PNG", dpi=(DPI, DPI))
    write_file(out, buf.getvalue())
    print(f"calibrate: markers 0-3 of {cfg.markers} at {float(cfg.marker_cm):g} cm on "
          f"{cfg.paper} -> {out} (print at 100 %, then check the 5 cm bar)")


def run(cfg: DictConfig) -> None:
    if cfg.get("print"):
        return print_sheet(cfg)
    if cfg.source is None:
        raise UserError("source=IMAGE|CAMERA_INDEX is required")
    source = str(cfg.source)
    bgr = grab(source)
    h, w = bgr.shape[:2]
    size_cm = tuple(float(v) for v in cfg.workspace.size_cm)
    found = detect_markers(bgr, cfg.markers)
    cal = fit_calibration(found, (w, h), size_cm, float(cfg.marker_cm), cfg.markers)
    out = Path(cfg.out)
    write_calibration(out, cal, source)
    med, worst = cal.error_mm
    print(f"calibrate: markers 0-3 found in {source} ({w}x{h}); reprojection error median "
          f"{med:.2f} mm, max {worst:.2f} mm; {cal.px_per_cm:.2f} px/cm at the frame centre "
          f"-> {out}")


def main() -> None:
    hydra_main("calibrate", run, "calibrate")


if __name__ == "__main__":
    main()
