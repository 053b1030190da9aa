"""The `robust` extractor: part bodies in real, cluttered photos (a tray on a desk, leads, hands).

Stages, each a group of settings in `RobustConfig` (config.py), each drawn by debug=True:
  1. workspace   the bright tray: brightest large region, filled, closed (stages.py)
  2. foreground  darker than a cheap local-background estimate, or more colourful than the
                 surface; faint pixels make a region, strong ones its core, and a region is
                 trimmed to near its cores (a soft shadow has none)
  3. leads       an opening a little wider than a lead wire: wires vanish, bodies stay
  4. split       touching bodies cut apart between their cores, then at the dents of their
                 joint outline (split.py)
  5. filter      size and shape in cm; optionally blobs cut by the workspace edge
Everything runs at `work_scale` of the frame; boxes come back in full-resolution pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pickplace.paper import PX_PER_CM_96DPI
from pickplace.vision.robust import draw
from pickplace.vision.robust import split as sp
from pickplace.vision.robust import stages as st
from pickplace.vision.robust.config import RobustConfig
from pickplace.vision.types import Blob

DEFAULT = RobustConfig()  # frozen, so one shared instance is safe as a default


@dataclass(frozen=True)
class _Part:
    """A candidate body at work scale: box, mask inside the box, pixel count."""

    box: tuple[int, int, int, int]
    mask: np.ndarray
    area: int


def extract_robust(bgr: np.ndarray, cfg: RobustConfig = DEFAULT,
                   px_per_cm: float = PX_PER_CM_96DPI, debug: bool = False):
    """Part bodies in an HxWx3 uint8 BGR frame -> list[Blob] in full-resolution pixels.

    With `debug=True` returns `(blobs, stages)`: each stage's name mapped to a BGR uint8
    picture (work scale, except "final": the input frame with the boxes drawn).
    """
    bgr = _check_frame(bgr)
    s = cfg.work_scale
    ppc = px_per_cm * s  # work-scale pixels per cm
    size = (max(round(bgr.shape[1] * s), 1), max(round(bgr.shape[0] * s), 1))
    small = bgr if s == 1 else cv2.resize(bgr, size, interpolation=cv2.INTER_AREA)
    gray = cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)
    inside = _workspace(gray, cfg, ppc)
    faint, strong = _foreground(small, gray, inside, cfg, ppc)
    bodies = _unlead(faint, cfg, ppc)
    cores = None if strong is None else _unlead(strong & bodies, cfg, ppc)
    found = _trim(st.regions(bodies, cfg.min_area_cm2 * ppc**2), cores, cfg, ppc)
    parts = _split(found, cfg, ppc)
    parts = [q for p in parts for q in _second_chance(p, cfg, ppc)]
    ring = _edge_ring(inside, cfg)
    keep = [_size_ok(p, cfg, ppc) and not _on_edge(p, ring) for p in parts]
    scale = (bgr.shape[1] / small.shape[1], bgr.shape[0] / small.shape[0])  # full px per work px
    blobs = [_to_full(p, scale, bgr.shape[:2]) for p, k in zip(parts, keep, strict=True) if k]
    if not debug:
        return blobs
    stages = {
        "workspace": draw.dim_outside(small, inside),
        "foreground": draw.overlay(small, faint, strong),
        "leads_removed": draw.overlay(small, bodies),
        "split": draw.draw_parts(small, [(p.box, p.mask) for p in parts],
                                 [p.box for p, k in zip(parts, keep, strict=True) if not k]),
        "final": draw.draw_blobs(bgr, blobs),
    }
    return blobs, stages


# --- stage glue: settings in cm -> pixels, and the choice between methods ----------------------


def _check_frame(bgr: np.ndarray) -> np.ndarray:
    bgr = np.asarray(bgr)
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8 or bgr.size == 0:
        raise ValueError(f"extract_robust: want an HxWx3 uint8 BGR frame, got {bgr.dtype} "
                         f"{bgr.shape}")
    return bgr


def _workspace(gray: np.ndarray, cfg: RobustConfig, ppc: float) -> np.ndarray:
    if cfg.workspace != "auto":
        return np.ones(gray.shape, bool)
    shrink = 4  # the tray is huge: a 4x smaller image finds it as well, 16x cheaper
    ws = st.workspace_mask(st.shrink_to(gray, shrink), cfg.workspace_rel,
                           cfg.workspace_close_cm * ppc / shrink,
                           cfg.workspace_margin_cm * ppc / shrink,
                           cfg.workspace_full_share)
    if ws.all():
        return np.ones(gray.shape, bool)
    return cv2.resize(ws.view(np.uint8), gray.shape[::-1],
                      interpolation=cv2.INTER_NEAREST).view(bool)


def _foreground(small, gray, inside, cfg: RobustConfig, ppc: float):
    """(faint, strong-or-None) masks inside the workspace."""
    faint = np.zeros(gray.shape, bool)
    strong = None
    if cfg.foreground in ("contrast", "both"):
        # The surface is never darker than the workspace rule allows, so a dark thing wider
        # than the closing (a hand, a heap) is foreground, not background.
        floor = int(cfg.workspace_rel * st.bright_level(gray))
        bg = cv2.max(st.background(gray, cfg.background_cm * ppc), np.full_like(gray, floor))
        faint = st.darker_than(gray, bg, cfg.dark_rel)
        colour = (st.colourful(st.chroma(small), inside, cfg.chroma_above)
                  if cfg.chroma_above > 0 else None)
        if colour is not None:
            faint = faint | colour
        if cfg.core_dark_rel > cfg.dark_rel:
            strong = st.darker_than(gray, bg, cfg.core_dark_rel)
            strong = (strong | colour if colour is not None else strong) & inside
    if cfg.foreground in ("edges", "both"):
        faint = faint | st.canny_filled(gray, cfg.edge_close_cm * ppc)
    return faint & inside, strong


def _unlead(mask: np.ndarray, cfg: RobustConfig, ppc: float) -> np.ndarray:
    """Leads off (opening), then bodies cut by a light band rejoined (closing)."""
    return st.close_mask(st.open_mask(mask, cfg.lead_open_cm * ppc), cfg.join_cm * ppc)


def _trim(found, cores: np.ndarray | None, cfg: RobustConfig, ppc: float):
    """Faint regions trimmed to near their cores, as (box, mask, area, cores in the mask)."""
    min_px = cfg.min_area_cm2 * ppc**2
    for (x, y, w, h), mask, area in found:
        if cores is None:
            yield (x, y, w, h), mask, area, None
            continue
        trimmed, kept = st.trim_to_cores(mask, cores[y:y + h, x:x + w], min_px,
                                         cfg.core_reach_cm * ppc, cfg.split_min_area_cm2 * ppc**2)
        if trimmed is mask:
            yield (x, y, w, h), mask, area, kept
            continue
        for (bx, by, bw, bh), m, a in st.regions(trimmed, min_px):  # trimming can cut it up
            yield (x + bx, y + by, bw, bh), m, a, kept[by:by + bh, bx:bx + bw] & m


def _split(found, cfg: RobustConfig, ppc: float) -> list[_Part]:
    """Regions -> parts; the large ones split into touching bodies as `cfg.split` says."""
    min_px = cfg.min_area_cm2 * ppc**2
    split_px = cfg.split_min_area_cm2 * ppc**2
    out: list[_Part] = []
    for (x, y, w, h), mask, area, cores in found:
        if cfg.split == "none" or area < split_px:
            out.append(_Part((x, y, w, h), mask, area))
            continue
        # Separate cores in one blob are separate bodies, whatever its outline says.
        first = [mask] if cores is None else sp.split_by_cores(mask, cores)
        pieces = []
        for m in first:
            if cfg.split == "dents":
                pieces += sp.cut_at_dents(m, cfg.split_dent_cm * ppc, min_px, cfg.split_solidity,
                                          cfg.split_waist_cm * ppc, cfg.split_lone_solidity,
                                          cfg.split_one_body_cm2 * ppc**2)
            else:
                pieces += sp.split_necks(m, cfg.split_neck, cfg.split_min_radius_cm * ppc)
        out.extend(_tight(p, x, y) for p in pieces)
    return [p for p in out if p.area > 0]


def _second_chance(p: _Part, cfg: RobustConfig, ppc: float) -> list[_Part]:
    """An oversized blob, opened again `reopen` times wider, split, as its own parts.

    What is too big for one body is mostly a body still tied to a lead pair lying side by
    side, a shadow strip or the tray's wall; the wider opening cuts those ties. Bodies too thin
    for it were never part of such a blob's bulk.
    """
    if cfg.reopen <= 1 or not _too_big(p, cfg, ppc):
        return [p]
    x, y, _, _ = p.box
    opened = st.open_mask(p.mask, cfg.reopen * cfg.lead_open_cm * ppc)
    found = [((bx + x, by + y, bw, bh), m, a, None)
             for (bx, by, bw, bh), m, a in st.regions(opened, cfg.min_area_cm2 * ppc**2)]
    return _split(found, cfg, ppc) or [p]


def _too_big(p: _Part, cfg: RobustConfig, ppc: float) -> bool:
    _, _, w, h = p.box
    return p.area / ppc**2 > cfg.max_area_cm2 or max(w, h) / ppc > cfg.max_side_cm


def _tight(mask: np.ndarray, x0: int, y0: int) -> _Part:
    """A piece of a crop as a part with its own tight box."""
    ys, xs = np.nonzero(mask)
    if ys.size == 0:
        return _Part((x0, y0, 0, 0), mask[:0, :0], 0)
    x1, y1, x2, y2 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
    return _Part((x0 + int(x1), y0 + int(y1), int(x2 - x1), int(y2 - y1)), mask[y1:y2, x1:x2],
                 int(ys.size))


def _size_ok(p: _Part, cfg: RobustConfig, ppc: float) -> bool:
    _, _, w, h = p.box
    lo, hi = min(w, h) / ppc, max(w, h) / ppc
    return (cfg.min_area_cm2 <= p.area / ppc**2 <= cfg.max_area_cm2
            and cfg.min_side_cm <= lo and hi <= cfg.max_side_cm
            and (cfg.max_aspect <= 0 or _aspect(p) <= cfg.max_aspect))


def _aspect(p: _Part) -> float:
    """Long over short side of the blob's rotated bounding rectangle."""
    (_, _), (a, b), _ = cv2.minAreaRect(cv2.findNonZero(p.mask.view(np.uint8)))
    return max(a, b) / max(min(a, b), 1.0)


