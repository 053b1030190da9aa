"""Oriented picks: the yaw across the body, on the wire (grbl A, acl R), limited, simulated."""

from __future__ import annotations

import pytest

from pickplace.arm.limits import LimitError, Limits, check
from pickplace.arm.planner import Transform, body_yaw_arm, grasp_yaw, job_id, plan
from pickplace.arm.protocols import make_protocol
from pickplace.arm.types import Move
from tests.arm.conftest import BINS, HEIGHTS, HOME, TRANSFORM, Sim, runner_for

WRIST = (-90.0, 90.0)
LIMITS = Limits((-300.0, 300.0), (60.0, 400.0), (-5.0, 200.0), (60.0, 420.0), 3000.0, WRIST)
ONE = [{"label": "CAP", "center_cm": [5, 5], "angle_deg": 30.0}]

# Today's wire for ONE (computed from the code before oriented picks existed): orient=false and
# a detection without angle_deg must send exactly this.
GRBL_TODAY = ["G1 Z80 F3000", "G1 X-100 Y170 Z30 F3000", "M5", "G4 P0.3", "G1 X-100 Y170 Z2 F1500",
              "M3 S1000", "G4 P0.3", "G1 X-100 Y170 Z60 F1500", "G1 X-250 Y80 Z60 F3000",
              "G1 X-250 Y80 Z40 F1500", "M5", "G4 P0.3", "G1 X-250 Y80 Z60 F1500", "G4 P0"]
ACL_TODAY_MOVE = ["SETPVC P1 X -1000", "SETPVC P1 Y 1700", "SETPVC P1 Z 300", "MOVED P1"]
JOB_TODAY = "d2d495549afa"


def wire(name: str, picks) -> list[str]:
    proto, pos, out = make_protocol(name), list(HOME), []
    for p in picks:
        for m in p.moves:
            out += [s.line for s in proto.steps(m, pos)]
            if m.kind == "move":
                pos = [v if v is not None else pos[i] for i, v in enumerate((m.x, m.y, m.z))]
    return out


def oriented(dets, transform=TRANSFORM, wrist=WRIST, **kw):
    return plan(dets, transform, BINS, HEIGHTS, 3000.0, 3000.0, orient=True, wrist=wrist, **kw)[0]


@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_identity_transform_grips_across_the_body(scale):
    t = Transform((0.0, 0.0), 0.0, scale)
    assert grasp_yaw(0.0, t, WRIST) == 90.0  # a body along x: jaws close along y
    assert grasp_yaw(90.0, t, WRIST) == 0.0
    assert grasp_yaw(45.0, t, WRIST) == -45.0  # 135 and -45 are one grasp; -45 is in range
    assert grasp_yaw(45.0, t, (0.0, 180.0)) == 135.0  # ... and 135 where the wrist has that


@pytest.mark.parametrize("rot", [30.0, -70.0, 125.0])
@pytest.mark.parametrize("angle", [0.0, 20.0, 95.0, 170.0])
def test_rotated_transform_rotates_the_yaw(rot, angle):
    base = grasp_yaw(angle, Transform((5.0, -3.0), 0.0, 10.0), WRIST)
    got = grasp_yaw(angle, Transform((5.0, -3.0), rot, 10.0), WRIST)
    assert WRIST[0] <= got <= WRIST[1]
    assert (got - base - rot) % 180.0 == pytest.approx(0.0, abs=1e-6) or \
        (got - base - rot) % 180.0 == pytest.approx(180.0, abs=1e-6)
    # the offset moves points, never directions
    assert body_yaw_arm(angle, Transform((99.0, 7.0), rot, 3.0)) == \
        pytest.approx(body_yaw_arm(angle, Transform((0.0, 0.0), rot, 10.0)))


def test_mirror_reverses_the_angle():
    # image y runs down: a body at +30 (clockwise on screen) lies at -30 in a mirrored frame
    t = Transform((0.0, 0.0), 0.0, 10.0, mirror=True)
    assert body_yaw_arm(30.0, t) == pytest.approx(-30.0)
    assert grasp_yaw(30.0, t, WRIST) == 60.0


def test_yaw_nearest_home_inside_the_wrist():
    t = Transform()
    assert grasp_yaw(0.0, t, (-180.0, 180.0), home_yaw=80.0) == 90.0
    assert grasp_yaw(0.0, t, (-180.0, 180.0), home_yaw=-80.0) == -90.0
    assert grasp_yaw(10.0, t, (150.0, 300.0), home_yaw=0.0) == 280.0  # the one that fits


def test_orient_false_and_old_detections_send_todays_bytes():
    old = [{k: v for k, v in ONE[0].items() if k != "angle_deg"}]
    for picks in (plan(ONE, TRANSFORM, BINS, HEIGHTS, 3000.0, 3000.0, orient=False,
                       wrist=WRIST)[0],
                  oriented(old),  # an old JSONL: no angle, today's fixed yaw
                  oriented(ONE, wrist=None)):  # no wrist: nothing to turn
        assert picks[0].yaw is None and all(m.a is None for m in picks[0].moves)
        assert wire("grbl", picks) == GRBL_TODAY
        assert wire("acl", picks)[5:9] == ACL_TODAY_MOVE
        assert job_id("img.jpg", picks) == JOB_TODAY  # a journal from before still resumes


