"""Centre heatmaps (CenterNet, Zhou et al. 2019): the learned detector's targets and its decoder.

Pure numpy, shared by training (targets) and deployment (decode, no torch). A frame at the net's
scale maps to outputs at 1/`stride`: per class a heatmap with a Gaussian peak of 1 at each body's
centre cell, and at that cell the sub-cell offset of the centre, the log of the body box's size in
input pixels, and the body's angle as (sin 2θ, cos 2θ) — the doubled angle, because a body turned
by 180 degrees is the same body.

Partial labels: a class's channel is taught as background only on frames that label the class
exhaustively (`channel_mask`); its labelled peaks are taught everywhere. Objects of no class
(`cls < 0`, the synthetic `OTHER` parts) draw no peak: they are background for every class,
except in the channels a box is `unsure` of (an OTHER box of data that never named a class now
trained: it may be one), which are taught nothing inside it (`keep`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STRIDE = 4  # outputs at 1/4 of the net's input, as CenterNet
MIN_SIGMA = 0.6  # output cells: a body a few cells small still gets a peak the net can hit


@dataclass(frozen=True)
class Targets:
    """Training targets of one frame at output resolution (h, w) for K classes."""

    heat: np.ndarray  # (K, h, w) float32: Gaussian peaks, 1 at each centre cell
    channel_mask: np.ndarray  # (K,) float32: 1 where the frame's negatives of the class count
    reg: np.ndarray  # (6, h, w) float32: offset x, y; log w, log h; sin 2θ, cos 2θ
    reg_mask: np.ndarray  # (h, w) float32: 1 at centre cells (offset and size are taught there)
    angle_mask: np.ndarray  # (h, w) float32: 1 at centre cells whose angle is known
    keep: np.ndarray  # (K, h, w) float32: 0 inside boxes unsure of the class, else 1


def out_shape(h: int, w: int, stride: int = STRIDE) -> tuple[int, int]:
    """The heatmap's size for an input of h x w (the net pads inputs to a multiple of 16)."""
    return -(-h // stride), -(-w // stride)


def sigmas(w: float, h: float, spread: float, stride: int = STRIDE) -> tuple[float, float]:
    """Per-axis Gaussian spread in output cells (TTFNet's elliptical kernel: `spread` (its alpha,
    0.54 there) of a sixth of the box): a long resistor's peak is long too, so neighbours side by
    side stay apart; a smaller spread leaves a deeper saddle between touching parts' peaks."""
    return (max(MIN_SIGMA, spread * w / stride / 6), max(MIN_SIGMA, spread * h / stride / 6))


def build_targets(
    shape: tuple[int, int],
    boxes: np.ndarray,
    cls: np.ndarray,
    angles_deg: np.ndarray,
    labelled: np.ndarray,
    n_classes: int,
    spread: float,
    stride: int = STRIDE,
    unsure: np.ndarray | None = None,
) -> Targets:
    """Targets for an input of `shape` (h, w) pixels.

    boxes: (n, 4) body boxes [x, y, w, h] in input pixels; cls: (n,) class index, < 0 for none;
    angles_deg: (n,) long-axis angle (NaN: unknown, e.g. a real frame's axis-aligned label);
    labelled: (K,) bool, the classes this frame labels exhaustively; spread: the Gaussians'
    (`sigmas`, the config's task.peak_spread); unsure: (n, K) bool, per box the channels taught
    nothing inside it (None: none).
    """
    oh, ow = out_shape(*shape, stride)
    heat = np.zeros((n_classes, oh, ow), np.float32)
    reg = np.zeros((6, oh, ow), np.float32)
    reg_mask = np.zeros((oh, ow), np.float32)
    angle_mask = np.zeros((oh, ow), np.float32)
    ys, xs = np.arange(oh, dtype=np.float32)[:, None], np.arange(ow, dtype=np.float32)[None, :]
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    for (x, y, bw, bh), k, a in zip(boxes, cls, angles_deg, strict=True):
        if k < 0 or bw <= 0 or bh <= 0:
            continue
        cx, cy = (x + bw / 2) / stride, (y + bh / 2) / stride
        ix, iy = int(np.floor(cx)), int(np.floor(cy))
        if not (0 <= ix < ow and 0 <= iy < oh):
            continue
        sx, sy = sigmas(bw, bh, spread, stride)
        # Centred on the peak cell (not the exact centre), so the peak is exactly 1 there.
        g = np.exp(-((xs - ix) ** 2) / (2 * sx * sx) - ((ys - iy) ** 2) / (2 * sy * sy))
        np.maximum(heat[k], g, out=heat[k])
        reg[0:4, iy, ix] = (cx - ix, cy - iy, np.log(bw), np.log(bh))
        reg_mask[iy, ix] = 1.0
        if np.isfinite(a):
            t = np.radians(2 * a)
            reg[4:6, iy, ix] = (np.sin(t), np.cos(t))
            angle_mask[iy, ix] = 1.0
    mask = np.asarray(labelled, np.float32).reshape(n_classes)
    keep = np.ones((n_classes, oh, ow), np.float32)
    for (x, y, bw, bh), row in zip(boxes, () if unsure is None else unsure, strict=False):
        x0, y0 = max(int(np.floor(x / stride)), 0), max(int(np.floor(y / stride)), 0)
        x1, y1 = max(int(np.ceil((x + bw) / stride)), 0), max(int(np.ceil((y + bh) / stride)), 0)
        keep[np.asarray(row, bool), y0:y1, x0:x1] = 0.0
    return Targets(heat, mask, reg, reg_mask, angle_mask, keep)


def _peaks(score: np.ndarray) -> np.ndarray:
    """Cells that are the largest of their 3x3 neighbourhood (CenterNet's max-pool NMS)."""
    h, w = score.shape
    p = np.pad(score, 1, constant_values=-np.inf)
    nb = np.max([p[dy : dy + h, dx : dx + w] for dy in range(3) for dx in range(3)], axis=0)
    return score >= nb


def decode(
    heat: np.ndarray,
    reg: np.ndarray,
    thresholds: np.ndarray,
    scale: float = 1.0,
    stride: int = STRIDE,
    max_det: int = 200,
) -> list[dict]:
    """Detections from one frame's outputs: heat (K, h, w) in [0, 1], reg (6, h, w).

    A detection is a cell that peaks in the largest class score across classes (one part lit in
    two channels is one detection, of the stronger class) and reaches its class's threshold.
    Coordinates are divided by `scale` (input pixels per frame pixel) into the frame's pixels.
    Returns dicts with class index `cls`, `score`, `probs` (K,), `center` (x, y), `size`
    (w, h) and `angle_deg` in [0, 180), strongest first.
    """
    best = heat.max(0)
    k = heat.argmax(0)
    ok = _peaks(best) & (best >= np.asarray(thresholds, np.float32)[k])
    iy, ix = np.nonzero(ok)
    order = np.argsort(-best[iy, ix], kind="stable")[:max_det]
    iy, ix = iy[order], ix[order]
    out = []
    for y, x in zip(iy.tolist(), ix.tolist(), strict=True):
        ox, oy, lw, lh, s2, c2 = reg[:, y, x].tolist()
        out.append({
            "cls": int(k[y, x]),
            "score": float(best[y, x]),
            "probs": heat[:, y, x].astype(float),
            "center": ((x + ox) * stride / scale, (y + oy) * stride / scale),
            "size": (float(np.exp(np.clip(lw, -5, 8))) / scale,
                     float(np.exp(np.clip(lh, -5, 8))) / scale),
            "angle_deg": float(np.degrees(0.5 * np.arctan2(s2, c2)) % 180.0),
        })
    return out


def box_of(center: tuple[float, float], size: tuple[float, float], width: int, height: int
           ) -> tuple[int, int, int, int]:
    """A whole-pixel [x, y, w, h] box around a decoded centre, inside the frame, at least 1 px."""
    x0 = int(np.clip(np.floor(center[0] - size[0] / 2), 0, width - 1))
    y0 = int(np.clip(np.floor(center[1] - size[1] / 2), 0, height - 1))
    x1 = int(np.clip(np.ceil(center[0] + size[0] / 2), x0 + 1, width))
    y1 = int(np.clip(np.ceil(center[1] + size[1] / 2), y0 + 1, height))
    return x0, y0, x1 - x0, y1 - y0
