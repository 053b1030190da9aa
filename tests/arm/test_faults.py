"""Fault injection on the simulated controller process: stop at once, journal matches, resume.

Under every fault: no command after the faulty one except the abort, the journal's commands are
exactly what the controller recorded, and a resumed job finishes with no pick done twice.
"""

from __future__ import annotations

import json

import pytest

from pickplace.arm import journal as jr
from pickplace.arm.planner import jaws_pick
from pickplace.arm.runner import ArmFault
from tests.arm.conftest import BINS, HEIGHTS, Sim, detections, picks_for, runner_for

FAULTS = ["fail", "alarm", "garbage", "silent", "disconnect"]


def sent_lines(records):
    return [r["line"] for r in records if r.get("event") == "cmd" and r["state"] == "sent"
            and not r["line"].startswith("<")]  # real-time bytes (grbl's reset) are no lines


def controller_lines(state):
    return [c["line"] for c in state["commands"] if "n" in c]


# Three parts, the fault in the second pick as it lowers the part it holds into its bin: grbl's
# 27th command (3 of set-up, then 14 a pick), acl's 68th (its picks take 35), or the alarm after
# the command before it, the carry. So the jaws may hold the part in flight (the resume empties
# them over its bin first), one pick is done before the fault and one after. (acl's 41st, used
# until now, fell in the second pick's rise, before its jaws closed; four parts, the fault in
# grbl's third pick, gave the same cases for a quarter more physics.)
PARTS, FAULT_AFTER = 3, {"grbl": 26, "acl": 67}
# The sim's max feed (mm/min; the slow moves near parts and bins at half), twice the deployed
# configs' speed_cap: the physics world steps through a third fewer seconds, and a grasp must hold
# at the higher speed. The configured speeds are sorted in tests/test_deploy.py's physics test.
FEED = 6000.0


def run_until_fault(tmp_path, protocol, fault, n, world="point"):
    dets = detections(PARTS)
    picks = picks_for(dets, FEED)
    sim = Sim(tmp_path, protocol, dets, None, f"--{fault}-after", str(n), "--world", world,
              *(["--echo"] if protocol == "acl" else []))
    r, link = runner_for(sim, protocol, tmp_path / "j.jsonl")
    with pytest.raises(ArmFault) as e:
        r.connect()
        r.run_job("job", picks)
    link.close()
    r.journal.close()
    return picks, sim, sim.stop(), str(e.value)


@pytest.mark.parametrize("world", ["point", "physics"])
@pytest.mark.parametrize("protocol", ["grbl", "acl"])
@pytest.mark.parametrize("fault", FAULTS)
def test_fault_stops_and_resume_finishes(tmp_path, protocol, fault, world):
    """In both worlds: the point one, and pybullet's (where the grasps are real contacts)."""
    picks, sim, state, reason = run_until_fault(tmp_path, protocol, fault, FAULT_AFTER[protocol],
                                                  world)
    assert "\n" not in reason
    recs = jr.read(tmp_path / "j.jsonl")
    sent, got = sent_lines(recs), controller_lines(state)
    if protocol == "acl" and fault != "disconnect":
        assert got[-1] == "A"  # ACL's abort is a line of its own
        got = got[:-1]
    # the journal holds every command that left; the controller got them all, in order,
    # except the very last on a disconnect (it never arrived)
    if fault == "disconnect":
        assert got == sent[: len(got)] and len(sent) - len(got) == 1
    else:
        assert got == sent
    # nothing after the faulty command but the abort
    lines = [c for c in state["commands"] if "n" in c]
    assert [c["line"] for c in lines[len(got):]] in ([], ["A"])
    tail = state["commands"][state["commands"].index(lines[-1]) + 1 :]
    assert all("rt" in c for c in tail)  # grbl's abort: feed hold and reset bytes
    assert any(r.get("event") == "fault" for r in recs)
    done_before = jr.done_picks(recs, "job")
    assert 0 < len(done_before) < len(picks)

    # resume as the cell does: the world persists (the last state), the controller restarts
    # without faults; the pick in flight has an unknown outcome, so it is not retried: the jaws
    # it may have closed are emptied over its bin first, then the rest of the job runs
    unknown = jr.unknown_picks(recs)
    assert [p for _, p in unknown] == [next(p.id for p in picks if p.id not in done_before)]
    u = next(iter(unknown.values()))
    sim2 = Sim(tmp_path, protocol, None, sim.state, "--world", world)
    r2, link2 = runner_for(sim2, protocol, tmp_path / "j.jsonl")
    r2.connect()
    assert u["may_hold"]  # the fault came after its jaws closed: they are emptied first
    assert r2.run_job("job#jaws", [jaws_pick(u, HEIGHTS, FEED, FEED, 0.5)])
    done = r2.run_job("job", picks, done_before, unknown={u["pick"]})
    link2.close()
    r2.journal.close()
    final = sim2.stop()
    assert {p.id for p in done}.isdisjoint(done_before)
    recs = jr.read(tmp_path / "j.jsonl")
    dones = [r["pick"] for r in recs if r.get("state") == "done" and r["job"] == "job"]
    assert sorted(dones) == sorted({p.id for p in picks} - {u["pick"]}), "a pick done twice"
    # every part in its own bin, but the unknown pick's, which may also lie where it was
    # (the fault came before its grip took hold); none in a wrong bin
    left = {f"o{k}" for k, d in enumerate(detections(PARTS)) if d["center_cm"] == u["source_cm"]}
    assert len(left) == 1
    for o in final["objects"]:
        assert o["where"] == f"bin:{o['label']}" or (
            o["where"] == "table" and o["id"] in left), final["counts"]


