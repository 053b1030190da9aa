"""Precision-recall curves and sorting counts on hand-made YOLO folders, counts worked by hand."""

import json

import numpy as np
import pytest

from pickplace.detections import OTHER, detection
from pickplace.evaluation.load import evaluate_split, resolve_partial
from pickplace.evaluation.pr import ClassScores, called_score, pr_class, thin
from pickplace.evaluation.render import jsonable, write_outputs
from pickplace.evaluation.score import Frame, score_frame, summarize
from tests.evaluation.test_table2 import _dataset, rec

CLASSES = ["CAP", "RES"]
MAPPING = {"3_": ["CAP"], "1_": ["RES"]}


def pdet(cx, cy, label, probs=None, score=None):
    """A 4x4 px detection centred on (cx, cy); its score is its largest output, as predict says."""
    if score is None and probs:
        score = max(probs.values())
    return detection([cx - 2, cy - 2, 4, 4], [cx, cy], [0.0, 0.0], label, score, probs)


# 100x100 px frames, 10x10 px boxes. 3_a labels CAP only: three capacitors, and a resistor whose
# box the loader drops (the frame does not label RES). 1_b labels RES only: one resistor.
LABELS = {
    "3_a": "0 0.15 0.15 0.1 0.1\n0 0.55 0.15 0.1 0.1\n0 0.15 0.55 0.1 0.1\n1 0.55 0.55 0.1 0.1\n",
    "1_b": "1 0.55 0.55 0.1 0.1\n",
}
# The classifier calls the largest output when it is >= 0.5, else says OTHER.
RECORDS = [
    rec("3_a.jpg", [
        pdet(15, 15, "CAP", {"CAP": 0.95, "RES": 0.10}),  # CAP 1: right
        pdet(55, 15, "CAP", {"CAP": 0.60, "RES": 0.20}),  # CAP 2: right
        pdet(85, 85, "CAP", {"CAP": 0.70, "RES": 0.05}),  # junk on a CAP frame: a wrong bin
        pdet(55, 55, "RES", {"CAP": 0.30, "RES": 0.80}),  # the unboxed resistor: unchecked
        pdet(5, 90, OTHER, {"CAP": 0.40, "RES": 0.10}),  # junk left on the table
        pdet(90, 50, OTHER, score=0.45),  # junk left, no probs: never called anything
        pdet(90, 10, "RES", {"CAP": 0.10, "RES": 0.90}),  # RES on junk, frame labels CAP only
        pdet(15, 55, OTHER, {"CAP": 0.45, "RES": 0.20}),  # CAP 3 left on the table: left_parts
    ]),
    rec("1_b.jpg", [
        pdet(55, 55, "CAP", {"CAP": 0.80, "RES": 0.30}),  # a resistor in the CAP bin: wrong
        pdet(20, 80, None),  # no classifier ran: unclassified
    ]),
]


@pytest.fixture
def metrics(tmp_path):
    root = _dataset(tmp_path / "ds", LABELS)
    ev = evaluate_split(RECORDS, root, "s", CLASSES, "auto", MAPPING)
    assert ev.partial == "prefix"
    return summarize(ev, pr_thresholds=[0.5, 0.9])


def test_pr_curve_calls_a_class_at_its_largest_output_above_the_threshold(metrics):
    cap = metrics["pr"]["CAP"]
    # CAP can be called for 5 detections of 3_a: 0.95 and 0.60 and 0.45 hit a capacitor, 0.70 and
    # 0.40 hit nothing; the RES ones and the OTHER without probs never are. 1_b does not count.
    assert (cap["frames"], cap["objects"], cap["scored_detections"]) == (1, 3, 5)
    assert cap["curve"] == {
        "thresholds": [0.4, 0.45, 0.6, 0.7, 0.95],
        "precision": [0.6, 0.75, round(2 / 3, 6), 0.5, 1.0],
        "recall": [1.0, 1.0, round(2 / 3, 6), round(1 / 3, 6), round(1 / 3, 6)],
        "called": [5, 4, 3, 2, 1],
    }
    assert cap["table"] == [
        {"threshold": 0.5, "precision": round(2 / 3, 6), "recall": round(2 / 3, 6), "called": 3},
        {"threshold": 0.9, "precision": 1.0, "recall": round(1 / 3, 6), "called": 1},
    ]
    # The file's labels are the classifier at 0.5: the operating point is that row.
    op = cap["operating_point"]
    assert op["called"] == 3 and op["precision"] == op["recall"] == pytest.approx(2 / 3)
    assert metrics["per_class"]["CAP"]["precision"] == op["precision"]
    # RES on 1_b: its one resistor's detection has CAP as largest output, so it is never RES.
    res = metrics["pr"]["RES"]
    assert (res["objects"], res["scored_detections"], res["curve"]["thresholds"]) == (1, 0, [])
    assert [r["recall"] for r in res["table"]] == [0.0, 0.0]
    assert all(np.isnan(r["precision"]) for r in res["table"])