def _edge_ring(inside: np.ndarray, cfg: RobustConfig) -> np.ndarray | None:
    """The workspace's outermost pixels (the frame border counts as edge), or None if unused."""
    if not cfg.reject_edge or cfg.workspace == "none":
        return None
    core = cv2.erode(inside.view(np.uint8), np.ones((3, 3), np.uint8),
                     borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return inside & ~core.view(bool)


def _on_edge(p: _Part, ring: np.ndarray | None) -> bool:
    if ring is None:
        return False
    x, y, w, h = p.box
    return bool(np.any(ring[y:y + h, x:x + w] & p.mask))


def _to_full(p: _Part, scale: tuple[float, float], shape: tuple[int, int]) -> Blob:
    """A work-scale part as a Blob in full-resolution pixels (box edges scaled, mask resized)."""
    x, y, w, h = p.box
    fx, fy = scale
    x0, y0 = int(round(x * fx)), int(round(y * fy))
    x1, y1 = min(int(round((x + w) * fx)), shape[1]), min(int(round((y + h) * fy)), shape[0])
    fw, fh = max(x1 - x0, 1), max(y1 - y0, 1)
    mask = cv2.resize(p.mask.view(np.uint8), (fw, fh), interpolation=cv2.INTER_NEAREST)
    return Blob((x0, y0, fw, fh), int(np.count_nonzero(mask)), mask.view(bool))
