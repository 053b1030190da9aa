"""The speed profile the physics world's carriage follows: a trapezoid, or a triangle."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pickplace.arm.sim.motion import profile


def test_a_long_move_accelerates_cruises_and_brakes():
    total, share = profile(300.0, 50.0, 2000.0)  # 300 mm at 50 mm/s, 2000 mm/s^2
    t_acc = 50.0 / 2000.0
    assert total == pytest.approx(300.0 / 50.0 + t_acc)  # cruise time plus one ramp
    assert share(t_acc) * 300.0 == pytest.approx(0.5 * 2000.0 * t_acc**2)
    mid = (share(3.0 + 0.01) - share(3.0)) * 300.0 / 0.01
    assert mid == pytest.approx(50.0)  # cruising at the feed
    assert share(0.0) == 0.0 and share(total) == 1.0 and share(total + 1) == 1.0


def test_a_short_move_is_a_triangle_and_a_turn_in_place_runs_linearly():
    total, share = profile(0.5, 50.0, 2000.0)  # never reaches 50 mm/s
    assert total == pytest.approx(2 * (0.5 / 2000.0) ** 0.5)
    assert share(total / 2) == pytest.approx(0.5)
    total, share = profile(0.0, 0.0, 2000.0, min_s=0.5)  # the wrist alone turns
    assert total == 0.5 and share(0.25) == pytest.approx(0.5)


@given(d=st.floats(0.01, 800.0), v=st.floats(1.0, 200.0), a=st.floats(100.0, 1e4),
       slow=st.floats(0.0, 20.0))
def test_the_share_rises_from_0_to_1_and_never_takes_less_than_asked(d, v, a, slow):
    total, share = profile(d, v, a, min_s=slow)
    assert total >= slow - 1e-9 and total >= d / v - 1e-9
    ts = [total * k / 200 for k in range(201)]
    s = [share(t) for t in ts]
    assert s[0] == pytest.approx(0.0, abs=1e-9) and s[-1] == pytest.approx(1.0)
    assert all(b >= a_ - 1e-12 for a_, b in zip(s, s[1:], strict=False))
    top = max((s[k + 1] - s[k]) * d / (ts[k + 1] - ts[k]) for k in range(200))
    assert top <= v * 1.01  # never faster than the feed
