"""`python -m pickplace.data.gap synth=DIR real=DIR out=DIR` (configs/gap.yaml): the sim-to-real
gap as pictures, `<out>/gap_crops.jpg` (real and synthetic crops of each class side by side) and
`<out>/gap_sizes.png` (their box sizes), and per class a line of median sizes and one of how far
the parts stand out from their surround (`contrast`: a faint part is a low one) on stdout.

The real photos stay where they are: only these two pictures are made from them, under `out`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
from omegaconf import DictConfig

from pickplace.atomic import write_file
from pickplace.cli import hydra_main
from pickplace.data.gap import (
    contrast_line,
    contrasts,
    cut_crops,
    montage,
    pick,
    read_bodies,
    sides,
    size_png,
    summary,
)
from pickplace.data.sources import resolve_root
from pickplace.errors import UserError


def _splits(v) -> list[str] | None:
    return None if v is None else [str(s) for s in v]


def _real(cfg: DictConfig):
    """The real set's bodies, or None (off, or absent: then one line on stderr says so)."""
    if cfg.real is None:
        return None, None
    try:
        root = resolve_root(cfg.real)
    except FileNotFoundError:
        print(f"gap: no real set at {cfg.real}; showing the synthetic side only", file=sys.stderr)
        return None, None
    return root, read_bodies(root, _splits(cfg.real_splits), cfg.real_exclude)


def run(cfg: DictConfig) -> None:
    try:
        synth_root = resolve_root(cfg.synth)
    except FileNotFoundError:
        raise UserError(f"synth={cfg.synth}: no dataset there (no data.yaml)") from None
    try:
        synth = read_bodies(synth_root, _splits(cfg.synth_splits))
        real_root, real = _real(cfg)
    except ValueError as e:  # a malformed label line or data.yaml
        raise UserError(str(e)) from None
    classes = [str(c) for c in cfg.classes]
    rng = np.random.default_rng(int(cfg.seed))
    blocks = []
    for name in classes:
        for side, bodies in (("real", real), ("synthetic", synth)):
            if bodies is None:
                continue
            chosen, size = pick(bodies, name, int(cfg.n), rng), sides(bodies, name)
            lines = [f"{name} {side}", f"{len(size)} boxes"]
            if len(size):
                lines.append("median {:.0f} x {:.0f} px".format(*np.median(size, axis=0)))
            blocks.append((lines, cut_crops(chosen, float(cfg.margin), int(cfg.cell))))
    where = f"real {cfg.real}  |  " if real is not None else "no real set  |  "
    title = (f"{where}synthetic {cfg.synth}  |  label box + {cfg.margin:.0%} each side, "
             "scaled to one cell")
    img = montage(blocks, int(cfg.n), int(cfg.cols), int(cfg.cell), title)
    out = Path(cfg.out)
    jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])[1]
    write_file(out / "gap_crops.jpg", jpg.tobytes())
    synth_sides = {c: sides(synth, c) for c in classes}
    real_sides = None if real is None else {c: sides(real, c) for c in classes}
    write_file(out / "gap_sizes.png", size_png(classes, real_sides, synth_sides))
    real_c = None if real is None else contrasts(real, classes)
    synth_c = contrasts(synth, classes)
    for c in classes:
        print(summary(c, None if real_sides is None else real_sides[c], synth_sides[c]))
        print(contrast_line(c, None if real_c is None else real_c[c], synth_c[c]))
    print(f"gap: wrote {out}/gap_crops.jpg ({img.shape[1]}x{img.shape[0]}) and gap_sizes.png")


def main() -> None:
    hydra_main("gap", run, "gap")


if __name__ == "__main__":
    main()
