import numpy as np
import pytest
from scipy import ndimage

from pickplace.vision.morphology import dilate_rect, fill_holes


def grid(text: str) -> np.ndarray:
    return np.array([[c == "#" for c in row] for row in text.split()], bool)


def test_even_size_dilation_of_one_pixel():
    # strel('rectangle', [2 4]): origin at (1, 2) 1-based, so a pixel grows 0 rows up, 1 down,
    # 1 column left and 2 right (the element itself, placed at its origin).
    bw = np.zeros((6, 8), bool)
    bw[2, 3] = True
    want = grid("""
        ........
        ........
        ..####..
        ..####..
        ........
        ........
    """)
    assert (dilate_rect(bw, (2, 4)) == want).all()


def test_odd_size_and_identity():
    bw = np.zeros((5, 5), bool)
    bw[0, 4] = True  # at a corner: what falls outside is cut off
    want = grid("""
        ...##
        ...##
        .....
        .....
        .....
    """)
    assert (dilate_rect(bw, (3, 3)) == want).all()
    assert (dilate_rect(bw, (1, 1)) == bw).all()
    assert (dilate_rect(bw.astype(np.uint8) * 255, (3, 3)) == want).all()
    with pytest.raises(ValueError, match="size"):
        dilate_rect(bw, (0, 3))


def test_fill_ring_and_diagonal_hole():
    # The hole at (2, 2) reaches the outside only through a diagonal step to (1, 1): the
    # background is 4-connected, so it is a hole and gets filled.
    bw = grid("""
        .....
        ..##.
        .#.#.
        .###.
        .....
    """)
    want = bw.copy()
    want[2, 2] = True
    assert (fill_holes(bw) == want).all()
    ring = np.zeros((7, 7), bool)
    ring[1:6, 1:6] = True
    ring[2:5, 2:5] = False
    full = np.zeros_like(ring)
    full[1:6, 1:6] = True
    assert (fill_holes(ring) == full).all()
    # A gap touching the border is not a hole.
    open_ring = ring.copy()
    open_ring[3, 1] = False
    assert (fill_holes(open_ring) == open_ring).all()


def test_fill_holes_agrees_with_scipy():
    rng = np.random.default_rng(2)
    for _ in range(20):
        bw = rng.random((40, 50)) < 0.55
        assert (fill_holes(bw) == ndimage.binary_fill_holes(bw)).all()
