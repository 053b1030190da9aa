"""Table 2 scoring on hand-made frames: every count checked against values worked out by hand."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pickplace.detections import detection
from pickplace.evaluation.load import evaluate_split, resolve_partial
from pickplace.evaluation.score import Evaluation, Frame, score_frame, summarize

CLASSES = ["CAP", "RES"]


def det(cx, cy, label, cm=(0.0, 0.0)):
    """A 4x4 px detection centred on (cx, cy)."""
    return detection([cx - 2, cy - 2, 4, 4], [cx, cy], cm, label, 0.9)


def frame(boxes, labels, dets, labelled=("CAP", "RES"), centers_cm=None, image="x.jpg"):
    return Frame(
        image=image,
        boxes=np.array(boxes, float).reshape(-1, 4),
        labels=tuple(labels),
        labelled=tuple(labelled),
        detections=dets,
        centers_cm=None if centers_cm is None else np.array(centers_cm, float),
    )


def metrics(*frames):
    return summarize(Evaluation([score_frame(f, CLASSES) for f in frames], CLASSES, "none"))


CAP_BOX, RES_BOX = [0, 0, 10, 10], [20, 0, 10, 10]


def test_a_missed_object_lowers_fe_accuracy_not_overall():
    s = score_frame(frame([CAP_BOX, RES_BOX], ["CAP", "RES"], [det(5, 5, "CAP")]), CLASSES)
    assert (s.capacitors, s.non_capacitors, s.found, s.tp, s.tn) == (1, 1, 1, 1, 0)
    assert (s.fe_accuracy, s.overall_accuracy, s.false_detections) == (0.5, 1.0, 0)
    m = metrics(frame([CAP_BOX, RES_BOX], ["CAP", "RES"], [det(5, 5, "CAP")]))
    assert m["whole_system_accuracy"] == 0.5 and m["classifier_accuracy"] == 1.0
    assert m["per_class"]["CAP"]["precision"] == 1.0 and m["per_class"]["CAP"]["recall"] == 1.0
    assert math.isnan(m["per_class"]["RES"]["precision"]) and m["per_class"]["RES"]["recall"] == 0


def test_a_false_detection_counts_against_precision_only():
    f = frame([CAP_BOX], ["CAP"], [det(5, 5, "CAP"), det(100, 100, "CAP")])
    s = score_frame(f, CLASSES)
    assert (s.found, s.tp, s.detections, s.false_detections) == (1, 1, 2, 1)
    assert s.fe_accuracy == 1.0 and s.overall_accuracy == 1.0
    m = metrics(f)
    assert m["per_class"]["CAP"]["precision"] == 0.5 and m["per_class"]["CAP"]["recall"] == 1.0
    assert (m["detections"], m["false_detections"]) == (2, 1)


def test_a_wrong_class_is_found_but_neither_tp_nor_tn():
    f = frame([CAP_BOX, RES_BOX], ["CAP", "RES"], [det(5, 5, "RES"), det(25, 5, "RES")])
    s = score_frame(f, CLASSES)
    assert (s.found, s.tp, s.tn, s.false_detections) == (2, 0, 1, 0)
    assert s.fe_accuracy == 1.0 and s.overall_accuracy == 0.5
    m = metrics(f)
    assert m["whole_system_accuracy"] == 0.5
    assert m["per_class"]["CAP"]["recall"] == 0.0 and math.isnan(m["per_class"]["CAP"]["precision"])
    assert m["per_class"]["RES"]["precision"] == 0.5 and m["per_class"]["RES"]["recall"] == 1.0


def test_a_merged_detection_finds_neither_object():
    # One blob over two parts 4 px apart: its centre falls in the gap, inside neither body box.
    f = frame([[0, 0, 10, 10], [14, 0, 10, 10]], ["CAP", "CAP"], [det(12, 5, "CAP")])
    s = score_frame(f, CLASSES)
    assert (s.found, s.tp, s.false_detections) == (0, 0, 1)
    assert s.fe_accuracy == 0.0 and math.isnan(s.overall_accuracy)
    m = metrics(f)
    assert m["per_class"]["CAP"]["precision"] == 0.0 and m["per_class"]["CAP"]["recall"] == 0.0
    assert m["scenes"][0]["overall_accuracy"] != m["scenes"][0]["overall_accuracy"]  # NaN


def test_two_centres_in_one_box_find_it_not():
    f = frame([CAP_BOX], ["CAP"], [det(3, 5, "CAP"), det(7, 5, "CAP")])
    s = score_frame(f, CLASSES)
    assert (s.found, s.false_detections) == (0, 2)


def test_overlapping_boxes_of_touching_parts_are_found_by_the_nearest_rule_only():
    # Two tilted parts side by side, each centre inside both axis-aligned boxes, plus a part
    # found by both rules and one with two centres (found by neither).
    boxes = [[0, 0, 40, 40], [20, 10, 40, 40], [100, 0, 10, 10], [200, 0, 10, 10]]
    dets = [det(20, 20, "CAP"), det(40, 30, "CAP"), det(105, 5, "CAP"), det(202, 5, "CAP"),
            det(208, 5, "CAP")]
    f = frame(boxes, ["CAP"] * 4, dets)
    s = score_frame(f, CLASSES)
    assert (s.found, s.found_nearest) == (1, 3)
    m = metrics(f, f)
    assert (m["found"], m["found_nearest"], m["objects"]) == (2, 6, 8)
    assert (m["fe_accuracy"], m["fe_accuracy_nearest"]) == (0.25, 0.75)
    assert m["scenes"][0]["found_nearest"] == 3


def test_a_partially_labelled_frame_scores_only_its_class():
    # 3_a labels CAP only: a RES detection on an unboxed resistor must not hurt RES precision;
    # a CAP detection on nothing is a CAP false positive. 1_b labels RES only.
    cap_frame = frame(
        [CAP_BOX],
        ["CAP"],
        [det(5, 5, "CAP"), det(50, 50, "RES"), det(100, 100, "CAP")],
        labelled=("CAP",),
        image="3_a.jpg",
    )
    res_frame = frame([RES_BOX], ["RES"], [det(25, 5, "RES")], labelled=("RES",), image="1_b.jpg")
    m = summarize(
        Evaluation([score_frame(f, CLASSES) for f in (cap_frame, res_frame)], CLASSES, "prefix")
    )
    cap, res = m["per_class"]["CAP"], m["per_class"]["RES"]
    assert (cap["precision"], cap["recall"], cap["detections"], cap["frames"]) == (0.5, 1.0, 2, 1)
    assert (res["precision"], res["recall"], res["detections"], res["frames"]) == (1.0, 1.0, 1, 1)
    assert (m["objects"], m["found"], m["tp"], m["tn"]) == (2, 2, 1, 1)
    assert m["whole_system_accuracy"] == 1.0
    # Counted as nobody's one hit all the same: the note in table2.md says so.
    assert m["false_detections"] == 2
    # The same frames scored as fully labelled: the RES detection becomes a RES false positive.
    full = metrics(
        frame(cap_frame.boxes, cap_frame.labels, cap_frame.detections),
        frame([RES_BOX], ["RES"], [det(25, 5, "RES")]),
    )
    assert full["per_class"]["RES"]["precision"] == 0.5


def test_centre_error_in_cm_comes_from_meta():
    f = frame(
        [CAP_BOX, RES_BOX],
        ["CAP", "RES"],
        [det(5, 5, "CAP", cm=(1.3, 2.4)), det(26, 5, "RES", cm=(3.0, 2.0))],
        centers_cm=[[1.0, 2.0], [3.0, 2.0]],
    )
    s = score_frame(f, CLASSES)
    assert np.allclose(s.errors_cm, [0.5, 0.0])
    assert np.allclose(s.errors_px, [0.0, 1.0])  # px: against the box centre
    m = metrics(f)
    assert m["center_error_cm_median"] == pytest.approx(0.25)
    assert metrics(frame([CAP_BOX], ["CAP"], [det(5, 5, "CAP")]))["center_error_cm_median"] is None


def test_a_frame_without_predictions_is_all_missed():
    s = score_frame(frame([CAP_BOX, RES_BOX], ["CAP", "RES"], None), CLASSES)
    assert (s.predicted, s.found, s.detections, s.fe_accuracy) == (False, 0, 0, 0.0)


def test_totals_pool_objects_over_scenes():
    a = frame([CAP_BOX, RES_BOX], ["CAP", "RES"], [det(5, 5, "CAP"), det(25, 5, "CAP")])
    b = frame([CAP_BOX, RES_BOX], ["CAP", "RES"], [det(5, 5, "CAP")])
    m = metrics(a, b)
    assert (m["objects"], m["found"], m["tp"], m["tn"], m["capacitors"]) == (4, 3, 2, 0, 2)
    assert m["fe_accuracy"] == 0.75 and m["whole_system_accuracy"] == 0.5
    assert m["classifier_accuracy"] == pytest.approx(2 / 3)
    assert m["fe_accuracy_scene_mean"] == 0.75
    assert [r["scene"] for r in m["scenes"]] == [1, 2]


def test_partial_mode_auto_prefix_and_none():
    mapping = {"3_": ["CAP"], "1_": ["RES"]}
    assert resolve_partial(["3_a.jpg", "1_b.jpg"], CLASSES, "auto", mapping) == (
        "prefix",
        {"3_a.jpg": ("CAP",), "1_b.jpg": ("RES",)},
    )
    mode, lab = resolve_partial(["3_a.jpg", "scene.jpg"], CLASSES, "auto", mapping)
    assert mode == "none" and lab["3_a.jpg"] == ("CAP", "RES")
    # Explicit prefix: an unprefixed frame is fully labelled; the longest prefix wins.
    _, lab = resolve_partial(["scene.jpg", "3_1x.jpg"], CLASSES, "prefix", {**mapping, "3_1": []})
    assert lab == {"scene.jpg": ("CAP", "RES"), "3_1x.jpg": ()}
    with pytest.raises(ValueError, match="partial='maybe'"):
        resolve_partial([], CLASSES, "maybe", mapping)


def _dataset(root: Path, labels: dict[str, str], meta: dict | None = None) -> Path:
    """A YOLO root of placeholder images: evaluation reads labels and sizes, never the pixels."""
    (root / "images" / "s").mkdir(parents=True)
    (root / "labels" / "s").mkdir(parents=True)
    (root / "data.yaml").write_text("s: images/s\nnames: [CAP, RES, OTHER]\n")
    for stem, text in labels.items():
        (root / "images" / "s" / f"{stem}.jpg").write_bytes(b"")
        if text is not None:
            (root / "labels" / "s" / f"{stem}.txt").write_text(text)
    if meta is not None:
        (root / "meta").mkdir()
        (root / "meta" / "s.json").write_text(json.dumps(meta))
    return root


def rec(image, dets, w=100, h=100):
    return {"image": image, "width": w, "height": h, "detections": dets}


def test_split_matching_by_name_and_stem_missing_and_unknown(tmp_path):
    # 100x100 px frames; a CAP box centred (15, 15) 10x10 px, a RES box at (55, 55), an OTHER.
    root = _dataset(
        tmp_path,
        {
            "a": "0 0.15 0.15 0.1 0.1\n1 0.55 0.55 0.1 0.1\n2 0.8 0.8 0.1 0.1\n",
            "b": "0 0.15 0.15 0.1 0.1\n",
            "c": None,  # no label file: a background image
        },
    )
    records = [
        rec("/elsewhere/a.png", [det(15, 15, "CAP"), det(80, 80, "CAP")]),  # matched by stem
        rec("zzz.jpg", [det(1, 1, "CAP")]),
        rec("c.jpg", [det(5, 5, "RES")]),
    ]
    ev = evaluate_split(records, root, "s", CLASSES, "auto", {"3_": ["CAP"]})
    assert ev.partial == "none" and ev.missing == ["b.jpg"] and ev.unknown == ["zzz.jpg"]
    m = summarize(ev)
    a, b, c = m["scenes"]
    # The detection on the OTHER distractor is nobody's hit: a false detection.
    assert (a["objects"], a["found"], a["tp"], a["false_detections"]) == (2, 1, 1, 1)
    assert (b["objects"], b["found"], b["predicted"]) == (1, 0, False)
    assert (c["objects"], c["false_detections"]) == (0, 1)
    assert m["fe_accuracy"] == pytest.approx(1 / 3) and m["center_error_cm_median"] is None
    assert any("b.jpg" in w for w in ev.warnings) and any("zzz.jpg" in w for w in ev.warnings)


def test_split_with_meta_gives_cm_errors_and_partial_prefix(tmp_path):
    labels = {"3_a": "0 0.15 0.15 0.1 0.1\n1 0.55 0.55 0.1 0.1\n", "1_b": "1 0.55 0.55 0.1 0.1\n"}
    objs = [{"center_cm": [1.0, 1.0]}, {"center_cm": [5.0, 5.0]}]
    meta = {
        "images": [
            {"file": "3_a.jpg", "objects": objs},
            {"file": "1_b.jpg", "objects": [{"center_cm": [5.0, 5.0]}]},
        ]
    }
    root = _dataset(tmp_path, labels, meta)
    records = [
        rec("3_a.jpg", [det(15, 15, "CAP", cm=(1.0, 1.6)), det(55, 55, "RES", cm=(5, 5))]),
        rec("1_b.jpg", [det(55, 55, "RES", cm=(5.0, 5.2))]),
    ]
    ev = evaluate_split(records, root, "s", CLASSES, "auto", {"3_": ["CAP"], "1_": ["RES"]})
    m = summarize(ev)
    # 3_a's RES box lies outside what the frame labels: dropped, its RES detection ignored.
    assert ev.partial == "prefix" and (m["objects"], m["found"]) == (2, 2)
    assert m["per_class"]["RES"] == {
        "precision": 1.0,
        "recall": 1.0,
        "objects": 1,
        "detections": 1,
        "correct": 1,
        "frames": 1,
        "false_picks": {},
        "misses": {},
    }
    assert [s["center_error_cm_median"] for s in m["scenes"]] == pytest.approx([0.2, 0.6])
    assert m["center_error_cm_median"] == pytest.approx(0.4)


def test_bad_labels_and_classes_are_named(tmp_path):
    root = _dataset(tmp_path, {"a": "0 0.5 0.5 0.1\n", "b": "7 0.5 0.5 0.1 0.1\n"})
    with pytest.raises(ValueError, match=r"a\.txt:1: expected 'class cx cy w h'"):
        evaluate_split([rec("a.jpg", [])], root, "s", CLASSES)
    (root / "labels" / "s" / "a.txt").write_text("")
    with pytest.raises(ValueError, match=r"b\.txt: class id 7"):
        evaluate_split([rec("a.jpg", [])], root, "s", CLASSES)
    with pytest.raises(ValueError, match=r"classes=\['CAP', 'DIODE'\]"):
        evaluate_split([], root, "s", ["CAP", "DIODE"])


def test_false_picks_say_what_they_lie_on(tmp_path):
    # a 3_* frame boxes every CAP: two CAP boxes, a RES box (unscored there); an audit would add
    # OTHER the same way (unscored_labels)
    labels = {"3_a": "0 0.15 0.15 0.1 0.1\n0 0.55 0.55 0.1 0.1\n1 0.85 0.15 0.1 0.1\n"}
    root = _dataset(tmp_path, labels)
    records = [rec("3_a.jpg", [
        det(15, 15, "CAP"),                       # hits the first CAP box
        det(54, 54, "CAP"), det(56, 56, "CAP"),   # two centres in the second: neither finds it
        det(85, 15, "CAP"),                       # on the resistor
        det(85, 85, "CAP"),                       # on nothing
        det(15, 85, "RES"),                       # RES is not scored on a 3_* frame
    ])]
    m = summarize(evaluate_split(records, root, "s", CLASSES, "prefix", {"3_": ["CAP"]}))
    cap = m["per_class"]["CAP"]
    assert (cap["detections"], cap["precision"]) == (5, pytest.approx(1 / 5))
    assert cap["false_picks"] == {"RES": 1, "no box": 1, "shared": 2}
    assert sum(cap["false_picks"].values()) == cap["detections"] - 1
    assert m["per_class"]["RES"]["false_picks"] == {}  # RES is not scored on this frame
    assert cap["misses"] == {"2 centres": 1}  # the second CAP box, its two centres
    assert m["per_class"]["RES"]["misses"] == {}


def test_misses_say_why(tmp_path):
    # one CAP box no centre reached, one with three (duplicate peaks), one RES box with none
    labels = {"a": "0 0.15 0.15 0.1 0.1\n0 0.55 0.55 0.1 0.1\n1 0.85 0.15 0.1 0.1\n"}
    root = _dataset(tmp_path, labels)
    records = [rec("a.jpg", [det(54, 54, "CAP"), det(55, 55, "CAP"), det(56, 56, "CAP")])]
    m = summarize(evaluate_split(records, root, "s", CLASSES))
    assert m["found"] == 0
    assert m["per_class"]["CAP"]["misses"] == {"no centre": 1, "3 centres": 1}
    assert m["per_class"]["RES"]["misses"] == {"no centre": 1}
