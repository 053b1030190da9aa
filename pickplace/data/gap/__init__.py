"""The gap between real photos and synthetic data, shown: crops of each class side by side, and
the body sizes of both as histograms (`python -m pickplace.data.gap`, configs/gap.yaml).

Boxes come from the YOLO labels through `pickplace.data.yolo` (sizes as labelled, crops cut
around `pixel_box`); everything past `read_bodies` and `cut_crops` is a function of arrays.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pickplace.data.yolo import pixel_box, read_data_yaml, read_labels, split_images
from pickplace.vision.image import read_image

CELL = 100  # px: every crop is shown in a square cell of this size
PAD = 4  # px between cells
LABEL_W = 150  # px: the column naming each row block
HEADER = 26  # px: the title line
MARGIN = 0.3  # context around a box, a share of its size on each side
GREY = 90  # the montage's background and what lies outside an image


@dataclass(frozen=True)
class Body:
    """One labelled box: its image (and size), class name and `[x, y, w, h]` px as labelled."""

    image: Path
    width: int
    height: int
    name: str
    bbox: tuple[float, float, float, float]


def dataset_splits(root: Path) -> list[str]:
    """The splits a dataset's data.yaml lists (each a key holding an images folder)."""
    meta = read_data_yaml(root)
    return [k for k, v in meta.items() if k != "path" and isinstance(v, str)]


def read_bodies(
    root: Path, splits: Sequence[str] | None = None, exclude: Iterable[str] = ()
) -> list[Body]:
    """Every labelled box of the splits (None: all of data.yaml's), images named in `exclude`
    (stems) left out. A label id past data.yaml's names keeps its number as its name."""
    root = Path(root)
    names = read_data_yaml(root)["names"]
    skip = {str(s) for s in exclude}
    out = []
    for split in splits if splits is not None else dataset_splits(root):
        for path in split_images(root, split):
            if path.stem in skip:
                continue
            h, w = read_image(path).shape[:2]
            for b in read_labels(root, split, path, w, h):
                name = names[b.cls] if b.cls < len(names) else str(b.cls)
                out.append(Body(path, w, h, name, b.bbox))
    return out


def sides(bodies: Iterable[Body], name: str) -> np.ndarray:
    """(n, 2) float: each box of class `name`, its long side and its short side in px."""
    wh = np.array([b.bbox[2:] for b in bodies if b.name == name], float).reshape(-1, 2)
    return np.stack([wh.max(1), wh.min(1)], axis=1) if len(wh) else wh


def pick(bodies: Sequence[Body], name: str, n: int, rng: np.random.Generator) -> list[Body]:
    """min(n, available) boxes of class `name`, drawn without replacement by `rng`."""
    of = [b for b in bodies if b.name == name]
    return [of[i] for i in rng.choice(len(of), size=min(n, len(of)), replace=False)]


