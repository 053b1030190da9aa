"""Transform, fit, plan and the limits check: no command ever leaves the limits."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pickplace.arm.limits import LimitError, Limits, check
from pickplace.arm.planner import FitError, Transform, fit, job_id, plan
from pickplace.arm.protocols import make_protocol
from tests.arm.conftest import BINS, HEIGHTS, HOME, TRANSFORM

LIMITS = Limits((-300.0, 300.0), (60.0, 400.0), (-5.0, 200.0), (60.0, 420.0), 3000.0)


@pytest.mark.parametrize("mirror", [False, True])
def test_fit_recovers_transform(mirror):
    t = Transform((12.0, -40.0), 33.0, 9.5, mirror)
    ws = [(0, 0), (30, 0), (0, 20), (15, 12)]
    got, rms = fit(ws, [t.apply(p) for p in ws])
    assert rms < 1e-6 and got.mirror == mirror
    assert math.isclose(got.scale, 9.5) and math.isclose(got.rotation_deg, 33.0, abs_tol=1e-6)


def test_fit_rejects_degenerate():
    with pytest.raises(FitError):
        fit([(0, 0), (1, 1)], [(0, 0), (1, 1)])
    with pytest.raises(FitError, match="collinear"):
        fit([(0, 0), (1, 1), (2, 2)], [(0, 0), (1, 1), (2, 2)])


def test_plan_skips_unknown_labels_and_caps_speed():
    dets = [{"label": "CAP", "center_cm": [5, 5]}, {"label": "OTHER", "center_cm": [1, 1]},
            {"label": None, "center_cm": [2, 2]}, {"label": "RES", "center_cm": [1, 9]}]
    picks, skipped = plan(dets, TRANSFORM, BINS, HEIGHTS, 9000.0, 3000.0)
    assert [p.label for p in picks] == ["RES", "CAP"] and len(skipped) == 2
    assert "label 'OTHER' has no bin" in skipped[0]
    assert max(m.speed or 0 for p in picks for m in p.moves) == 3000.0
    # the order, and so the ids and the job id, do not depend on the detector's order
    again, _ = plan(dets[::-1], TRANSFORM, BINS, HEIGHTS, 9000.0, 3000.0)
    assert job_id("a", again) == job_id("a", picks)


def test_plan_goes_highest_score_first_and_bins_other_only_when_asked():
    dets = [{"label": "CAP", "score": 0.7, "center_cm": [1, 1]},
            {"label": "RES", "score": 0.99, "center_cm": [9, 9]},
            {"label": "OTHER", "score": 0.4, "center_cm": [5, 5]},
            {"label": "CAP", "score": 0.99, "center_cm": [3, 3]}]
    picks, skipped = plan(dets, TRANSFORM, BINS, HEIGHTS, 3000.0, 3000.0)
    assert [(p.label, p.source_cm) for p in picks] == [
        ("CAP", (3.0, 3.0)), ("RES", (9.0, 9.0)), ("CAP", (1.0, 1.0))]
    assert len(skipped) == 1
    with_other = {**BINS, "OTHER": BINS["CAP"]}
    picks, skipped = plan(dets, TRANSFORM, with_other, HEIGHTS, 3000.0, 3000.0)
    assert [p.label for p in picks][-1] == "OTHER" and not skipped


def test_limits_reject_names_pick_and_coordinate():
    picks, _ = plan([{"label": "CAP", "center_cm": [50.0, 5.0]}], TRANSFORM, BINS, HEIGHTS,
                    3000, 3000)
    with pytest.raises(LimitError, match=r"pick p000 .*x=350\.00"):
        check(picks, LIMITS, HOME)


NUM = re.compile(r"([XYZF])(-?[\d.]+|nan)")


def wire_ok(line: str) -> bool:
    w = {k: float(v) for k, v in NUM.findall(line)}
    return all(lo <= w[a] <= hi for a, (lo, hi) in zip("XYZ", (LIMITS.x, LIMITS.y, LIMITS.z),
                                                          strict=True) if a in w) and \
        w.get("F", 0) <= LIMITS.speed_cap


coord = st.floats(allow_nan=True, allow_infinity=True, width=32) | st.floats(-60, 60)


@settings(max_examples=300, deadline=None)
@given(
    pts=st.lists(st.tuples(coord, coord, st.sampled_from(["CAP", "RES", "X", None])),
                 max_size=12),
    speed=st.floats(1, 1e5),
)
def test_no_command_leaves_the_limits(pts, speed):
    dets = [{"label": lab, "center_cm": [x, y]} for x, y, lab in pts]
    picks, _ = plan(dets, TRANSFORM, BINS, HEIGHTS, speed, 3000.0)
    try:
        check(picks, LIMITS, HOME)
    except LimitError:
        return  # rejected as a whole: nothing is sent
    for name in ("grbl", "acl", "uarm"):
        proto, pos = make_protocol(name), list(HOME)
        for p in picks:
            for m in p.moves:
                for s in proto.steps(m, pos):
                    if name == "grbl":
                        assert wire_ok(s.line), s.line
                    if name == "acl" and s.line.startswith("SETPVC"):
                        ax, v = s.line.split()[2], int(s.line.split()[3]) / 10
                        lo, hi = {"X": LIMITS.x, "Y": LIMITS.y, "Z": LIMITS.z}[ax]
                        assert lo - 0.05 <= v <= hi + 0.05
                if m.kind == "move":
                    pos = [v if v is not None else pos[i] for i, v in enumerate((m.x, m.y, m.z))]
                    assert math.hypot(pos[0], pos[1]) <= LIMITS.reach[1]
