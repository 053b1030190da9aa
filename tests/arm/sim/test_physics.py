"""The physics world (arm.world=physics): IK reach, grasps that hold or fail by contact, pushes.

Each test builds a real pybullet cell (DIRECT mode, no display) and drives it through the same
World methods the controller calls on each grbl/acl line.
"""

from __future__ import annotations

import json
import math

import pytest

from pickplace.arm.planner import Transform, plan
from pickplace.arm.sim.kinematics import Arm
from pickplace.arm.sim.physics import PhysicsWorld
from pickplace.arm.sim.process import scene_objects
from pickplace.arm.sim.settings import physics_settings, sim_arm, world_settings
from pickplace.data.synth import SynthConfig
from pickplace.data.synth.generate import scene_layout, scene_seeds
from pickplace.data.synth.parts import KIND_CLASS
from tests.arm.conftest import BINS, HEIGHTS
from tests.conftest import compose_cfg

LIMITS = (-300.0, 300.0, 60.0, 400.0, -5.0, 200.0)
SETTINGS = {**world_settings(sim_arm()), "limits": LIMITS, "reach": (60.0, 420.0),
            "a_limits": (-180.0, 180.0)}
CAN = {"kind": "electrolytic_lying", "length": 12.0, "width": 6.0, "lead": 8.0, "lead_w": 0.5}
RES = {"kind": "resistor", "length": 6.5, "width": 2.5, "lead": 8.0, "lead_w": 0.5}


def world(objects, **physics) -> PhysicsWorld:
    w = PhysicsWorld(**SETTINGS, physics=physics_settings(physics))
    w.objects = [{"where": "table", **o} for o in objects]
    w.bins = {k: list(v) for k, v in BINS.items()}
    w.start()
    w.do_home()
    return w


def pick(w: PhysicsWorld, x: float, y: float, yaw: float, bin_xy=(-250.0, 80.0)) -> None:
    """One pick as the planner sends it: approach, descend, close, lift, carry, lower, open."""
    for m in [(x, y, 80, 3000, yaw), (x, y, 30, 3000, yaw), (x, y, 2, 1500, yaw)]:
        assert w.move(*m) is None
    w.grip(True)
    for m in [(x, y, 60, 1500, yaw), (*bin_xy, 60, 3000, 0.0), (*bin_xy, 40, 1500, 0.0)]:
        assert w.move(*m) is None
    w.grip(False)
    assert w.move(*bin_xy, 60, 1500, 0.0) is None
    w.finish()
    w.sync()


def planned_points() -> list[tuple[float, float, float, float]]:
    """Every point the planner sends for the 32 default synthetic scenes (their true centres
    and angles; OTHER parts have no bin), with its yaw."""
    arm = compose_cfg("deploy", ["arm=sim"]).arm
    tr = Transform(tuple(arm.transform.offset), arm.transform.rotation_deg, arm.transform.scale)
    cfg = SynthConfig()  # the default scenes, laid out (where each part lies) but not drawn
    counts, seeds = scene_seeds(cfg)
    s = cfg.look.px_per_cm
    pts = [(*arm.home, 0.0)] + [(*b, 0.0) for b in arm.bins.values()]
    for n, seed in zip(counts, seeds, strict=True):
        dets = [{"label": KIND_CLASS[p.kind], "score": 1.0, "center_cm": [p.cx / s, p.cy / s],
                 "angle_deg": math.degrees(p.angle)} for p in scene_layout(cfg, n, seed).parts]
        picks, _ = plan(dets, tr, dict(arm.bins), HEIGHTS, 3000.0, 3000.0, 0.5, 0.0, True,
                        tuple(arm.limits.a), 0.0)
        pos = [*arm.home, 0.0]
        for m in (m for p in picks for m in p.moves if m.kind == "move"):
            pos = [v if v is not None else pos[i] for i, v in enumerate((m.x, m.y, m.z, m.a))]
            pts.append(tuple(pos))
    return pts


