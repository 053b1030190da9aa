import numpy as np
import pytest

from pickplace.vision.blobs import find_blobs, matlab_bbox


def grid(text: str) -> np.ndarray:
    return np.array([[c == "#" for c in row] for row in text.split()], bool)


BW = grid("""
    .......##
    .#.....##
    ..#......
    .........
    ###......
    #........
""")


def test_boxes_areas_masks():
    blobs = find_blobs(BW)
    assert [(b.bbox, b.area) for b in blobs] == [
        ((0, 4, 3, 2), 4),  # the L at the bottom left
        ((1, 1, 2, 2), 2),  # diagonal pair: one 8-connected blob
        ((7, 0, 2, 2), 4),  # the square at the top right
    ]
    assert blobs[1].mask.tolist() == [[True, False], [False, True]]
    assert blobs[0].mask.tolist() == [[True, True, True], [True, False, False]]
    assert blobs[0].center == (1.5, 5.0)  # eq. 10-11: xmin + w/2, ymin + h/2


def test_matlab_order_is_column_major_row_order_is_not():
    # bwlabel meets column 0 first (the L, top pixel row 4), then column 1 (row 1: the pair);
    # a row-major scan meets the square (row 0) first, then the pair, then the L. (OpenCV's own
    # labels follow neither: its block-based scan numbers the pair before the square.)
    assert [b.bbox[:2] for b in find_blobs(BW, order="matlab")] == [(0, 4), (1, 1), (7, 0)]
    assert [b.bbox[:2] for b in find_blobs(BW, order="row")] == [(7, 0), (1, 1), (0, 4)]
    with pytest.raises(ValueError, match="order"):
        find_blobs(BW, order="zigzag")


def test_same_first_column_sorts_by_its_top_pixel_not_the_box():
    # Both blobs reach column 0. The big one's box starts at row 0, but its pixel in column 0
    # is at row 4, after the single pixel at row 2: bwlabel numbers the single pixel first.
    bw = grid("""
        ..##
        ...#
        #..#
        ...#
        ####
    """)
    assert [b.bbox for b in find_blobs(bw)] == [(0, 2, 1, 1), (0, 0, 4, 5)]
    assert [b.bbox for b in find_blobs(bw, order="row")] == [(0, 0, 4, 5), (0, 2, 1, 1)]


def test_min_area_and_matlab_bbox():
    blobs = find_blobs(BW, min_area=3)
    assert [b.area for b in blobs] == [4, 4]
    assert matlab_bbox(blobs[1]) == (7.5, 0.5, 2, 2)  # [min_col-0.5, min_row-0.5] 1-based
    assert find_blobs(np.zeros((3, 3), bool)) == []
