"""The Calibrate page's API (studio/calibrate.py): the markers on a rendered tilted frame, the
calibration file it writes (the cell then uses it), and the hand-eye fit from jogging the sim arm
onto the four workspace corners, whose transform file sorts a scene (and a wrong one does not)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from pickplace.arm.handeye import corners_cm, read_transform
from pickplace.arm.planner import Transform
from pickplace.vision.calibration import read_calibration
from tests.conftest import compose_cfg, run_module
from tests.studio.test_cell import client_for, truth_jsonl
from tests.vision.test_calibration import tilted_sheet

SIM = Transform((-150.0, 120.0), 0.0, 10.0, False)  # arm/grbl.yaml's: where the sim's parts lie


def post(client, path, who="a", **body):
    return client.post(f"/api/{path}", headers={"X-Cell-Client": who}, json=body)


@pytest.fixture(scope="module")
def sheet(tmp_path_factory):
    d = tmp_path_factory.mktemp("calpage")
    bgr, _ = tilted_sheet(10.0, 2.5)
    cv2.imwrite(str(d / "sheet.png"), bgr)
    return d / "sheet.png"


def test_markers_found_and_the_file_written_is_calibrates(sheet, tmp_path):
    out = tmp_path / "cal.json"
    c, con = client_for([f"source={sheet}", f"out={tmp_path / 'run'}",
                         f"studio.calibrate.out={out}"])
    m = c.get("/api/calibrate").json()
    assert [f["id"] for f in m["found"]] == [0, 1, 2, 3] and m["missing"] == [] and m["ok"]
    assert m["reprojection_error_mm"]["max"] < 0.5
    assert m["in_use"]["text"] == "no model (weights=): nothing to place"
    bad = c.get("/api/calibrate?size_cm=5,5&marker_cm=3")
    assert bad.status_code == 400 and "half the shorter side" in bad.json()["error"]
    jpg = c.get("/api/calibrate/frame.jpg")
    img = cv2.imdecode(np.frombuffer(jpg.content, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape[1] == 800
    r = post(c, "calibrate/write")
    assert r.status_code == 200 and r.json()["written"] == str(out)
    # the same file python -m pickplace.calibrate writes from the same frame
    ref = tmp_path / "ref.json"
    cli = run_module("pickplace.calibrate", f"source={sheet}", f"out={ref}")
    assert cli.returncode == 0, cli.stderr
    a, b = read_calibration(out), read_calibration(ref)
    assert np.allclose(a.px_to_cm, b.px_to_cm) and a.image_size == b.image_size
    assert json.loads(out.read_text())["source"] == str(sheet)


def test_a_frame_without_all_markers_writes_nothing(tmp_path):
    bgr, _ = tilted_sheet(drop=(2,))
    cv2.imwrite(str(tmp_path / "f.png"), bgr)
    out = tmp_path / "cal.json"
    c, _ = client_for([f"source={tmp_path / 'f.png'}", f"out={tmp_path / 'run'}",
                       f"studio.calibrate.out={out}"])
    m = c.get("/api/calibrate").json()
    assert m["missing"] == [2] and not m["ok"] and "2 (bottom-right) not found" in m["why"]
    r = post(c, "calibrate/write")
    assert r.status_code == 409 and not out.exists()


def jog_to_corners(c, size_cm, off_mm=(0.0, 0.0)) -> list[float]:
    """Jog onto each corner where the sim's parts put it (off by `off_mm`), noting each; the
    fit's residuals."""
    assert post(c, "handeye/open").status_code == 200
    for k, ws in enumerate(corners_cm(size_cm)):
        x, y = SIM.apply(ws)
        r = post(c, "handeye/jog", x=x + off_mm[0], y=y + off_mm[1], z=2.0)
        assert r.status_code == 200, r.json()
        assert r.json()["position"] == pytest.approx([x + off_mm[0], y + off_mm[1], 2.0])
        assert post(c, "handeye/here", corner=k).status_code == 200
    return c.get("/api/handeye").json()["fit"]["residuals_mm"]


def test_hand_eye_jogs_fits_and_writes_a_transform_that_sorts(tmp_path):
    jsonl, n = truth_jsonl(tmp_path, 1, 12)
    out = tmp_path / "arm.json"
    c, con = client_for([f"source={jsonl}", f"out={tmp_path / 'run'}",
                         f"studio.handeye.out={out}"])
    s = c.get("/api/handeye").json()
    assert not s["open"] and s["limits"]["x"] == [-300.0, 300.0]
    assert post(c, "handeye/jog", dx=10).status_code == 409  # not connected yet
    assert post(c, "handeye/open").status_code == 200
    assert post(c, "cell/start").status_code == 409  # the arm is held for jogging
    start = c.get("/api/handeye").json()["position"]
    for d in ({"dx": 10}, {"dy": -1}, {"dz": 0.1}):
        assert post(c, "handeye/jog", **d).status_code == 200
    at = c.get("/api/handeye").json()["position"]
    assert at == pytest.approx([start[0] + 10, start[1] - 1, start[2] + 0.1])
    r = post(c, "handeye/jog", x=500.0)  # outside limits.x: refused, nothing moves
    assert r.status_code == 400 and "x=500.00 outside" in r.json()["error"]
    assert c.get("/api/handeye").json()["position"] == at
    assert post(c, "handeye/write").status_code == 409  # no corners yet
    post(c, "handeye/close")
    res = jog_to_corners(c, (30.0, 20.0))
    assert max(res) < 0.01
    r = post(c, "handeye/write")
    assert r.status_code == 200 and r.json()["written"] == str(out)
    post(c, "handeye/close")
    tr = read_transform(out)
    assert tr.offset == pytest.approx(SIM.offset, abs=1e-6) and tr.scale == pytest.approx(10.0)
    assert "$H" in (tmp_path / "run" / "bytes.log").read_text()
    # deploy with the file: the scene is sorted; the parts lie where arm.transform puts them
    d = run_module("pickplace.deploy", f"source={jsonl}", f"out={tmp_path / 'd1'}",
                   f"arm.transform.file={out}")
    assert d.returncode == 0, d.stderr
    assert f"transform from {out}" in d.stdout
    assert json.loads((tmp_path / "d1" / "summary.json").read_text())["sim_right"] == n


