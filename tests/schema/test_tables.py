"""pickplace/schema/tables.py: rules docs/bad-input.md states, held by the command line."""

from __future__ import annotations

from tests.conftest import run_module


def test_synth_counts_train_parts_from_one(tmp_path):
    r = run_module("pickplace.data.synth", "n_train=0", f"out={tmp_path}/ds")
    assert r.returncode == 2
    assert r.stderr.splitlines() == ["synth: error: n_train=0: expected an integer >= 1"]
    assert list(tmp_path.iterdir()) == []
