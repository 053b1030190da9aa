"""arm/sim/bench.py: the simulator behind a run, and what the cell does with it on an error."""

from __future__ import annotations

import pytest

from pickplace.arm.cell import Session
from pickplace.arm.layout import layout_from, options_from
from tests.conftest import compose_cfg


def _bench(*overrides):
    lay = layout_from(compose_cfg("deploy", ["arm=sim", *overrides]))
    return lay, lay.bench()


def test_only_the_sim_port_gets_a_bench():
    assert _bench()[1] is not None
    assert layout_from(compose_cfg("deploy", ["arm=grbl"])).bench() is None


def test_a_session_that_cannot_start_stops_its_controller(tmp_path):
    """bytes.log cannot be made (a file stands where its folder should be): the session fails
    before hello, and the simulated controller it was given is ended, not left running."""
    lay, bench = _bench()
    port, stop = bench.controller(tmp_path / "st.json", None)
    proc = stop.__self__.proc
    (tmp_path / "out").write_text("not a folder")
    with pytest.raises(OSError):
        Session(lay.arm, options_from(compose_cfg("deploy", [f"out={tmp_path}/out"]), None),
                None, port, stop)
    assert proc.poll() is not None and not port.is_open