def crop(img: np.ndarray, box, margin: float = MARGIN, cell: int = CELL) -> np.ndarray:
    """A `cell` x `cell` view of `box` (whole px `[x, y, w, h]`): the box and `margin` of its
    long side on each side, squared about its centre (grey where it leaves the image)."""
    x, y, w, h = box
    side = max(int(round(max(w, h) * (1 + 2 * margin))), 1)
    x0, y0 = int(round(x + w / 2 - side / 2)), int(round(y + h / 2 - side / 2))
    H, W = img.shape[:2]
    view = np.full((side, side, 3), GREY, np.uint8)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + side, W), min(y0 + side, H)
    if sx1 > sx0 and sy1 > sy0:
        view[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = img[sy0:sy1, sx0:sx1]
    interp = cv2.INTER_AREA if side > cell else cv2.INTER_CUBIC
    return cv2.resize(view, (cell, cell), interpolation=interp)


def cut_crops(bodies: Sequence[Body], margin: float = MARGIN, cell: int = CELL) -> list[np.ndarray]:
    """The crop of each box, each image read once."""
    frames: dict[Path, np.ndarray] = {}
    out = []
    for b in bodies:
        if b.image not in frames:
            frames[b.image] = read_image(b.image)
        out.append(crop(frames[b.image], pixel_box(b.bbox, b.width, b.height), margin, cell))
    return out


def contrast(img: np.ndarray, box, core: float = 0.4, ring: float = 0.25) -> float:
    """How far a part stands out from what lies around it: the CIE76 colour distance (Lab,
    Delta E) between the median colour of the box's core (the central `core` of its width and
    height, body even for a tilted resistor) and that of a ring `ring` of its long side wide
    just outside the box. A beige resistor on a white tray is ~10; a black can on it ~60.
    NaN where the ring leaves the image entirely."""
    x, y, w, h = (float(v) for v in box)
    H, W = img.shape[:2]
    m = max(w, h) * ring
    X0, Y0, X1, Y1 = (int(round(v)) for v in (x - m, y - m, x + w + m, y + h + m))
    X0, Y0, X1, Y1 = max(X0, 0), max(Y0, 0), min(X1, W), min(Y1, H)
    if X1 <= X0 or Y1 <= Y0:
        return float("nan")
    # only the box and its ring in Lab: the whole frame per box costs 100x
    lab = cv2.cvtColor(np.ascontiguousarray(img[Y0:Y1, X0:X1]), cv2.COLOR_BGR2LAB)
    lab = lab.astype(np.float32)
    lab[..., 0] *= 100 / 255  # OpenCV's 8-bit Lab: L scaled to 0..255, a and b offset by 128
    lab[..., 1:] -= 128
    cx, cy = x + w / 2 - X0, y + h / 2 - Y0
    c0 = lab[int(max(cy - h * core / 2, 0)):int(min(cy + h * core / 2, Y1 - Y0)) + 1,
             int(max(cx - w * core / 2, 0)):int(min(cx + w * core / 2, X1 - X0)) + 1]
    if not c0.size:
        return float("nan")
    outer = np.ones((Y1 - Y0, X1 - X0), bool)
    bx0, by0 = int(round(x)) - X0, int(round(y)) - Y0
    outer[max(by0, 0):max(by0 + int(round(h)), 0), max(bx0, 0):max(bx0 + int(round(w)), 0)] = False
    around = lab[outer]
    if not len(around):
        return float("nan")
    d = np.median(c0.reshape(-1, 3), axis=0) - np.median(around, axis=0)
    return float(np.sqrt((d**2).sum()))


def contrasts(bodies: Sequence[Body], names: Sequence[str]) -> dict[str, np.ndarray]:
    """`contrast` of every box of each class in `names` (finite ones), each image read once."""
    out: dict[str, list[float]] = {n: [] for n in names}
    last, img = None, None
    for b in bodies:  # read_bodies lists an image's boxes together
        if b.name not in out:
            continue
        if b.image != last:
            last, img = b.image, read_image(b.image)
        out[b.name].append(contrast(img, pixel_box(b.bbox, b.width, b.height)))
    return {n: (v := np.array(c, float))[np.isfinite(v)] for n, c in out.items()}


def contrast_line(name: str, real: np.ndarray | None, synth: np.ndarray) -> str:
    """One line: the class's part-to-surround contrast (Delta E) at the 10th percentile, the
    median and the 90th, and the share under 15 (faint), each side."""

    def side(v: np.ndarray) -> str:
        if not len(v):
            return "no boxes"
        p10, p50, p90 = np.percentile(v, [10, 50, 90])
        return f"{p10:.0f} / {p50:.0f} / {p90:.0f}, {100 * np.mean(v < 15):.0f} % under 15"

    line = f"gap {name}: contrast Delta E p10 / median / p90 "
    return line + (f"synthetic {side(synth)}; no real set" if real is None
                   else f"real {side(real)}; synthetic {side(synth)}")


def _text(img: np.ndarray, s: str, org: tuple[int, int], scale: float, bold: bool = False):
    cv2.putText(img, s, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (235, 235, 235), 1 + bold,
                cv2.LINE_AA)


def montage(
    blocks: Sequence[tuple[Sequence[str], Sequence[np.ndarray]]],
    n: int,
    cols: int = 8,
    cell: int = CELL,
    title: str = "",
) -> np.ndarray:
    """Row blocks of crops under a title: each block room for `n` crops in rows of `cols`, its
    text lines (the first in bold) to the left; a block with fewer crops leaves cells grey.

    Shape: (HEADER + blocks * rows * (cell + PAD) + PAD, LABEL_W + cols * (cell + PAD) + PAD, 3),
    rows = ceil(n / cols)."""
    rows = -(-n // cols)
    step = cell + PAD
    out = np.full((HEADER + len(blocks) * rows * step + PAD, LABEL_W + cols * step + PAD, 3),
                  GREY, np.uint8)
    out[:HEADER] = 40
    _text(out, title, (8, HEADER - 8), 0.5)
    for k, (lines, crops) in enumerate(blocks):
        top = HEADER + k * rows * step + PAD
        if k:  # a line between blocks, darker between classes
            out[top - PAD : top, :] = 40 if k % 2 == 0 else 70
        for j, s in enumerate(lines):
            _text(out, s, (8, top + 22 + 20 * j), 0.55 if j == 0 else 0.42, bold=j == 0)
        for i, c in enumerate(crops[:n]):
            r, q = divmod(i, cols)
            y, x = top + r * step, LABEL_W + PAD + q * step
            out[y : y + cell, x : x + cell] = c
    return out


def median(v: np.ndarray) -> float:
    return float(np.median(v)) if len(v) else float("nan")


def summary(name: str, real: np.ndarray | None, synth: np.ndarray) -> str:
    """One line: the class's median box long / short side in px and its box count, each side."""

    def side(v: np.ndarray) -> str:
        return f"{median(v[:, 0]):.1f} / {median(v[:, 1]):.1f} px ({len(v)} boxes)"

    line = f"gap {name}: median box long / short side "
    if real is None:
        return line + f"synthetic {side(synth)}; no real set"
    ratio = ""
    if len(real) and len(synth):
        ratio = (f"; synthetic / real {median(synth[:, 0]) / median(real[:, 0]):.2f} x "
                 f"/ {median(synth[:, 1]) / median(real[:, 1]):.2f} x")
    return line + f"real {side(real)}, synthetic {side(synth)}{ratio}"


def size_png(
    classes: Sequence[str],
    real: dict[str, np.ndarray] | None,
    synth: dict[str, np.ndarray],
    labels: tuple[str, str] = ("real", "synthetic"),
) -> bytes:
    """PNG: per class (a row) the box long side and short side (columns), real and synthetic
    overlaid as densities on shared bins (their counts differ), medians dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(classes), 2, figsize=(10, 2.3 * len(classes) + 0.4),
                             squeeze=False)
    sets = ([(labels[0], real, "tab:blue")] if real else []) + [(labels[1], synth, "tab:orange")]
    for r, name in enumerate(classes):
        for c, what in enumerate(("long side", "short side")):
            ax = axes[r][c]
            vals = [(lab, d[name][:, c], col) for lab, d, col in sets if len(d[name])]
            if vals:
                bins = np.histogram_bin_edges(np.concatenate([v for _, v, _ in vals]), bins=40)
                for lab, v, col in vals:
                    ax.hist(v, bins=bins, density=True, alpha=0.45, color=col,
                            label=f"{lab}: median {median(v):.1f} px, n={len(v)}")
                    ax.axvline(median(v), color=col, ls="--", lw=1)
                ax.legend(fontsize=7, loc="upper right")
            ax.set_title(f"{name}: box {what} (px)", fontsize=9)
            ax.tick_params(labelsize=7)
            ax.set_yticks([])
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
