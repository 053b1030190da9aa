"""Calibration by markers (pickplace/vision/calibration.py) on a rendered, tilted sheet.

The sheet is drawn flat at 20 px/cm: the 30 x 20 cm workspace with the four markers at its
corners by the convention (ids 0-3 TL, TR, BR, BL, outer corner on the workspace corner) and
dark dots at known cm, on white paper 2 cm wider each side; a camera tilted 10 degrees sees it
in a 1280 x 720 frame. The truth is the homography it was warped by.
"""

import json

import cv2
import numpy as np
import pytest

from pickplace.data.synth.camera import tilt_homography
from pickplace.errors import UserError
from pickplace.vision import calibration as cal_mod
from pickplace.vision.blobs import find_blobs
from pickplace.vision.calibration import (
    IDS,
    apply_homography,
    detect_markers,
    fit_calibration,
    local_px_per_cm,
    marker_corners_cm,
    read_calibration,
)
from pickplace.vision.locate import WorkspaceSpec, frame_to_cm, locate

SIZE_CM = (30.0, 20.0)
MARKER_CM = 3.0
FRAME = (1280, 720)
SHEET_PX_PER_CM = 20.0
MARGIN_CM = 2.0  # white paper around the workspace: the markers' quiet zone
VIEW_PX_PER_CM = 26.0  # the untilted camera's scale: the workspace fills most of the frame
DOTS_CM = [(7.0, 6.0), (15.0, 10.0), (23.0, 14.5), (9.0, 15.0), (21.5, 5.0)]
DOT_R_CM = 0.4


def tilted_sheet(tilt_deg: float = 10.0, azimuth: float = 0.6, drop: tuple[int, ...] = ()):
    """(BGR frame, the true workspace cm -> frame px homography); markers in `drop` left out."""
    r, m = SHEET_PX_PER_CM, MARGIN_CM
    w, h = SIZE_CM
    sheet = np.full((int((h + 2 * m) * r), int((w + 2 * m) * r)), 255, np.uint8)
    side = int(MARKER_CM * r)
    aruco = cal_mod.dictionary("aruco_4x4_50")
    for i, c in marker_corners_cm(SIZE_CM, MARKER_CM).items():
        if i not in drop:
            x0, y0 = (int(round((v + m) * r)) for v in c[0])
            sheet[y0:y0 + side, x0:x0 + side] = cv2.aruco.generateImageMarker(aruco, i, side)
    for x, y in DOTS_CM:  # sub-pixel centres (shift=4): pixel i's centre is at (i + 0.5) / r cm
        cv2.circle(sheet, (round(((x + m) * r - 0.5) * 16), round(((y + m) * r - 0.5) * 16)),
                   round(DOT_R_CM * r * 16), 0, -1, cv2.LINE_AA, shift=4)
    sheet_to_cm = np.array([[1 / r, 0, 0.5 / r - m], [0, 1 / r, 0.5 / r - m], [0, 0, 1]])
    s = VIEW_PX_PER_CM
    view = np.array([[s, 0, (FRAME[0] - w * s) / 2], [0, s, (FRAME[1] - h * s) / 2], [0, 0, 1]])
    cm_to_frame = tilt_homography(FRAME, tilt_deg, azimuth) @ view
    frame = cv2.warpPerspective(sheet, cm_to_frame @ sheet_to_cm, FRAME, flags=cv2.INTER_LINEAR,
                                borderValue=255)
    return cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR), cm_to_frame


def _dark(bgr: np.ndarray):
    """A stand-in extractor: the dark pixels' blobs (dots and markers)."""
    return find_blobs(bgr[..., 0] < 128)


def _dot_centres_px(bgr: np.ndarray, cm_to_frame: np.ndarray) -> np.ndarray:
    """Each dot's centroid in the frame, found near where the truth puts it."""
    _, _, _, cen = cv2.connectedComponentsWithStats((bgr[..., 0] < 128).astype(np.uint8))
    truth = apply_homography(cm_to_frame, DOTS_CM)
    return np.array([cen[np.argmin(np.linalg.norm(cen - p, axis=1))] for p in truth])


