"""Box geometry (pickplace/vision/geometry.py), and the floors it lets data/ keep."""

import re
from pathlib import Path

import numpy as np

from pickplace.vision.geometry import centres_in_boxes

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