def test_ik_reaches_every_planned_point_and_a_grid_inside_the_limits():
    phys = physics_settings()  # the sim's own config: where the arm stands, its tool
    arm = Arm(tuple(phys["arm_base"]), phys["tool_mm"])
    pts = planned_points()
    assert len(pts) > 3000
    for x, y, z, a in pts:
        assert arm.reach(x, y, z, a) is None, (x, y, z, a)
    grid = [(x, y, z, a) for x in range(-300, 301, 100) for y in range(60, 401, 85)
            for z in (-5, 30, 200) for a in (-90, 0, 90) if 60 <= math.hypot(x, y) <= 420]
    worst = max(arm.solve(*p).err_mm for p in grid)
    assert worst < 0.5 and all(arm.reach(*p) is None for p in grid)
    q = arm.solve(0.0, 250.0, 2.0, 30.0).q  # the solution is inside every joint's limits
    assert all(lo - 1e-9 <= v <= hi + 1e-9 for v, lo, hi in zip(q, arm.lo, arm.hi, strict=True))
    far = arm.reach(0.0, 900.0, 2.0, 0.0)  # 1 m from the xArm's base: no pose gets there
    assert far is not None and "out of the arm's reach" in far


def test_a_move_the_arm_cannot_reach_is_refused_before_anything_moves():
    w = world([])
    w.limits = (-300.0, 300.0, 60.0, 1200.0, -5.0, 200.0)  # the box would allow it
    w.reach = None
    before = list(w.pos)
    bad = w.move(0.0, 1100.0, 50.0, 3000.0)
    assert bad is not None and "out of the arm's reach" in bad
    assert w.pos == before and not w.pending


def test_a_grasp_across_the_body_holds_and_one_along_it_fails():
    """A 12 mm can: across, the 11 mm jaws close on its 6 mm width and it rides to the bin;
    along, it is longer than the jaws open, so the pads come down on it and close on air."""
    across = world([{"id": "c", "label": "CAP", "xyz": [0, 200, 2], "shape": CAN,
                     "body_yaw": 0.0}])
    pick(across, 0.0, 200.0, 90.0)
    assert across.objects[0]["where"] == "bin:CAP"
    assert [e["held"] for e in across.events if "grip" in e] == [["c"]]
    along = world([{"id": "c", "label": "CAP", "xyz": [0, 200, 2], "shape": CAN,
                    "body_yaw": 0.0}])
    pick(along, 0.0, 200.0, 0.0)
    o = along.objects[0]
    assert o["where"] == "table" and math.dist(o["xyz"][:2], (0, 200)) < 3.0
    assert [e["held"] for e in along.events if "grip" in e] == [[]]


def test_a_resistor_gripped_across_rides_to_its_bin_at_its_size():
    w = world([{"id": "r", "label": "RES", "xyz": [50, 250, 2], "shape": RES,
                "body_yaw": 30.0}])
    pick(w, 50.0, 250.0, 120.0, bin_xy=(250.0, 80.0))
    grip = next(e for e in w.events if "grip" in e)
    assert grip["held"] == ["r"] and w.objects[0]["where"] == "bin:RES"
    assert w.sim_s > 5 and w.steps > 1000  # the carry was stepped, not jumped


def test_a_pad_coming_down_beside_a_part_pushes_its_neighbour():
    """The pads of a pick across a resistor come down 5.5 mm either side: a can standing 6 mm
    off its side is in the way of one and is pushed (disturbed); one 20 mm off is not."""
    can = {"kind": "electrolytic_standing", "length": 6.0, "width": 6.0, "lead": 0.0,
           "lead_w": 0.5}
    w = world([{"id": "r", "label": "RES", "xyz": [0, 200, 2], "shape": RES, "body_yaw": 90.0},
               {"id": "near", "label": "CAP", "xyz": [9.0, 200, 2], "shape": can},
               {"id": "far", "label": "CAP", "xyz": [-20.0, 200, 2], "shape": can}])
    start = {o["id"]: list(o["xyz"]) for o in w.objects}
    pick(w, 0.0, 200.0, 0.0, bin_xy=(250.0, 80.0))
    by = {o["id"]: o for o in w.objects}
    assert by["near"].get("disturbed", 0) >= 1
    assert math.dist(by["near"]["xyz"][:2], start["near"][:2]) > 1.0
    assert not by["far"].get("disturbed") and math.dist(by["far"]["xyz"][:2],
                                                         start["far"][:2]) < 0.2