@pytest.fixture(scope="module")
def sheet():
    return tilted_sheet()


def test_the_markers_lie_at_the_corners_by_the_convention():
    c = marker_corners_cm(SIZE_CM, MARKER_CM)
    assert np.array_equal(c[0], [[0, 0], [3, 0], [3, 3], [0, 3]])  # outer corner on (0, 0)
    assert np.array_equal(c[1][1], [30, 0]) and np.array_equal(c[2][2], [30, 20])
    assert np.array_equal(c[3][3], [0, 20]) and np.array_equal(c[2][0], [27, 17])
    with pytest.raises(UserError, match="marker_cm=11: four markers must fit"):
        marker_corners_cm(SIZE_CM, 11.0)


@pytest.mark.parametrize("azimuth", [0.6, 2.5, 4.2])
def test_a_tilted_sheet_calibrates_to_a_tenth_of_a_mm_and_the_dots_map_back(azimuth):
    bgr, truth = tilted_sheet(10.0, azimuth)
    found = detect_markers(bgr, "aruco_4x4_50")
    assert sorted(found) == list(IDS)
    cal = fit_calibration(found, FRAME, SIZE_CM, MARKER_CM)
    med, worst = cal.error_mm
    assert med < 0.5 and worst < 0.5, cal.error_mm
    # The fitted map is the true one: the workspace corners as the camera sees them -> cm.
    corners = [(0, 0), (30, 0), (30, 20), (0, 20)]
    got = apply_homography(cal.px_to_cm, apply_homography(truth, corners))
    assert np.abs(got - corners).max() < 0.05
    dots = _dot_centres_px(bgr, truth)
    err = np.linalg.norm(apply_homography(cal.px_to_cm, dots) - DOTS_CM, axis=1)
    assert err.max() < 0.1, err
    # Ignoring the tilt: the best scale, rotation and offset through the same 16 corners.
    px = np.concatenate([found[i] for i in IDS]).astype(np.float32)
    cm = np.concatenate([marker_corners_cm(SIZE_CM, MARKER_CM)[i] for i in IDS])
    sim, _ = cv2.estimateAffinePartial2D(px, cm.astype(np.float32))
    flat = np.linalg.norm(dots @ sim[:, :2].T + sim[:, 2] - DOTS_CM, axis=1)
    assert flat.max() > 0.2 and flat.max() > 10 * err.max(), (flat, err)
    # The scale at the frame centre is the camera's there (the truth's local scale).
    centre = ((FRAME[0] - 1) / 2, (FRAME[1] - 1) / 2)
    true_ppcm = local_px_per_cm(np.linalg.inv(truth), centre)
    assert cal.px_per_cm == pytest.approx(true_ppcm, rel=0.005)
    assert cal.px_per_cm != pytest.approx(VIEW_PX_PER_CM, rel=0.005)  # the tilt changed it


@pytest.mark.parametrize("drop, names", [((2,), "marker id 2 (bottom-right) not found"),
                                         ((0, 3), "marker ids 0 (top-left), 3 (bottom-left)")])
def test_a_missing_marker_is_one_line_naming_its_id(drop, names):
    bgr, _ = tilted_sheet(drop=drop)
    found = detect_markers(bgr, "aruco_4x4_50")
    with pytest.raises(UserError) as e:
        fit_calibration(found, FRAME, SIZE_CM, MARKER_CM)
    msg = str(e.value)
    assert names in msg and len(msg.splitlines()) == 1, msg
    assert f"seen: {', '.join(str(i) for i in IDS if i not in drop)}" in msg


def test_another_dictionary_sees_no_markers(sheet):
    assert detect_markers(sheet[0], "aruco_5x5_50") == {}
    with pytest.raises(UserError, match="markers=aruco_9x9_50: unknown"):
        detect_markers(sheet[0], "aruco_9x9_50")


