"""Box geometry (pickplace/vision/geometry.py), and the floors it lets data/ keep."""

import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.vision.geometry import blob_axis_deg, box_axis_deg, centres_in_boxes, long_axis_deg
from pickplace.vision.types import Blob

PICKPLACE = Path(__file__).resolve().parents[2] / "pickplace"


def test_centres_in_boxes_counts_the_edges_inside():
    boxes = np.array([[0, 0, 10, 10], [5, 5, 10, 10]], float)
    centres = np.array([[0, 0], [10, 10], [12, 12], [10.01, 3], [-1, 5]], float)
    assert centres_in_boxes(boxes, centres).tolist() == [
        [True, True, False, False, False],
        [False, True, True, False, False],
    ]


def test_no_boxes_or_no_centres_give_an_empty_matrix():
    assert centres_in_boxes(np.zeros((0, 4)), np.zeros((3, 2))).shape == (0, 3)
    assert centres_in_boxes(np.zeros((2, 4)), np.zeros((0, 2))).shape == (2, 0)


def test_data_does_not_import_evaluation():
    bad = [
        str(p.relative_to(PICKPLACE))
        for p in sorted((PICKPLACE / "data").rglob("*.py"))
        if re.search(r"^\s*(from|import)\s+pickplace\.evaluation", p.read_text(), re.M)
    ]
    assert bad == []


def _bar(angle_deg: float, size=(200, 200), long=120.0, short=40.0, stretch=(1.0, 1.0)):
    """A filled long x short rectangle at `angle_deg` (+x towards +y, image pixels), its corners
    drawn by hand (not with cv2.boxPoints, whose convention is what is under test), then
    stretched by (sx, sy)."""
    a = np.radians(angle_deg)
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    c = np.array(size, float) / 2
    pts = [c + su * long / 2 * u + sv * short / 2 * v for su, sv in ((1, 1), (-1, 1), (-1, -1),
                                                                     (1, -1))]
    pts = np.array(pts) * np.array(stretch)
    h, w = round(size[1] * stretch[1]), round(size[0] * stretch[0])
    m = np.zeros((h, w), np.uint8)
    cv2.fillPoly(m, [np.round(pts * 16).astype(np.int32)], 1, cv2.LINE_8, shift=4)
    return m.view(bool)


def _diff(a: float, b: float) -> float:
    """Distance between two axis angles, modulo 180."""
    return abs((a - b + 90) % 180 - 90)


@pytest.mark.parametrize("angle", [0, 1, 30, 45, 90, 100, 135, 170, 179])
def test_long_axis_of_rotated_bars(angle):
    got = long_axis_deg(_bar(angle))
    assert 0 <= got < 180 and _diff(got, angle) <= 3


def test_the_wrap_at_180_stays_in_range():
    got = [long_axis_deg(_bar(a)) for a in (179.6, 180, 180.4, -0.4)]
    assert all(0 <= g < 180 for g in got) and max(_diff(g, 0) for g in got) <= 3


def test_a_nonuniform_scale_is_applied_to_the_pixels_not_the_angle():
    # Found in a frame squeezed to half its width: the frame's own angle comes back.
    frame_angle = 30.0
    wide = _bar(frame_angle, size=(400, 200), long=200, short=50)
    squeezed = cv2.resize(wide.view(np.uint8), (200, 200), interpolation=cv2.INTER_NEAREST)
    assert _diff(long_axis_deg(squeezed.view(bool)), frame_angle) > 10  # the squeeze tilts it
    assert _diff(long_axis_deg(squeezed.view(bool), (2.0, 1.0)), frame_angle) <= 3
    # A square's long side depends on the stretch alone.
    sq = np.ones((20, 20), bool)
    assert long_axis_deg(sq, (3.0, 1.0)) == 0.0 and long_axis_deg(sq, (1.0, 3.0)) == 90.0


def test_boxes_without_a_mask_use_the_box_rule():
    assert box_axis_deg(30, 10) == 0.0 and box_axis_deg(10, 10) == 0.0
    assert box_axis_deg(10, 30) == 90.0
    assert blob_axis_deg(Blob((5, 5, 10, 30), 300)) == 90.0
    assert blob_axis_deg(Blob((5, 5, 10, 30), 300), (4.0, 1.0)) == 0.0  # 40 x 30 in the frame
    assert long_axis_deg(np.zeros((10, 30), bool)) == 0.0  # no pixels: the mask's shape
    tall = Blob((0, 0, 40, 200), 1, _bar(100, size=(40, 200), long=150, short=10))
    assert _diff(blob_axis_deg(tall), 100) <= 3  # the mask wins over the box