def test_scene_objects_carry_size_and_yaw_for_physics_only(tmp_path):
    from pickplace.arm.sim.process import write_scene

    truth = [{"label": "RES", "center_cm": [10.0, 5.0], "angle_deg": 30.0,
              "shape": {"kind": "resistor", "length": 0.65, "width": 0.25, "lead": 0.8,
                        "lead_w": 0.05}}]
    tr = Transform((-150.0, 120.0), 90.0, 10.0)
    objs = scene_objects(truth, tr, 2.0, "s")
    assert objs[0]["shape"]["length"] == pytest.approx(6.5)  # mm: a part keeps its real size
    assert objs[0]["body_yaw"] == pytest.approx(120.0)  # 30 deg in the image, turned by 90
    arm = {"world": "point", "sim": {"grip_radius": 6.0, "bin_radius": 30.0, "grip_z_tol": 5.0}}
    point = json.loads(write_scene(tmp_path / "p.json", objs, BINS, arm).read_text())
    assert set(point["objects"][0]) == {"id", "label", "xyz"}  # the point world's scene as ever
    phys = json.loads(write_scene(tmp_path / "f.json", objs, BINS,
                                  {**arm, "world": "physics"}).read_text())
    assert phys["objects"][0]["shape"]["kind"] == "resistor"


def test_a_wrist_turn_in_place_while_holding_and_an_abort_mid_move():
    w = world([{"id": "r", "label": "RES", "xyz": [0, 200, 2], "shape": RES, "body_yaw": 0.0}])
    for m in [(0, 200, 30, 3000, 90.0), (0, 200, 2, 1500, 90.0)]:
        assert w.move(*m) is None
    w.grip(True)
    assert w.move(0, 200, 60, 1500, 90.0) is None
    assert w.move(None, None, None, None, 45.0) is None  # the wrist alone, a part in the jaws
    w.finish()
    assert w.yaw == 45.0 and w.held and w.objects[0]["where"] == "gripper"
    assert w.move(-250, 80, 60, 3000, 0.0) is None
    w.advance(0.01)  # a slice or two of the carry, then a reset
    assert not w.caught_up()
    w.abort()
    tool = w.gripper.tool()
    assert w.caught_up() and w.pos == pytest.approx(list(tool))
    assert -250 < w.pos[0] < -1 and 0.0 < w.yaw < 45.0  # stopped on the way, wrist included


def test_a_restarted_controller_keeps_the_part_its_closed_jaws_held(tmp_path):
    """The state file persists the world: a controller started again from it (resume) finds
    the part still between its closed pads, and homing carries it along."""
    from pickplace.arm.sim.world import load_scene, save_state

    w = world([{"id": "r", "label": "RES", "xyz": [0, 200, 2], "shape": RES, "body_yaw": 0.0}])
    for m in [(0, 200, 30, 3000, 90.0), (0, 200, 2, 1500, 90.0)]:
        w.move(*m)
    w.grip(True)
    w.move(0, 200, 60, 1500, 90.0)
    w.finish()
    save_state(tmp_path / "s.json", w)
    again = PhysicsWorld(**SETTINGS, physics=physics_settings())
    load_scene(tmp_path / "s.json", again)
    again.start()
    assert again.closed and again.held
    again.do_home()
    again.sync()
    o = again.objects[0]
    assert o["where"] == "gripper" and math.dist(o["xyz"][:2], again.home[:2]) < 3.0
    assert again.sim_s > w.sim_s  # the running totals carry over too


def test_grbl_status_says_run_while_the_physics_is_still_moving():
    from pickplace.arm.sim.controller import GrblSim

    w = world([])
    ctrl = GrblSim(w, {})
    ctrl.out.clear()
    assert w.move(0, 250, 100, 3000) is None and w.move(100, 250, 20, 3000) is None
    ctrl.realtime(ord("?"))
    assert ctrl.out.startswith(b"<Run|MPos:")
    w.finish()
    ctrl.out.clear()
    ctrl.realtime(ord("?"))
    assert ctrl.out.startswith(b"<Idle|MPos:100.000,250.000,20.000")
