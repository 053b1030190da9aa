"""The simulated controller process ends when its peer or its parent goes, state written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pickplace.arm.transport import Link, open_port

SIM = [sys.executable, "-m", "pickplace.arm.sim", "--protocol", "grbl"]


def gone(pid: int, within: float = 5.0) -> bool:
    """True once process `pid` has exited (a zombie nobody reaps counts as exited)."""
    end = time.monotonic() + within
    while time.monotonic() < end:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            return True
        if stat.rsplit(")", 1)[1].split()[0] == "Z":
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs Linux /proc")
def test_a_pty_controller_ends_when_its_peer_hangs_up(tmp_path):
    """Before: the controller held the pty's slave side itself and never saw the peer go."""
    state = tmp_path / "st.json"
    sim = subprocess.Popen([*SIM, "--pty", "--state", str(state)], stdout=subprocess.PIPE,
                           text=True)
    try:
        link = Link(open_port(sim.stdout.readline().split()[1], 115200, "none"))
        link.write(b"G21\n")
        assert link.read_line(time.monotonic() + 5) is not None  # the banner, then "ok"
        link.close()
        sim.wait(5)  # no terminate: it ends by itself
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait(5)
    assert sim.returncode == 0
    assert [c["line"] for c in json.loads(state.read_text())["commands"]] == ["G21"]


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs Linux /proc")
@pytest.mark.parametrize("transport", ["--pty", "--socket=0"])
def test_a_controller_ends_when_its_parent_is_killed(tmp_path, transport):
    """--parent: a parent killed with SIGKILL (no chance to stop its child) takes the
    controller with it, on a socket (which outlives any one peer) as on a pty."""
    state = tmp_path / "st.json"
    starter = ("import subprocess, sys\n"
               f"p = subprocess.Popen({[*SIM, transport, '--state', str(state)]!r}"
               " + ['--parent', str(__import__('os').getpid())], stdout=subprocess.PIPE)\n"
               "print(p.pid, p.stdout.readline().decode().strip(), flush=True)\n"
               "import time; time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", starter], stdout=subprocess.PIPE,
                              text=True)
    pid, kind, url = parent.stdout.readline().split()
    assert kind in ("PTY", "SOCKET")
    # a peer that stays: only the parent's death can end it
    link = Link(open_port(url, 115200, "none"))
    try:
        link.write(b"G21\n")
        assert link.read_line(time.monotonic() + 5) is not None
        assert not gone(int(pid), within=0.3)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(5)
        assert gone(int(pid)), "the controller outlived its parent"
    finally:
        link.close()
        if not gone(int(pid), within=0):
            os.kill(int(pid), signal.SIGKILL)
    assert json.loads(state.read_text())["commands"][0]["line"] == "G21"  # written on the way out


def _settings_when_started(args: list[str], state: Path) -> dict:
    p = subprocess.Popen([*args, "--pty", "--state", str(state)], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().startswith("PTY ")
        end = time.monotonic() + 10
        while not state.is_file() and time.monotonic() < end:  # written just after that line
            time.sleep(0.02)
        return json.loads(state.read_text())["settings"]
    finally:
        p.terminate()
        p.wait(10)


def test_the_bare_controller_composes_the_config_deploy_does(tmp_path):
    """`python -m pickplace.arm.sim` with nothing given keeps no defaults of its own: it takes
    arm=sim's config as deploy composes it, and deploy's --arm (here with a setting changed on
    the command line) reaches it whole."""
    from omegaconf import OmegaConf

    from pickplace.arm.sim.settings import world_settings
    from tests.conftest import compose_cfg

    def want(*overrides):
        arm = OmegaConf.to_container(compose_cfg("deploy", ["arm=sim", *overrides]).arm,
                                     resolve=True)
        return arm, json.loads(json.dumps(world_settings(arm)))  # tuples as JSON has them

    _, bare = want()
    assert _settings_when_started(SIM, tmp_path / "a.json") == bare
    assert bare["limits"] == [-300.0, 300.0, 60.0, 400.0, -5.0, 200.0]  # grbl.yaml's, not code's
    arm, changed = want("arm.sim.grip_radius=7.5", "arm.home=[0,160,140]")
    got = _settings_when_started([*SIM, "--arm", json.dumps(arm)], tmp_path / "b.json")
    assert got == changed and got["grip_radius"] == 7.5 and got["home"] == [0, 160, 140]