def test_sim_rejects_moves_outside_its_limits(tmp_path):
    """The controller's own limits hold too (defence in depth): an alarm, no motion."""
    from pickplace.arm.protocols import make_protocol
    from pickplace.arm.protocols.base import Step

    sim = Sim(tmp_path, "grbl", [])
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl")
    r.connect()
    with pytest.raises(ArmFault, match="ALARM:2"):
        r.transact(Step("G1 X999 F1000", ("ok",), "move", 0.5))
    link.close()
    state = sim.stop()
    assert state["alarm"].startswith("soft limit") and state["position"] == [0.0, 150.0, 150.0]
    assert make_protocol("grbl").abort() == [b"!", b"\x18"]


def test_sim_state_json(tmp_path):
    sim = Sim(tmp_path, "grbl", detections(2))
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl")
    r.connect()
    r.run_job("job", picks_for(detections(2)))
    link.close()
    state = sim.stop()
    assert state["homed"] and state["counts"] == {"bin:CAP": 1, "bin:RES": 1}
    assert json.dumps(state) and set(BINS) == set(state["bins"])


@pytest.mark.parametrize("protocol", ["grbl", "acl"])
def test_an_abort_between_two_moves_still_sends_the_stop(tmp_path, protocol):
    """The console's gate raising the operator's abort (an Abort pressed while no reply is
    awaited) goes out as the protocol's stop before the job ends and its port closes."""
    dets = detections(2)
    sim = Sim(tmp_path, protocol, dets, None, *(["--echo"] if protocol == "acl" else []))
    r, link = runner_for(sim, protocol, tmp_path / "j.jsonl", tmp_path / "bytes.log")
    calls = []

    def gate():
        calls.append(1)
        if len(calls) == 3:  # the third move of the first pick
            raise ArmFault("aborted by the operator")

    r.connect()
    r.gate = gate
    with pytest.raises(ArmFault, match="aborted by the operator"):
        r.run_job("job", picks_for(dets))
    link.close()
    r.journal.close()
    sim.stop()
    # the last bytes sent are the protocol's stop, whole (grbl's hello sent 0x18 too)
    sent = [bytes.fromhex(line.split("  ")[0].split(" TX ")[1])
            for line in (tmp_path / "bytes.log").read_text().splitlines() if " TX " in line]
    stop = r.p.abort()
    assert sent[-len(stop):] == stop and sent[-len(stop) - 1] not in stop
    faults = [x for x in jr.read(tmp_path / "j.jsonl") if x.get("event") == "fault"]
    assert [f["reason"] for f in faults] == ["aborted by the operator"]
    assert r.fault == "aborted by the operator" and not r.homed
    assert faults[0]["pick"] == picks_for(dets)[0].id  # mid-pick: the fault names it


def test_an_abort_between_two_picks_names_no_pick(tmp_path):
    dets = detections(2)
    sim = Sim(tmp_path, "grbl", dets)
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl", tmp_path / "bytes.log")
    r.connect()

    def gate():
        if r.done_ids:  # the first gate after the first pick: the second pick's, before it
            raise ArmFault("aborted by the operator")

    r.gate = gate
    with pytest.raises(ArmFault):
        r.run_job("job", picks_for(dets))
    link.close()
    r.journal.close()
    sim.stop()
    recs = jr.read(tmp_path / "j.jsonl")
    assert [x.get("pick") for x in recs if x.get("event") == "fault"] == [None]
    assert jr.furthest(recs) == {("job", r.done_ids[0]): "done"}