def test_grbl_lines_carry_the_yaw_as_a():
    picks = oriented(ONE)  # 30 degrees: across it 120, i.e. -60 in the wrist's range
    assert picks[0].yaw == -60.0
    lines = wire("grbl", picks)
    assert lines[1] == "G1 X-100 Y170 Z30 A-60 F3000"  # turned above the part
    assert lines[4] == "G1 X-100 Y170 Z2 A-60 F1500"
    assert lines[7] == "G1 X-100 Y170 Z60 A-60 F1500"
    assert lines[8] == "G1 X-250 Y80 Z60 A0 F3000"  # back to the home yaw for the place
    assert lines[0] == "G1 Z80 F3000" and lines[9:] == GRBL_TODAY[9:]
    check(picks, LIMITS, HOME)


def test_carry_yaw_grip_turns_the_wrist_back_only_once_the_part_is_let_go():
    picks = oriented(ONE, carry_yaw="grip")
    lines = wire("grbl", picks)
    assert lines[:8] == wire("grbl", oriented(ONE))[:8]  # the grasp itself is the same
    assert lines[8] == "G1 X-250 Y80 Z60 A-60 F3000"  # carried at the grip's yaw
    assert lines[9:11] == ["G1 X-250 Y80 Z40 F1500", "M5"]  # lowered and let go, unturned
    assert lines[12] == "G1 X-250 Y80 Z60 A0 F1500"  # the clear turns it home
    check(picks, LIMITS, HOME)
    plain = plan(ONE, TRANSFORM, BINS, HEIGHTS, 3000.0, 3000.0, orient=False, wrist=WRIST,
                 carry_yaw="grip")[0]
    assert wire("grbl", plain) == GRBL_TODAY  # no yaw, nothing to turn back: today's bytes
    with pytest.raises(ValueError, match="carry_yaw"):
        oriented(ONE, carry_yaw="later")


def test_acl_sets_the_roll_of_its_point():
    lines = wire("acl", oriented(ONE))
    assert lines[5:10] == [*ACL_TODAY_MOVE[:3], "SETPVC P1 R -600", "MOVED P1"]
    assert "SETPVC P1 R 0" in lines  # the carry


def test_yaw_outside_the_wrist_is_refused_before_sending():
    narrow = Limits(LIMITS.x, LIMITS.y, LIMITS.z, LIMITS.reach, 3000.0, (0.0, 45.0))
    picks = oriented(ONE, wrist=narrow.a)  # -60 / 120: neither fits [0, 45]
    with pytest.raises(LimitError, match=r"pick p000 .*move 'approach': a=-60\.00 outside"):
        check(picks, narrow, HOME)
    no_wrist = Limits(LIMITS.x, LIMITS.y, LIMITS.z, LIMITS.reach, 3000.0, None)
    with pytest.raises(LimitError, match="no wrist"):
        check(oriented(ONE), no_wrist, HOME)
    assert LIMITS.problem(Move("m", "move", a=float("nan")), HOME) is not None


@pytest.mark.parametrize("carry_yaw", ["home", "grip"])
@pytest.mark.parametrize("protocol", ["grbl", "acl"])
def test_sim_records_the_yaw(tmp_path, protocol, carry_yaw):
    dets = [ONE[0], {"label": "RES", "center_cm": [12, 8], "angle_deg": 100.0}]
    picks = oriented(dets, carry_yaw=carry_yaw)
    want = {p.label: p.yaw for p in picks}
    assert want == {"CAP": -60.0, "RES": 10.0}
    sim = Sim(tmp_path, protocol, dets, None, "--wrist=-90,90")
    r, link = runner_for(sim, protocol, tmp_path / "j.jsonl")
    try:
        r.connect()
        assert len(r.run_job("j", picks)) == 2
    finally:
        link.close()
        st = sim.stop()
    got = {o["label"]: o["yaw"] for o in st["objects"]}
    assert got == want and {o["where"] for o in st["objects"]} == {"bin:CAP", "bin:RES"}
    assert [e["yaw"] for e in st["events"] if "grip" in e] == [p.yaw for p in picks]
    assert st["yaw"] == 0.0  # the place turned it home


def test_sim_refuses_a_yaw_outside_its_wrist(tmp_path):
    # The runner never sends one (the limits check above); the sim checks again, as a machine's
    # soft limits would, so that a bug there shows as an alarm, not a silent grasp.
    from pickplace.arm.protocols.base import Step
    from pickplace.arm.runner import ArmFault

    sim = Sim(tmp_path, "grbl", [], None, "--wrist=0,45")
    r, link = runner_for(sim, "grbl", tmp_path / "j.jsonl")
    try:
        r.connect()
        r.transact(Step("G1 X0 Y150 Z150 A40 F1000", ("ok",), "move", 0.5))
        with pytest.raises(ArmFault, match="ALARM:2"):
            r.transact(Step("G1 X0 Y150 Z150 A60 F1000", ("ok",), "move", 0.5))
    finally:
        link.close()
        st = sim.stop()
    assert st["yaw"] == 40.0 and "a=60.00" in st["alarm"]
