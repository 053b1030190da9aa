"""The stages of the `robust` extractor, each a pure function over work-scale arrays.

`pipeline.py` chains them; every function here takes and returns plain uint8 / bool images, so a
stage can be run, tested and drawn on its own. Sizes arrive already in work-scale pixels (the
caller owns the cm -> px conversion). Speed notes: big structuring elements only ever touch
4x-smaller images, and OpenCV's connectedComponentsWithStats (~1 ms a call here, even on an
empty image) is avoided in favour of connectedComponents and findContours (~0.2 ms).
"""

from __future__ import annotations

import cv2
import numpy as np


def disk(diameter: float) -> np.ndarray | None:
    """An elliptic structuring element of about `diameter` px (odd), or None when under 2 px."""
    d = int(round(diameter))
    if d < 2:
        return None
    d |= 1  # odd, so the element is centred and opening / closing do not shift shapes
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))


def shrink_to(img: np.ndarray, factor: int) -> np.ndarray:
    h, w = img.shape[:2]
    return cv2.resize(img, (max(w // factor, 1), max(h // factor, 1)),
                      interpolation=cv2.INTER_AREA)


def background(gray: np.ndarray, diameter: float, shrink: int = 4) -> np.ndarray:
    """The bright surface under the parts: a grey closing done on a `shrink`-times smaller image.

    A closing erases every dark feature narrower than its element, so with a `diameter` wider
    than any body the result is the tray / sheet alone, lighting gradients kept. On a tiny image
    the big element is cheap (a full-size black-hat took 47 ms); upsampling smooths the result.
    """
    small = shrink_to(gray, shrink)
    se = disk(diameter / shrink)
    if se is not None:
        # BORDER_REPLICATE: a part at the frame edge must not let a dark outside in.
        small = cv2.morphologyEx(small, cv2.MORPH_CLOSE, se, borderType=cv2.BORDER_REPLICATE)
    return cv2.resize(small, gray.shape[::-1], interpolation=cv2.INTER_LINEAR)


def chroma(bgr: np.ndarray) -> np.ndarray:
    """max(B, G, R) - min(B, G, R): colourfulness in grey levels, 0 on grey or white.

    Unlike HSV saturation it does not blow up on dark pixels, whose hue is mostly noise.
    """
    b, g, r = cv2.split(bgr)
    return cv2.subtract(cv2.max(cv2.max(b, g), r), cv2.min(cv2.min(b, g), r))


def darker_than(gray: np.ndarray, bg: np.ndarray, rel: float) -> np.ndarray:
    """Pixels darker than the local background by more than `rel` of it (0.15 = 15 % darker).

    Relative, not absolute, so one setting holds in a dim corner and in the bright centre.
    """
    limit = cv2.multiply(bg, rel, dtype=cv2.CV_8U)
    return cv2.compare(cv2.subtract(bg, gray), limit, cv2.CMP_GT).view(bool)


def colourful(chroma_img: np.ndarray, inside: np.ndarray, above: float) -> np.ndarray:
    """Pixels whose chroma beats the surface's typical chroma by `above` grey levels.

    The surface's own tint (a greenish tray) is its median chroma inside the workspace, so a
    tinted tray is not colour; shadows and leads are grey, so they never are either.
    """
    vals = chroma_img[inside] if inside.any() else chroma_img.ravel()
    base = float(np.median(vals[:: max(vals.size // 20000, 1)]))  # a subsample is plenty
    return chroma_img > base + above


def canny_filled(gray: np.ndarray, close: float) -> np.ndarray:
    """Edges (MATLAB's threshold rule on OpenCV's Canny), closed by `close` px, holes filled."""
    from pickplace.vision.canny import canny_fast

    edges, _ = canny_fast(gray)
    return fill_holes(close_mask(edges, close))


def open_mask(mask: np.ndarray, diameter: float) -> np.ndarray:
    """Binary opening by a disk: erases everything narrower than `diameter` px (leads)."""
    se = disk(diameter)
    if se is None:
        return mask
    return cv2.morphologyEx(mask.view(np.uint8), cv2.MORPH_OPEN, se).view(bool)


def close_mask(mask: np.ndarray, diameter: float) -> np.ndarray:
    """Binary closing by a disk: bridges gaps narrower than `diameter` px."""
    se = disk(diameter)
    if se is None:
        return mask
    return cv2.morphologyEx(mask.view(np.uint8), cv2.MORPH_CLOSE, se).view(bool)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """Background not 4-connected to the frame becomes foreground (imfill 'holes')."""
    h, w = mask.shape
    canvas = np.zeros((h + 2, w + 2), np.uint8)
    canvas[1:-1, 1:-1] = mask.view(np.uint8)
    cv2.floodFill(canvas, None, (0, 0), 1, flags=4)
    return (canvas[1:-1, 1:-1] == 0) | mask


def bright_level(gray: np.ndarray, share: float = 0.1) -> float:
    """The grey level that the brightest `share` of the pixels reach (read off the histogram)."""
    hist = cv2.calcHist([gray], [0], None, [256], [0, 256]).ravel()
    above = np.cumsum(hist[::-1])  # pixels at or above each level, brightest first
    return float(255 - int(np.argmax(above >= share * gray.size)))


def workspace_mask(gray_small: np.ndarray, rel: float, close: float, margin: float,
                   full_share: float) -> np.ndarray:
    """The bright workspace (tray) in a small grey image: bright, largest, filled, closed, shrunk.

    Bright is `rel` of the frame's bright level: the tray is the brightest large surface, and
    light varies across it far less than between tray and desk or skin (Otsu splits the dark
    desk from everything else and keeps the lit desk). Filling the largest region's holes takes
    in the parts on it; a closing `close` px wide takes in parts across its outline, but not a
    hand, which is far wider. Eroding by `margin` px drops a tray wall that looks like parts;
    outside the frame counts as workspace, so a tray cut by the frame is not shrunk there. A
    region covering `full_share` of the frame means the frame IS the workspace: all True.
    """
    full = np.ones(gray_small.shape, bool)
    bright = (gray_small >= rel * bright_level(gray_small)).view(np.uint8)
    n, lab = cv2.connectedComponents(bright, connectivity=4, ltype=cv2.CV_32S)
    if n < 2:
        return full
    region = lab == 1 + int(np.argmax(np.bincount(lab.ravel(), minlength=n)[1:]))
    region = close_mask(fill_holes(region), close).view(np.uint8)
    if region.mean() >= full_share:
        return full
    se = disk(2 * margin)
    if se is not None:
        region = cv2.erode(region, se, borderType=cv2.BORDER_CONSTANT, borderValue=1)
    return region.view(bool)


def trim_to_cores(mask: np.ndarray, cores: np.ndarray, min_area: float, reach: float,
                  hull_area: float) -> tuple[np.ndarray, np.ndarray]:
    """One faint region trimmed to within `reach` px of its cores -> (trimmed, counted cores).

    A dark body's soft shadow passes the faint threshold and would widen its box or glue it to
    a neighbour; trimmed to a short reach around the body's core it does neither, while light
    parts next to the core stay (a printed stripe; a can's silver top, inside the hull of its
    dark ring: cores up to `hull_area` px, one body's worth, count with their convex hull).
    Cores under `min_area` px (lead crossings, a resistor's bands) do not count; a region with
    no core (a beige resistor on a light tray) comes back whole: faint is all there is of it.
    """
    c = (cores & mask).view(np.uint8)
    n, lab = cv2.connectedComponents(c, connectivity=8, ltype=cv2.CV_32S)
    if n < 2:
        return mask, c.view(bool)
    big = np.bincount(lab.ravel(), minlength=n) >= min_area
    big[0] = False
    if not big.any():
        return mask, np.zeros(mask.shape, bool)
    kept = big[lab]
    se = disk(2 * reach)
    src = hulls(kept, hull_area).view(np.uint8)
    near = src if se is None else cv2.dilate(src, se, borderType=cv2.BORDER_CONSTANT,
                                              borderValue=0)
    return mask & near.view(bool), kept


def hulls(mask: np.ndarray, max_area: float) -> np.ndarray:
    """`mask` with each outer region of up to `max_area` px replaced by its filled convex hull."""
    cs, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = mask.astype(np.uint8)
    for c in cs:
        if cv2.contourArea(c) <= max_area:
            cv2.fillConvexPoly(out, cv2.convexHull(c), 1)
    return out.view(bool)


def regions(mask: np.ndarray, min_area: float):
    """Outer outlines of `mask` as (box, filled crop mask, area px), for those of `min_area`.

    Holes are filled on the way (the crop is drawn from the outline): a light stripe or a
    glint inside a body is body. After lead removal no ring of wire is left to enclose tray.
    """
    cs, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = []
    for c in cs:
        if cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True) + 1 < min_area:
            continue  # a polygon through pixel centres misses half a pixel all round
        x, y, w, h = cv2.boundingRect(c)
        crop = np.zeros((h, w), np.uint8)
        cv2.drawContours(crop, [c], -1, 1, thickness=cv2.FILLED, offset=(-x, -y))
        area = int(np.count_nonzero(crop))
        if area >= min_area:
            out.append(((x, y, w, h), crop.view(bool), area))
    return out
