"""The job journal: which picks a stopped run left with an unknown outcome."""

from __future__ import annotations

import math

import pytest

from pickplace.arm import journal as jr
from pickplace.arm.runner import ArmFault
from tests.arm.conftest import Sim, detections, picks_for, runner_for


def test_a_pick_sent_and_never_done_is_of_unknown_outcome(tmp_path):
    """A real run on the simulated controller, stopped by a silent controller mid-pick: the
    journal names that pick, its plan and its last command; the picks done are not in it."""
    dets = detections(3)
    picks = picks_for(dets)
    sim = Sim(tmp_path, "grbl", dets, None, "--silent-after", "20")
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl")
    try:
        with pytest.raises(ArmFault, match="timeout"):
            r.connect()
            r.run_job("job", picks, image="scene.jpg")
    finally:
        link.close()
        r.journal.close()
        sim.stop()
    recs = jr.read(tmp_path / "j.jsonl")
    done = jr.done_picks(recs, "job")
    unknown = jr.unknown_picks(recs)
    assert len(unknown) == 1 and len(done) >= 1
    (job, pick), u = next(iter(unknown.items()))
    p = next(p for p in picks if p.id == pick)
    assert job == "job" and pick not in done and u["image"] == "scene.jpg"
    assert u["label"] == p.label and u["source_cm"] == list(p.source_cm)
    assert u["target"] == list(p.target) and u["state"] in ("sent", "acknowledged")
    sent = [x["line"] for x in recs if x.get("event") == "cmd" and x.get("pick") == pick
            and x["state"] == "sent"]
    assert u["last"] == sent[-1]


def test_unknown_picks_are_left_out_of_a_run_and_said(tmp_path):
    """run_job's `unknown`: those picks are not sent at all, the others are."""
    dets = detections(3)
    picks = picks_for(dets)
    said = []
    sim = Sim(tmp_path, "grbl", dets)
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl")
    r.say = said.append
    r.connect()
    done = r.run_job("job", picks, unknown={picks[1].id})
    link.close()
    r.journal.close()
    state = sim.stop()
    assert [p.id for p in done] == [picks[0].id, picks[2].id]
    assert f"arm: {picks[1].id} left out: its outcome is unknown (journal); not retried" in said
    recs = jr.read(tmp_path / "j.jsonl")
    assert not any(x.get("pick") == picks[1].id for x in recs)
    where = {o["where"] for o in state["objects"]
             if math.dist(o["xyz"][:2], picks[1].target[:2]) < 1e-6}
    assert where == {"table"}  # its part was never touched
    assert sorted(o["where"] for o in state["objects"]) == sorted(
        ["table", *(f"bin:{p.label}" for p in done)])


def _cmds(*steps) -> list[dict]:
    recs = [{"job": "j", "event": "pick", "pick": None, "state": "planned", "image": "a.jpg",
             "picks": [{"id": "p000", "label": "CAP", "bin": [1, 2, 3]}]},
            {"job": "j", "event": "pick", "pick": "p000", "state": "sent"}]
    return recs + [{"job": "j", "event": "cmd", "pick": "p000", "state": "sent", "line": "x",
                    **({} if s is None else {"step": s})} for s in steps]


@pytest.mark.parametrize("steps, holds", [
    ((), False),  # sent, but no command left: the jaws never moved
    (("rise", "approach", "open", "descend"), False),
    (("rise", "approach", "open", "descend", "grip"), True),
    (("grip", "lift", "carry", "lower"), True),
    (("grip", "lift", "carry", "lower", "release"), False),
    ((None, None), True),  # a journal that does not name its steps cannot tell: may hold
])
def test_the_jaws_may_hold_a_part_after_its_grip_and_before_its_release(steps, holds):
    u = jr.unknown_picks(_cmds(*steps))[("j", "p000")]
    assert u["may_hold"] is holds and u["bin"] == [1, 2, 3] and u["label"] == "CAP"
