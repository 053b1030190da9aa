"""The review queue's rules (pickplace.studio.review) on hand-made frames and proposals, and the
queue over the API: worst first, one decision each, written to the audit, never asked again."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from pickplace.data.audit import AuditBox, FrameAudit, read_audit
from pickplace.data.synth import SynthConfig, build, write
from pickplace.studio import review
from pickplace.studio.app import make_app
from pickplace.studio.dataset import ReviewRule, StudioData

CLASSES = ["CAP", "RES"]
RULE = ReviewRule(confidence=0.5, support=0.2, iou=0.3)


def _p(bbox, **probs):
    return {"bbox": list(bbox), "label": max(probs, key=probs.get), "score": max(probs.values()),
            "probs": probs}


def _items(frame, props):
    return review.items(frame, props, CLASSES, RULE.confidence, RULE.support, RULE.iou)


FRAME = FrameAudit(640, 480, (AuditBox("CAP", (100, 100, 40, 40), "label"),
                              AuditBox("CAP", (300, 100, 40, 40), "label"),
                              AuditBox("RES", (500, 300, 60, 20), "label")), ("CAP",))


def test_each_kind_of_disagreement_worst_first():
    props = [_p((104, 104, 30, 30), CAP=0.95, RES=0.02),   # supports box 0
             _p((302, 98, 36, 44), CAP=0.1, RES=0.9),      # box 1 is called RES: conflict
             _p((200, 200, 30, 30), CAP=0.8, RES=0.1),     # a CAP on no box: missing
             _p((400, 400, 30, 30), CAP=0.3, RES=0.1),     # not confident: nothing
             _p((20, 400, 30, 30), CAP=0.1, RES=0.99)]     # RES is not boxed in full: nothing
    got = _items(FRAME, props)
    assert [(it["kind"], it["label"], round(it["severity"], 2)) for it in got] == [
        ("unsupported", "RES", 1.0), ("conflict", "RES", 0.9), ("missing", "CAP", 0.8)]
    assert got[1]["box"] == 1 and got[1]["box_label"] == "CAP" and got[2]["proposal"] == 2


def test_blobs_with_no_class_only_question_boxes_with_no_blob():
    blobs = [{"bbox": [110, 110, 20, 20], "label": None, "score": None},
             {"bbox": [200, 200, 30, 30], "label": None, "score": None}]
    got = _items(FRAME, blobs)
    assert [(it["kind"], it["box"]) for it in got] == [("unsupported", 1), ("unsupported", 2)]


def test_two_proposals_on_one_unboxed_part_are_one_item():
    got = _items(FRAME, [_p((200, 200, 30, 30), CAP=0.7, RES=0.1),
                         _p((195, 195, 44, 40), CAP=0.9, RES=0.1)])
    assert [(it["kind"], it["score"]) for it in got if it["kind"] == "missing"] == [
        ("missing", 0.9)]


def test_a_proposal_the_model_calls_other_is_missing_as_other_not_as_its_best_class():
    other = {**_p((200, 200, 30, 30), CAP=0.45, RES=0.05), "label": "OTHER", "score": 0.6}
    low = {**_p((400, 400, 30, 30), CAP=0.45, RES=0.05), "label": "OTHER", "score": 0.4}
    got = [it for it in _items(FRAME, [other, low]) if it["kind"] == "missing"]
    assert [(it["label"], it["score"], it["proposal"]) for it in got] == [("OTHER", 0.6, 0)]
    none_full = FrameAudit(640, 480, FRAME.boxes, ())  # a frame that boxes no class in full
    assert not [it for it in _items(none_full, [other]) if it["kind"] == "missing"]


@pytest.mark.parametrize("decision, label, boxes, rejected", [
    ("add", None, [("CAP", False)] * 2 + [("RES", False), ("CAP", True)], 0),
    ("add", "RES", [("CAP", False)] * 2 + [("RES", False), ("RES", True)], 0),
    ("other", None, [("CAP", False)] * 2 + [("RES", False), ("OTHER", True)], 0),
    ("junk", None, [("CAP", False)] * 2 + [("RES", False)], 1),
])
def test_a_decision_on_a_missing_part(decision, label, boxes, rejected):
    props = [_p((200, 200, 30, 30), CAP=0.8, RES=0.1)]
    (it,) = [i for i in _items(FRAME, props) if i["kind"] == "missing"]
    new = review.decide(FRAME, it, decision, label)
    assert [(b.label, b.checked) for b in new.boxes] == boxes
    assert len(new.rejected) == rejected
    assert "missing" not in [i["kind"] for i in _items(new, props)]  # never asked again


def test_a_decision_on_a_box():
    props = [_p((302, 98, 36, 44), CAP=0.1, RES=0.9)]
    conflict = next(i for i in _items(FRAME, props) if i["kind"] == "conflict")
    kept = review.decide(FRAME, conflict, "add", "CAP")  # the box was right
    assert kept.boxes[1].label == "CAP" and kept.boxes[1].checked
    assert not any(i["kind"] == "conflict" for i in _items(kept, props))
    dropped = review.decide(FRAME, conflict, "junk")
    assert len(dropped.boxes) == 2 and dropped.rejected == ((300.0, 100.0, 40.0, 40.0),)
    assert review.decide(FRAME, conflict, "skip") is None
    with pytest.raises(ValueError, match="decision='maybe'"):
        review.decide(FRAME, conflict, "maybe")


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    cfg = SynthConfig(n_train=2, n_train_other=0, n_scenes=2, n_scene_objects=4,
                      touch_share=0.0, distractors_per_scene=0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("review") / "ds")


def test_the_queue_over_the_api(ds, tmp_path):
    """A proposals file says one scene has a capacitor nobody boxed: the queue has it first; the
    decision writes it to the audit as a checked CAP box and the queue is one shorter."""
    names = sorted(p.name for p in (ds / "images" / "scenes").iterdir())
    audit = tmp_path / "a.json"
    fixed = {names[0]: [_p((5, 5, 30, 30), CAP=0.97, RES=0.01)]}
    c = TestClient(make_app(StudioData(ds, audit, "all", None, RULE, fixed)))
    q = c.get("/api/review").json()
    assert q["frames"] == len(names) + 2 and q["proposed"] == 1  # the file knows one frame
    sev = [it["severity"] for it in q["items"]]
    assert sev == sorted(sev, reverse=True)  # worst first: its real boxes, with no proposal, lead
    assert {it["kind"] for it in q["items"]} == {"unsupported", "missing"}
    (top,) = [it for it in q["items"] if it["kind"] == "missing"]
    assert (top["label"], top["frame"], top["score"]) == ("CAP", f"scenes/{names[0]}", 0.97)
    left = q["left"]
    r = c.post("/api/review", json={"id": top["id"], "decision": "add", "who": "t"})
    assert r.status_code == 200, r.text
    a = read_audit(audit)[f"scenes/{names[0]}"]
    assert a.boxes[-1] == AuditBox("CAP", (5.0, 5.0, 30.0, 30.0), "proposal", 0.97, True)
    assert a.who == "t" and c.get("/api/review").json()["left"] == left - 1
    again = c.post("/api/review", json={"id": top["id"], "decision": "add"})
    assert again.status_code == 404 and "not an open item" in again.json()["error"]
    for bad, says in [({"id": top["id"], "decision": "add", "label": "LED"}, "LED"),
                      ({"decision": "add"}, "id"), ({"id": "x", "colour": 1}, "colour")]:
        r = c.post("/api/review", json=bad)
        assert r.status_code == 400 and says in r.json()["error"], r.text
    listed = {f["name"]: f for f in c.get("/api/frames").json()["frames"]}
    assert listed[names[0]]["reviewed"] and listed[names[0]]["open"] == len(
        c.get(f"/api/frames/scenes/{names[0]}").json()["items"])


def test_the_array_rule_is_the_pairwise_rule():
    import random

    r = random.Random(0)
    a = [[r.uniform(0, 100), r.uniform(0, 100), r.uniform(1, 40), r.uniform(1, 40)]
         for _ in range(40)]
    b = [[r.uniform(0, 100), r.uniform(0, 100), r.uniform(1, 40), r.uniform(1, 40)]
         for _ in range(30)]
    m = review.same_parts(a, b, 0.3)
    assert m.shape == (40, 30) and 0 < m.sum() < m.size
    assert all(m[i, j] == review.same_part(a[i], b[j], 0.3) for i in range(40) for j in range(30))
    assert review.same_parts([], b, 0.3).shape == (0, 30)