def test_every_schema_dictionary_name_is_opencvs():
    from pickplace.schema.tables import MARKERS

    assert set(MARKERS.names) == set(cal_mod.DICTIONARIES)
    for name in MARKERS.names:
        assert cal_mod.dictionary(name).bytesList.shape[0] >= 50


@pytest.fixture(scope="module")
def calibrated(sheet, tmp_path_factory):
    """The sheet's calibration, written and read back as a file."""
    cal = fit_calibration(detect_markers(sheet[0], "aruco_4x4_50"), FRAME, SIZE_CM, MARKER_CM)
    path = tmp_path_factory.mktemp("cal") / "calibration.json"
    path.write_text(json.dumps(cal.to_dict()))
    return cal, path


def test_the_file_round_trips(calibrated):
    cal, path = calibrated
    d = json.loads(path.read_text())
    assert d["format"] == 1 and d["kind"] == "pickplace-calibration"
    assert d["image_size"] == [1280, 720] and d["size_cm"] == [30.0, 20.0]
    assert d["markers"] == "aruco_4x4_50" and d["marker_cm"] == 3.0 and d["ids"] == [0, 1, 2, 3]
    assert set(d["reprojection_error_mm"]) == {"median", "max"}
    back = read_calibration(path)
    assert np.array_equal(back.px_to_cm, cal.px_to_cm) and back.path == str(path)
    assert back.image_size == cal.image_size and back.error_mm == cal.error_mm


def test_a_bad_file_is_one_line_naming_it(tmp_path):
    with pytest.raises(UserError, match=r"workspace.calibration=\S+nope.json: no such file"):
        read_calibration(tmp_path / "nope.json")
    (tmp_path / "x.json").write_text('{"kind": "pickplace-export"}')
    with pytest.raises(UserError, match="x.json: not a calibration file"):
        read_calibration(tmp_path / "x.json")
    (tmp_path / "y.json").write_text('{"kind": "pickplace-calibration", "format": 1}')
    with pytest.raises(UserError, match="y.json: missing or malformed 'image_size'"):
        read_calibration(tmp_path / "y.json")


def test_locate_with_a_calibration_gives_the_dots_cm_at_the_cameras_scale(sheet, calibrated):
    bgr, _ = sheet
    cal, path = calibrated
    ws = WorkspaceSpec(calibration=read_calibration(path))
    assert ws.px_per_cm == pytest.approx(cal.px_per_cm)  # not the default 37.8
    found = locate(bgr, _dark, ws)
    assert len(found) == len(DOTS_CM) + 4  # and the markers
    got = np.array([o.center_cm for o in found])
    for d in DOTS_CM:
        assert np.linalg.norm(got - d, axis=1).min() < 0.1
    assert frame_to_cm(ws, bgr.shape, found[0].center_px) == pytest.approx(found[0].center_cm)


def test_a_frame_of_another_size_is_one_line_naming_both_sizes(calibrated):
    cal, path = calibrated
    ws = WorkspaceSpec(calibration=read_calibration(path))
    with pytest.raises(UserError) as e:
        locate(np.full((480, 640, 3), 255, np.uint8), _dark, ws)
    msg = str(e.value)
    assert "1280x720" in msg and "640x480" in msg and len(msg.splitlines()) == 1
    with pytest.raises(UserError, match="640x480"):
        frame_to_cm(ws, (480, 640, 3), (10.0, 10.0))


def test_a_calibration_excludes_corners_and_another_size(calibrated):
    cal, _ = calibrated
    with pytest.raises(ValueError, match="corners_px"):
        WorkspaceSpec(size_cm=SIZE_CM, corners_px=((0, 0), (1, 0), (1, 1), (0, 1)),
                      calibration=cal)
    with pytest.raises(ValueError, match=r"size_cm=\[20.0, 20.0\]"):
        WorkspaceSpec(size_cm=(20.0, 20.0), calibration=cal)
    assert WorkspaceSpec(size_cm=SIZE_CM, calibration=cal).px_per_cm == cal.px_per_cm
