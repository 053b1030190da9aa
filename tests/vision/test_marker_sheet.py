"""The marker page to print: true size at its dpi, found by ArUco, a 5 cm bar, and markers cut out
of it and laid by its convention calibrate a workspace."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pickplace.errors import UserError
from pickplace.vision.calibration import apply_homography, detect_markers, fit_calibration
from pickplace.vision.marker_sheet import DPI, PAPERS_MM, sheet

PX_CM = DPI / 2.54


@pytest.fixture(scope="module")
def a4() -> np.ndarray:
    return sheet("aruco_4x4_50", 3.0, "a4")


def _found(page: np.ndarray, markers: str = "aruco_4x4_50") -> dict[int, np.ndarray]:
    return detect_markers(cv2.cvtColor(page, cv2.COLOR_GRAY2BGR), markers)


@pytest.mark.parametrize("paper", ["a4", "letter"])
def test_the_page_is_the_paper_at_its_dpi(paper):
    w_mm, h_mm = PAPERS_MM[paper]
    page = sheet("aruco_4x4_50", 3.0, paper)
    assert page.dtype == np.uint8 and page.shape == (round(h_mm / 25.4 * DPI),
                                                     round(w_mm / 25.4 * DPI))


@pytest.mark.parametrize("markers, cm", [("aruco_4x4_50", 3.0), ("aruco_6x6_250", 4.5)])
def test_the_four_markers_are_found_at_their_true_size_laid_out_as_the_workspace(markers, cm):
    found = _found(sheet(markers, cm, "a4"), markers)
    assert sorted(found) == [0, 1, 2, 3]
    for c in found.values():  # the black side, border included, in page px
        sides = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
        assert np.allclose(sides, cm * PX_CM, atol=1.5), sides
        assert abs(c[1, 1] - c[0, 1]) < 1  # upright: its top edge level
    centre = {i: c.mean(0) for i, c in found.items()}
    assert centre[0][0] < centre[1][0] and centre[3][0] < centre[2][0]  # left column: 0, 3
    assert centre[0][1] < centre[3][1] and centre[1][1] < centre[2][1]  # top row: 0, 1


def test_the_check_bar_is_five_cm(a4):
    ink = a4 < 128
    runs = [np.diff(np.flatnonzero(np.diff(np.r_[0, row, 0]))) for row in ink[-1200:]]
    longest = max(r[::2].max() for r in runs if len(r))
    assert longest == pytest.approx(5.0 * PX_CM, abs=2)


def test_markers_cut_out_and_laid_by_the_convention_calibrate_the_workspace(a4):
    found = _found(a4)
    ws, m, s = (30.0, 20.0), 3.0, 20.0  # workspace cm, marker cm, the photo's px/cm
    border = 4.0  # cm of desk (white paper) around the workspace
    desk = np.full((round((ws[1] + 2 * border) * s), round((ws[0] + 2 * border) * s)), 255,
                   np.uint8)
    for i, c in found.items():
        x0, y0 = np.floor(c.min(0)).astype(int)
        n = round(m * PX_CM)
        cut = cv2.resize(a4[y0:y0 + n, x0:x0 + n], (round(m * s), round(m * s)),
                         interpolation=cv2.INTER_AREA)
        # marker i's outer corner ON workspace corner i, the marker inside the workspace
        ox = border + (0 if i in (0, 3) else ws[0] - m)
        oy = border + (0 if i in (0, 1) else ws[1] - m)
        X, Y = round(ox * s), round(oy * s)
        desk[Y:Y + cut.shape[0], X:X + cut.shape[1]] = cut
    bgr = cv2.cvtColor(desk, cv2.COLOR_GRAY2BGR)
    cal = fit_calibration(detect_markers(bgr, "aruco_4x4_50"), (desk.shape[1], desk.shape[0]),
                          ws, m, "aruco_4x4_50")
    corners_px = np.array([[0, 0], [ws[0], 0], [ws[0], ws[1]], [0, ws[1]]]) * s + border * s
    got = apply_homography(cal.px_to_cm, corners_px - 0.5)  # OpenCV's px: centres at integers
    assert np.allclose(got, [[0, 0], [ws[0], 0], [ws[0], ws[1]], [0, ws[1]]], atol=0.1), got


def test_what_cannot_be_printed_is_one_line():
    with pytest.raises(UserError, match=r"paper=a3: choose one of a4, letter"):
        sheet("aruco_4x4_50", 3.0, "a3")
    with pytest.raises(UserError, match=r"marker_cm=9: .* do not fit on a4 \(at most 5\.\d cm\)"):
        sheet("aruco_4x4_50", 9.0, "a4")
    assert sorted(_found(sheet("aruco_4x4_50", 5.5, "a4"))) == [0, 1, 2, 3]  # the largest fits