def test_a_transform_touched_wrongly_misses_and_shows_in_the_residuals(tmp_path):
    jsonl, n = truth_jsonl(tmp_path, 1, 12)
    out = tmp_path / "arm.json"
    c, _ = client_for([f"source={jsonl}", f"out={tmp_path / 'run'}",
                       f"studio.handeye.out={out}"])
    jog_to_corners(c, (30.0, 20.0), off_mm=(12.0, 0.0))  # every corner 12 mm to the right
    assert post(c, "handeye/write").status_code == 200
    post(c, "handeye/close")
    d = run_module("pickplace.deploy", f"source={jsonl}", f"out={tmp_path / 'd'}",
                   f"arm.transform.file={out}")
    assert d.returncode == 0, d.stderr
    assert json.loads((tmp_path / "d" / "summary.json").read_text())["sim_right"] == 0
    # one corner touched wrongly stands out in its residual
    c2, _ = client_for([f"source={jsonl}", f"out={tmp_path / 'run2'}"])
    post(c2, "handeye/open")
    for k, ws in enumerate(corners_cm((30.0, 20.0))):
        x, y = SIM.apply(ws)
        post(c2, "handeye/jog", x=x + (15.0 if k == 2 else 0.0), y=y, z=2.0)
        post(c2, "handeye/here", corner=k)
    res = c2.get("/api/handeye").json()["fit"]["residuals_mm"]
    assert res.index(max(res)) == 2 and max(res) > 5.0  # the corner touched wrongly: the worst
    post(c2, "handeye/close")


def test_a_bad_transform_file_is_one_line(tmp_path):
    (tmp_path / "t.json").write_text('{"kind": "something"}')
    for f, why in ((tmp_path / "none.json", "no such file"),
                   (tmp_path / "t.json", "not an arm transform file")):
        r = run_module("pickplace.deploy", "source=x.jsonl", f"arm.transform.file={f}",
                       "dry_run=true")
        assert r.returncode == 2 and why in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_studio_settings_match_calibrates():
    """The Calibrate page and `python -m pickplace.calibrate` start from the same markers."""
    s, cal = compose_cfg("studio").studio.calibrate, compose_cfg("calibrate")
    assert (s.markers, s.marker_cm, list(s.size_cm), s.out) == (
        cal.markers, cal.marker_cm, list(cal.workspace.size_cm), cal.out)


@pytest.mark.alone  # timed against a moving arm: steadiest alone on the machine
def test_abort_stops_a_jog_and_a_connect_at_once(tmp_path):
    import threading
    import time

    jsonl, _ = truth_jsonl(tmp_path, 1, 4)
    c, con = client_for([f"source={jsonl}", f"out={tmp_path / 'run'}", "arm.sim.time_scale=1"])
    # while the arm homes (2 s at time_scale=1) for jogging
    got = {}
    t = threading.Thread(target=lambda: got.update(open=post(c, "handeye/open")))
    t.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    assert post(c, "cell/abort", who="b").json()["aborted"] is True
    t.join(5)
    assert time.monotonic() - t0 < 1.5 and got["open"].status_code == 409
    assert c.get("/api/cell/state").json()["fault"] == "aborted by the operator"
    # during a long jog (250 mm at 3000 mm/min: 5 s)
    assert post(c, "handeye/open").status_code == 200
    t = threading.Thread(target=lambda: got.update(jog=post(c, "handeye/jog", dx=250)))
    t.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    assert post(c, "cell/abort", who="b").json()["aborted"] is True
    t.join(5)
    assert time.monotonic() - t0 < 1.5
    assert got["jog"].status_code == 409 and "aborted by the operator" in got["jog"].json()["error"]
    s = c.get("/api/handeye").json()
    assert not s["open"] and s["state"] == "fault"
    log = (tmp_path / "run" / "bytes.log").read_text()
    assert log.rindex("TX 21") > log.rindex("G1 X250")  # the stop went out after the move
    assert post(c, "handeye/jog", x=1, y=2, z=3).status_code == 409  # closed: nothing moves


def test_an_empty_go_to_field_keeps_that_axis_and_bad_values_are_400(tmp_path):
    jsonl, _ = truth_jsonl(tmp_path, 1, 4)
    c, _ = client_for([f"source={jsonl}", f"out={tmp_path / 'run'}"])
    assert post(c, "handeye/open").status_code == 200
    r = post(c, "handeye/jog", x=20.0, y=None, z=None)  # NaN from an empty field arrives as null
    assert r.status_code == 200 and r.json()["position"] == [20.0, 150.0, 150.0]
    r = post(c, "handeye/jog", dx="ten")
    assert r.status_code == 400 and "must be numbers" in r.json()["error"]
    post(c, "handeye/close")
