"""python -m pickplace.calibrate on a rendered tilted sheet, and its file through extract."""

import json

import cv2
import numpy as np
import pytest

from pickplace.detections import read_jsonl
from tests.conftest import run_module
from tests.vision.test_calibration import DOTS_CM, tilted_sheet


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """(work folder, frame file, calibration file, calibrate's result) of one tilted sheet."""
    work = tmp_path_factory.mktemp("calibrate")
    bgr, _ = tilted_sheet(10.0, 2.5)
    frame = work / "sheet.png"
    cv2.imwrite(str(frame), bgr)
    out = work / "cal" / "calibration.json"
    r = run_module("pickplace.calibrate", f"source={frame}", "markers=aruco_4x4_50",
                   "marker_cm=3", "workspace.size_cm=[30,20]", f"out={out}", cwd=work)
    return work, frame, out, r


def test_the_command_writes_the_file_and_prints_the_error_in_mm(calibrated):
    work, frame, out, r = calibrated
    assert r.returncode == 0, r.stderr
    (line,) = r.stdout.strip().splitlines()
    assert line.startswith("calibrate: markers 0-3 found in") and line.endswith(str(out))
    d = json.loads(out.read_text())
    assert d["format"] == 1 and d["kind"] == "pickplace-calibration" and d["source"] == str(frame)
    assert d["image_size"] == [1280, 720] and d["size_cm"] == [30.0, 20.0] and d["marker_cm"] == 3
    err = d["reprojection_error_mm"]
    assert 0 < err["median"] <= err["max"] < 0.5
    assert f"median {err['median']:.2f} mm, max {err['max']:.2f} mm" in line
    assert np.asarray(d["px_to_cm"]).shape == (3, 3)
    assert sorted(p.name for p in out.parent.iterdir()) == ["calibration.json"]  # no temp left


def test_extract_with_the_calibration_gives_the_dots_in_cm(calibrated):
    work, frame, cal, _ = calibrated
    out = work / "d.jsonl"
    r = run_module("pickplace.extract", f"source={frame}", f"workspace.calibration={cal}",
                   f"out={out}", cwd=work)
    assert r.returncode == 0, r.stderr
    (rec,) = read_jsonl(out)
    got = np.array([d["center_cm"] for d in rec["detections"]])
    err = [np.linalg.norm(got - d, axis=1).min() for d in DOTS_CM]
    assert max(err) < 0.2, err


def test_extract_on_a_frame_of_another_size_is_one_line(calibrated):
    work, frame, cal, _ = calibrated
    small = work / "small.png"
    cv2.imwrite(str(small), cv2.resize(cv2.imread(str(frame)), (640, 360)))
    r = run_module("pickplace.extract", f"source={small}", f"workspace.calibration={cal}",
                   f"out={work}/s.jsonl", cwd=work)
    (line,) = r.stderr.strip().splitlines()
    assert r.returncode == 2 and line.startswith("extract: error: workspace.calibration=")
    assert "1280x720" in line and "640x360" in line and not (work / "s.jsonl").exists()


@pytest.mark.parametrize("what, args, names", [
    ("missing", [], "marker id 1 (top-right) not found in the frame (seen: 0, 2, 3;"),
    ("frame", ["markers=aruco_5x5_50"], "marker ids 0 (top-left), 1 (top-right), 2"),
    ("none", ["source=no/such.png"], "source=no/such.png: no such image file"),
    ("none", ["source=97"], "source=97: cannot open camera 97"),
], ids=["marker 1 missing", "other dictionary", "no such image", "no such camera"])
def test_bad_input_is_one_line_and_no_file(tmp_path, what, args, names):
    bgr, _ = tilted_sheet(drop=(1,) if what == "missing" else ())
    cv2.imwrite(str(tmp_path / "f.png"), bgr)
    r = run_module("pickplace.calibrate", "source=f.png", *args, "out=c.json", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("calibrate: error: ")
    assert names in lines[0], lines[0]
    assert not (tmp_path / "c.json").exists() and "Traceback" not in r.stderr


def test_print_writes_the_markers_true_to_size_as_png_and_pdf(tmp_path):
    from PIL import Image

    from pickplace.vision.calibration import detect_markers

    r = run_module("pickplace.calibrate", "print=sheets/m.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "markers 0-3 of aruco_4x4_50 at 3 cm on a4 -> sheets/m.png" in r.stdout
    with Image.open(tmp_path / "sheets" / "m.png") as im:
        assert im.size == (2480, 3508) and round(im.info["dpi"][0]) == 300
        page = np.asarray(im.convert("L"))
    assert sorted(detect_markers(cv2.cvtColor(page, cv2.COLOR_GRAY2BGR), "aruco_4x4_50")) == \
        [0, 1, 2, 3]
    r = run_module("pickplace.calibrate", "print=m.pdf", "paper=letter", "marker_cm=4",
                   cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    pdf = (tmp_path / "m.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.count(b"/MediaBox") == 1  # one page
    box = [float(v) for v in pdf.split(b"/MediaBox [")[1].split(b"]")[0].split()]
    assert box[2:] == pytest.approx([8.5 * 72, 11 * 72], abs=0.5)  # Letter in points, 1:1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.pdf", "sheets"]


@pytest.mark.parametrize("args, names", [
    (["print=m.jpg"], "print=m.jpg"),
    (["print=m.pdf", "paper=a3"], "paper=a3"),
    (["print=m.pdf", "marker_cm=8"], "marker_cm=8: four markers with their margins do not fit"),
])
def test_a_sheet_that_cannot_be_printed_is_one_line_and_no_file(tmp_path, args, names):
    r = run_module("pickplace.calibrate", *args, cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and names in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []
