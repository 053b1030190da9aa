import math

import cv2
import numpy as np
import pytest

from pickplace.paper import PAPER_CM_PER_PX, PAPER_PX_PER_CM, PX_PER_CM_96DPI
from pickplace.vision.workspace import Workspace, homography_from_points


def test_constants():
    assert math.isclose(PX_PER_CM_96DPI, 37.7952755906, abs_tol=1e-9)
    assert math.isclose(PAPER_CM_PER_PX, 1 / PX_PER_CM_96DPI, abs_tol=1e-9)  # eq. 12 = 2.54/96
    assert math.isclose(PAPER_PX_PER_CM - PX_PER_CM_96DPI, 0.08, abs_tol=1e-9)  # the typo
    assert math.isclose(PAPER_PX_PER_CM / PX_PER_CM_96DPI - 1, 0.0021, abs_tol=5e-5)


def test_scale_px_cm():
    ws = Workspace((30.0, 20.0))
    assert ws.size_px == (1134, 756)  # 1133.86 and 755.91, rounded (eq. 1-2)
    assert np.allclose(ws.px_to_cm([37.7952755906, 0.0]), [1.0, 0.0], atol=1e-9)
    pts = np.array([[0.0, 0.0], [1134.0, 756.0], [567.0, 378.0]])
    cm = ws.px_to_cm(pts)
    assert np.allclose(cm, pts * 2.54 / 96) and np.allclose(ws.cm_to_px(cm), pts)
    assert Workspace.bbox_center((10, 20, 5, 6)) == (12.5, 23.0)


def test_fit_resizes_to_the_workspace():
    ws = Workspace((30.0, 20.0))
    frame = np.full((720, 1280, 3), 200, np.uint8)
    out = ws.fit(frame)
    assert out.shape == (756, 1134, 3) and (out == 200).all()
    assert ws.fit(np.full((300, 400), 9, np.uint8)).shape == (756, 1134)  # enlarging, cubic


CORNERS = np.array([[100.0, 50.0], [900.0, 80.0], [950.0, 600.0], [80.0, 620.0]])


def test_homography_maps_corners_exactly_and_round_trips():
    ws = Workspace.from_corners(CORNERS, (30.0, 20.0))
    assert np.allclose(ws.px_to_cm(CORNERS), [[0, 0], [30, 0], [30, 20], [0, 20]], atol=1e-9)
    ref = cv2.getPerspectiveTransform(CORNERS.astype(np.float32),
                                      np.float32([[0, 0], [30, 0], [30, 20], [0, 20]]))
    assert np.allclose(ws.homography, ref, rtol=1e-6, atol=1e-9)
    pts = np.array([[300.0, 200.0], [512.5, 333.25], [899.0, 590.0]])
    assert np.allclose(ws.cm_to_px(ws.px_to_cm(pts)), pts, atol=1e-9)
    assert ws.px_to_cm(pts[0]).shape == (2,)


def test_fit_rectifies_with_the_homography():
    ws = Workspace.from_corners(CORNERS, (30.0, 20.0))
    frame = np.zeros((700, 1000, 3), np.uint8)
    x, y = ws.cm_to_px([15.0, 10.0])  # the workspace centre as the camera sees it
    cv2.circle(frame, (round(x), round(y)), 6, (255, 255, 255), -1)
    out = ws.fit(frame)
    assert out.shape[:2] == (756, 1134)
    ys, xs = np.nonzero(out[:, :, 0] > 128)
    # Corners map to the rectified frame's corners, the dot to (15, 10) cm * 37.795 px/cm.
    assert abs(xs.mean() - 15 * PX_PER_CM_96DPI) < 1.0
    assert abs(ys.mean() - 10 * PX_PER_CM_96DPI) < 1.0


def test_validation():
    with pytest.raises(ValueError, match="size_cm"):
        Workspace((0.0, 10.0))
    with pytest.raises(ValueError, match="homography"):
        Workspace((10.0, 10.0), homography=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="degenerate"):
        homography_from_points([[0, 0], [1, 1], [2, 2], [3, 3]], CORNERS)
    with pytest.raises(ValueError, match="points"):
        Workspace((1.0, 1.0)).px_to_cm(np.zeros((3, 3)))


def test_frame_to_cm_agrees_with_each_workspace_mode():
    from pickplace.vision.locate import WorkspaceSpec, frame_to_cm

    s = 96 / 2.54
    assert frame_to_cm(WorkspaceSpec(s), (100, 200, 3), (s, 2 * s)) == pytest.approx((1.0, 2.0))
    # eq. 1-2: a 400 x 300 frame resized to a 10 x 5 cm workspace (378 x 189 px)
    got = frame_to_cm(WorkspaceSpec(s, size_cm=(10.0, 5.0)), (300, 400, 3), (200.0, 150.0))
    assert got == pytest.approx((5.0, 2.5), abs=2e-3)
    corners = ((10.0, 20.0), (410.0, 20.0), (410.0, 220.0), (10.0, 220.0))
    ws = WorkspaceSpec(s, size_cm=(20.0, 10.0), corners_px=corners)
    assert frame_to_cm(ws, (300, 500, 3), (210.0, 120.0)) == pytest.approx((10.0, 5.0))
