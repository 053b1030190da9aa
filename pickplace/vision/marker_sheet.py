"""The calibration markers as a page to print (`python -m pickplace.calibrate print=FILE.pdf`).

One portrait page of A4 or Letter: the four markers 0-3 of the dictionary at their true size
(`marker_cm`, black border included), each in a white margin of two of its cells (ArUco finds a
marker by its black border against white), with its id, the workspace corner it belongs at, its
top edge named and a grey mark at its outer corner (the corner laid ON the workspace corner, the
convention of pickplace/vision/calibration.py); a 5 cm bar with cm ticks to check that the
printer did not scale the page; and the convention in words. A pure function of its settings:
the page as a grey uint8 array at `dpi`, which the entry point writes as PNG or PDF.
"""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.errors import UserError
from pickplace.vision.calibration import CORNER_NAMES, IDS, marker_cells

PAPERS_MM = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}
DPI = 300  # a laser printer's resolution: a 3 cm marker of 6 cells gets 59 px a cell
MARGIN_CM = 1.2  # page edge to content: inside every printer's unprintable border
BAR_CM = 5.0
FONT = cv2.FONT_HERSHEY_SIMPLEX
INK, GREY, PAPER = 0, 110, 255
# (dx, dy) from a marker's centre towards its outer corner: ids 0-3 are TL, TR, BR, BL
OUTWARD = {0: (-1, -1), 1: (1, -1), 2: (1, 1), 3: (-1, 1)}
CONVENTION = (
    "Cut each marker out with its white margin. Lay 0 at the workspace's top-left corner, 1 at",
    "the top-right, 2 bottom-right, 3 bottom-left, each with its TOP edge towards the workspace's",
    "top edge, inside the workspace, its outer corner (the grey mark) ON the workspace corner.",
    "workspace.size_cm is measured between those outer corners; marker_cm is a marker's side.",
)


def _text(img: np.ndarray, s: str, org: tuple[int, int], px: int, colour: int = INK,
          centre: bool = False) -> None:
    """`s` with its baseline at `org`, capitals `px` tall (Hershey simplex: ~22 px at scale 1)."""
    scale = px / 22.0
    thick = max(1, round(px / 14))
    if centre:
        (w, _), _ = cv2.getTextSize(s, FONT, scale, thick)
        org = (org[0] - w // 2, org[1])
    cv2.putText(img, s, org, FONT, scale, colour, thick, cv2.LINE_AA)


def sheet(markers: str, marker_cm: float, paper: str, dpi: int = DPI) -> np.ndarray:
    """The page, (height, width) uint8 grey at `dpi`, portrait. UserError when `paper` is not
    a4 or letter, or four markers of `marker_cm` with their margins do not fit on it."""
    if paper not in PAPERS_MM:
        raise UserError(f"paper={paper}: choose one of {', '.join(PAPERS_MM)}")
    px_cm = dpi / 2.54
    w_mm, h_mm = PAPERS_MM[paper]
    W, H = round(w_mm / 25.4 * dpi), round(h_mm / 25.4 * dpi)
    page = np.full((H, W), PAPER, np.uint8)
    line = round(0.42 * px_cm)  # a text line's pitch
    head, foot = round(2.2 * line), round(len(CONVENTION) * line + 2.6 * px_cm)
    m = round(MARGIN_CM * px_cm)
    cell_w, cell_h = (W - 2 * m) // 2, (H - 2 * m - head - foot) // 2
    cells = marker_cells(markers, IDS[0]).shape[0]
    side = marker_cm * px_cm
    quiet = 2 * side / cells  # two cells of white all round
    room = min(cell_w, cell_h - 3 * line)  # the marker, its margin, two caption lines above
    if side + 2 * quiet > room:
        most = room / px_cm / (1 + 4 / cells)
        raise UserError(f"marker_cm={marker_cm:g}: four markers with their margins do not fit "
                        f"on {paper} (at most {most:.1f} cm); print them on a larger sheet")
    _text(page, f"pickplace calibration markers: {markers}, {marker_cm:g} cm a side "
                "- print at 100 % (no fit-to-page)", (m, m + line), round(0.3 * px_cm))
    for k, i in enumerate(IDS):
        dx, dy = OUTWARD[i]
        col, row = int(dx > 0), int(dy > 0)  # at its own corner: the page reads like the workspace
        cx = m + col * cell_w + cell_w // 2
        cy = m + head + row * cell_h + cell_h // 2
        x0, y0 = round(cx - side / 2), round(cy - side / 2)
        n = round(side)
        pattern = marker_cells(markers, i)
        img = cv2.resize(np.where(pattern, INK, PAPER).astype(np.uint8), (n, n),
                         interpolation=cv2.INTER_NEAREST)
        page[y0:y0 + n, x0:x0 + n] = img
        cap = round(0.28 * px_cm)
        top = round(y0 - quiet - 0.2 * px_cm)
        _text(page, "TOP EDGE", (cx, top), round(0.22 * px_cm), GREY, centre=True)
        _text(page, f"id {i}: the workspace's {CORNER_NAMES[k]} corner",
              (cx, round(top - 1.6 * cap)), cap, centre=True)
        # the outer corner, marked by a grey bracket one cell outside it (in the white margin,
        # which ArUco needs clear only next to the border: the test detects all four)
        c = side / cells
        px_ = round((x0 + n if dx > 0 else x0) + dx * c)
        py_ = round((y0 + n if dy > 0 else y0) + dy * c)
        arm = round(0.6 * px_cm)
        t = max(2, round(0.04 * px_cm))
        cv2.line(page, (px_, py_), (px_ - dx * arm, py_), GREY, t)
        cv2.line(page, (px_, py_), (px_, py_ - dy * arm), GREY, t)
    y = H - m - foot + round(0.9 * px_cm)
    bar = round(BAR_CM * px_cm)
    page[y:y + round(0.3 * px_cm), m:m + bar] = INK
    for c in range(int(BAR_CM) + 1):  # cm ticks under the bar, never past its ends
        x = min(max(m + round(c * px_cm) - 1, m), m + bar - 3)
        page[y:y + round(0.55 * px_cm), x:x + 3] = INK
    _text(page, f"{BAR_CM:g} cm: measure this bar; if it is not {BAR_CM:g} cm the page was "
                "scaled", (m + bar + round(0.4 * px_cm), y + round(0.3 * px_cm)),
          round(0.25 * px_cm))
    for j, s in enumerate(CONVENTION):
        _text(page, s, (m, y + round(1.3 * px_cm) + j * line), round(0.25 * px_cm))
    return page
