"""The detections JSONL contract: written atomically, read back with clear errors."""

import json

import numpy as np
import pytest

from pickplace.detections import detection, draw, read_jsonl, write_jsonl


def _rec(**over):
    d = detection((10, 20, 30, 40), (25.0, 40.0), (0.6614, 1.0583), "CAP", 0.93)
    return {"image": "a.jpg", "width": 100, "height": 80, "detections": [d], **over}


def test_round_trip_and_types(tmp_path):
    p = write_jsonl(tmp_path / "sub" / "d.jsonl", [_rec(), _rec(image="b.jpg", detections=[])])
    lines = p.read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[0])["detections"][0] == {
        "label": "CAP",
        "score": 0.93,
        "bbox": [10, 20, 30, 40],
        "center_px": [25.0, 40.0],
        "center_cm": [0.6614, 1.0583],
    }
    assert read_jsonl(p)[1]["image"] == "b.jpg"
    assert [f.name for f in p.parent.iterdir()] == ["d.jsonl"]  # no temp file left


def test_label_and_score_may_be_null(tmp_path):
    d = detection((1, 2, 3, 4), (2.5, 4.0), (0.1, 0.2))
    assert d["label"] is None and d["score"] is None
    p = write_jsonl(tmp_path / "d.jsonl", [_rec(detections=[d])])
    assert read_jsonl(p)[0]["detections"][0]["label"] is None


@pytest.mark.parametrize(
    "line, what",
    [
        ("{not json", "not JSON"),
        ('{"image": "a", "width": 0, "height": 5, "detections": []}', "'width'"),
        ('{"image": "a", "width": 5, "height": 5}', "'detections'"),
        (
            '{"image": "a", "width": 5, "height": 5, "detections": [{"bbox": [1, 2]}]}',
            "detection 0",
        ),
    ],
)
def test_malformed_lines_name_file_and_line(tmp_path, line, what):
    p = tmp_path / "bad.jsonl"
    p.write_text(json.dumps(_rec()) + "\n" + line + "\n")
    with pytest.raises(ValueError) as e:
        read_jsonl(p)
    assert f"{p}:2" in str(e.value) and what in str(e.value)


def test_failed_write_leaves_old_file(tmp_path):
    p = write_jsonl(tmp_path / "d.jsonl", [_rec()])

    def boom():
        yield _rec()
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError):
        write_jsonl(p, boom())
    assert len(read_jsonl(p)) == 1 and len(list(tmp_path.iterdir())) == 1


def test_draw_marks_the_box():
    img = np.full((80, 100, 3), 255, np.uint8)
    out = draw(img, _rec()["detections"])
    assert (out[20, 10:40] != 255).any() and (img == 255).all()


def test_probs_round_trip_and_a_bad_probs_is_named(tmp_path):
    d = detection((1, 2, 3, 4), (2.5, 4.0), (0.1, 0.2), "OTHER", 0.41,
                  {"CAP": 0.41234567, "RES": 0.2})
    assert d["probs"] == {"CAP": 0.412346, "RES": 0.2} and d["label"] == "OTHER"
    p = write_jsonl(tmp_path / "d.jsonl", [_rec(detections=[d])])
    assert read_jsonl(p)[0]["detections"][0] == d
    bad = {**d, "probs": {"CAP": "high"}}
    (tmp_path / "b.jsonl").write_text(json.dumps(_rec(detections=[bad])) + "\n")
    with pytest.raises(ValueError, match="b.jsonl:1: detection 0 does not follow the contract"):
        read_jsonl(tmp_path / "b.jsonl")


def test_draw_shows_a_rejected_detection_as_a_thin_grey_box_without_text():
    img = np.full((80, 100, 3), 255, np.uint8)
    rej = detection((10, 20, 30, 40), (25.0, 40.0), (0.6, 1.0), "OTHER", 0.3)
    out = draw(img, [rej])
    b, g, r = (int(v) for v in out[20, 25])
    assert b == g == r < 200  # the top edge, grey
    assert (out[23:57, 13:37] == 255).all()  # inside: no label text, no marker


def test_angle_deg_follows_center_cm_in_range_and_rounded(tmp_path):
    d = detection((1, 2, 3, 4), (2.5, 4.0), (0.1, 0.2), "CAP", 0.5, {"CAP": 0.5},
                  angle_deg=30.12345)
    assert list(d) == ["label", "score", "bbox", "center_px", "center_cm", "angle_deg", "probs"]
    assert d["angle_deg"] == 30.123
    assert detection((1, 2, 3, 4), (0, 0), (0, 0), angle_deg=-30)["angle_deg"] == 150.0
    assert detection((1, 2, 3, 4), (0, 0), (0, 0), angle_deg=179.9999)["angle_deg"] == 0.0
    assert "angle_deg" not in detection((1, 2, 3, 4), (0, 0), (0, 0))
    p = write_jsonl(tmp_path / "d.jsonl", [_rec(detections=[d])])
    assert read_jsonl(p)[0]["detections"][0]["angle_deg"] == 30.123


def test_old_lines_without_angle_deg_stay_readable_and_a_string_angle_is_named(tmp_path):
    old = _rec()
    assert "angle_deg" not in old["detections"][0]
    p = tmp_path / "old.jsonl"
    p.write_text(json.dumps(old) + "\n")
    assert read_jsonl(p)[0]["detections"][0]["bbox"] == [10, 20, 30, 40]
    for bad in ("30", None, True):
        rec = _rec()
        rec["detections"][0]["angle_deg"] = bad
        p.write_text(json.dumps(old) + "\n" + json.dumps(rec) + "\n")
        with pytest.raises(ValueError) as e:
            read_jsonl(p)
        msg = str(e.value)
        assert msg == f"{p}:2: detection 0: 'angle_deg' must be a number (degrees in [0, 180)), " \
            f"got {bad!r}" and "\n" not in msg
