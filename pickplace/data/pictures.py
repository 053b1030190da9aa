"""Dataset pictures for a person to look at (`python -m pickplace.data.preview`): a grid of
images, a scene with its labelled boxes and cm centres, an extractor's stages tiled."""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.detections import colour_of

COLOURS = {"CAP": (40, 40, 220), "RES": (200, 110, 20), "OTHER": (40, 160, 40)}


def montage(images: list[np.ndarray], cols: int, cell: tuple[int, int], pad: int = 4) -> np.ndarray:
    """Tile images (each fitted into `cell` = (w, h)) into a grid on grey."""
    rows = -(-len(images) // cols)
    cw, ch = cell
    out = np.full((rows * (ch + pad) + pad, cols * (cw + pad) + pad, 3), 90, np.uint8)
    for i, img in enumerate(images):
        s = min(cw / img.shape[1], ch / img.shape[0])
        im = cv2.resize(
            img, (int(img.shape[1] * s), int(img.shape[0] * s)), interpolation=cv2.INTER_AREA
        )
        r, c = divmod(i, cols)
        y, x = pad + r * (ch + pad), pad + c * (cw + pad)
        out[y : y + im.shape[0], x : x + im.shape[1]] = im
    return out


def annotate(img: np.ndarray, objects: list[dict], scale: float = 1.0) -> np.ndarray:
    """Draw body boxes, labels and cm centres (as given by meta) on a copy of `img`."""
    out = (
        cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        if scale != 1
        else img.copy()
    )
    for o in objects:
        x, y, w, h = (v * scale for v in o["bbox"])
        col = COLOURS.get(o["label"]) or colour_of(o["label"])
        cv2.rectangle(out, (int(x), int(y)), (int(x + w), int(y + h)), col, 1, cv2.LINE_AA)
        cx, cy = o["center_cm"]
        cv2.putText(
            out,
            f"{o['label']} {cx:.1f},{cy:.1f}",
            (int(x), int(y) - 3),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35 * max(scale, 1),
            col,
            1,
            cv2.LINE_AA,
        )
    return out


def stage_montage(img: np.ndarray, name: str, meta: dict) -> np.ndarray:
    """Every stage of an extractor on one scene, tiled with its name (the paper's Figs. 3-8)."""
    from pickplace.vision.extractors import make_extractor

    _, stages = make_extractor({"name": name}, float(meta["px_per_cm"])).debug(img)
    tiles = []
    for title, st in stages.items():
        t = st.astype(np.uint8) * 255 if st.dtype == bool else st
        t = cv2.cvtColor(t, cv2.COLOR_GRAY2BGR) if t.ndim == 2 else t
        t = cv2.resize(t, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_AREA)
        cv2.putText(t, title, (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2, cv2.LINE_AA)
        tiles.append(t)
    return montage(tiles, 3, (img.shape[1] // 2, img.shape[0] // 2))