def test_sorting_counts_every_detection_once(metrics):
    assert metrics["sorting"] == {
        "detections": 10,
        "picks": 6,
        "sorted_right": 2,  # CAP 1 and 2
        "sorted_wrong": 2,  # CAP on junk of a CAP frame, CAP on a resistor
        "unchecked": 2,  # the RES picks of 3_a: an unboxed resistor and junk look alike there
        "left": 3,
        "left_parts": 1,  # CAP 3
        "left_junk": 2,
        "unclassified": 1,
        "objects": 4,
        "objects_left": 2,  # CAP 3 (left) and the resistor (wrong bin)
    }
    by = {s["image"]: s["sorting"] for s in metrics["scenes"]}
    a, b = by["3_a.jpg"], by["1_b.jpg"]
    assert (a["sorted_wrong"], a["unchecked"], a["left_parts"]) == (1, 2, 1)
    assert (b["sorted_wrong"], b["unclassified"], b["objects_left"]) == (1, 1, 1)


def test_other_is_found_but_never_a_class(metrics):
    # CAP 3 is found (FE), but its OTHER neither counts as a CAP detection nor as right.
    assert (metrics["found"], metrics["tp"], metrics["tn"]) == (4, 2, 0)
    assert metrics["classifier_accuracy"] == 0.5 and metrics["whole_system_accuracy"] == 0.5
    cap = metrics["per_class"]["CAP"]
    assert (cap["detections"], cap["correct"], cap["objects"]) == (3, 2, 3)
    assert metrics["false_detections"] == 6  # the extractor's: 5 on 3_a, 1 on 1_b


def test_called_score_without_probs_follows_the_label():
    assert called_score(pdet(0, 0, "CAP", score=0.7), "CAP") == 0.7
    assert called_score(pdet(0, 0, "CAP", score=0.7), "RES") is None
    assert called_score(pdet(0, 0, OTHER, score=0.4), "CAP") is None  # argmax unknown
    assert called_score(pdet(0, 0, "CAP"), "CAP") == 1.0  # labelled without a score: always
    assert called_score(pdet(0, 0, OTHER, {"CAP": 0.4, "RES": 0.1}), "CAP") == 0.4
    assert called_score(pdet(0, 0, "RES", {"CAP": 0.4, "RES": 0.6}), "CAP") is None


def test_a_long_curve_is_thinned_keeping_both_ends():
    idx = thin(1000)
    assert len(idx) == 200 and idx[0] == 0 and idx[-1] == 999
    assert list(thin(5)) == [0, 1, 2, 3, 4]
    dets = [pdet(500 + k, 500, "CAP", score=k / 1000) for k in range(1, 1000)]
    f = Frame("x.jpg", np.array([[0, 0, 10, 10]], float), ("CAP",), ("CAP",), dets)
    s = score_frame(f, CLASSES)
    assert isinstance(s.pr["CAP"], ClassScores)
    v = pr_class([s.pr["CAP"]], {"frames": 1, "precision": 0.0, "recall": 0.0,
                                 "detections": 999}, [0.5])
    assert v["distinct_scores"] == 999 and len(v["curve"]["thresholds"]) == 200
    assert v["curve"]["thresholds"][0] == 0.001 and v["curve"]["thresholds"][-1] == 0.999
    assert v["table"] == [{"threshold": 0.5, "precision": 0.0, "recall": 0.0, "called": 500}]


def test_glob_and_prefix_keys_label_the_same_frames(tmp_path):
    names = ["3_a.jpg", "1_b.jpg", "3_1x.jpg", "scene.jpg"]
    prefix = {**MAPPING, "3_1": []}
    glob = {"3_*": ["CAP"], "1_*": ["RES"], "3_1*": []}
    for mode in ("auto", "prefix", "none"):
        assert resolve_partial(names, CLASSES, mode, glob) == resolve_partial(
            names, CLASSES, mode, prefix
        )
    mode, lab = resolve_partial(names, CLASSES, "prefix", glob)
    assert lab == {"3_a.jpg": ("CAP",), "1_b.jpg": ("RES",), "3_1x.jpg": (),
                   "scene.jpg": ("CAP", "RES")}  # no key names it: fully labelled
    assert resolve_partial(names[:2], CLASSES, "auto", glob)[0] == "prefix"
    root = _dataset(tmp_path / "ds", LABELS)
    by = {k: summarize(evaluate_split(RECORDS, root, "s", CLASSES, "auto", m))
          for k, m in (("glob", {"3_*": ["CAP"], "1_*": ["RES"]}), ("prefix", MAPPING))}
    assert jsonable(by["glob"]) == jsonable(by["prefix"])  # NaN -> None: NaN != NaN


def test_outputs_include_the_pr_figure_and_tables(metrics, tmp_path):
    paths = write_outputs(tmp_path / "out", metrics)
    assert paths["pr"].name == "pr.png" and paths["pr"].read_bytes()[:4] == b"\x89PNG"
    md = (tmp_path / "out" / "table2.md").read_text()
    assert "| CAP | 0.50 | 3 | 0.667 | 0.667 |" in md
    assert "| CAP | as labelled | 3 | 0.667 | 0.667 |" in md
    assert "| RES | 0.90 | 0 | – | 0.000 |" in md
    wrong = "sorted wrong (another class's part, or junk on a frame that labels its class)"
    assert f"| {wrong} | 2 |" in md
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["pr"]["RES"]["table"][0]["precision"] is None  # NaN -> null: strict JSON
    assert m["sorting"]["left_parts"] == 1
