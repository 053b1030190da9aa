"""Each protocol against a fake peer over a real pty, and every reply parser fuzzed."""

from __future__ import annotations

import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pickplace.arm.journal import Journal
from pickplace.arm.protocols import make_protocol
from pickplace.arm.protocols.base import KINDS
from pickplace.arm.runner import ArmFault, Runner
from pickplace.arm.transport import Link, open_port
from pickplace.arm.types import Move
from tests.arm.conftest import FAST, HOME, picks_for

BANNER = b"\r\nGrbl 1.1h ['$' for help]\r\n"


def settle(peer, last: bytes, t: float = 1.0) -> None:
    """The peer thread reads what was written a moment ago: wait for it (bounded)."""
    end = time.monotonic() + t
    while time.monotonic() < end and (not peer.lines or peer.lines[-1] != last):
        time.sleep(0.01)


@pytest.mark.parametrize("name", ["grbl", "acl", "uarm"])
@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=80))
def test_parsers_are_total(name, data):
    r = make_protocol(name).parse(data)
    assert r.kind in KINDS
    make_protocol(name).partial(data)


@pytest.mark.parametrize("name", ["grbl", "acl", "uarm"])
@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=60))
def test_parsers_are_total_on_text(name, text):
    assert make_protocol(name).parse(text.encode("utf-8", "replace")).kind in KINDS


def test_grbl_parse():
    g = make_protocol("grbl")
    assert g.parse(b"ok").kind == "ok"
    assert (g.parse(b"error:9").kind, g.parse(b"error:9").code) == ("error", 9)
    assert g.parse(b"ALARM:2").kind == "alarm"
    assert g.parse(b"[MSG:'$H'|'$X' to unlock]").kind == "msg"
    assert g.parse(b"Grbl 1.1h ['$' for help]").kind == "banner"
    s = g.parse(b"<Idle|MPos:1.000,2.500,-3.000|FS:0,0>")
    assert s.kind == "status" and s.fields["state"] == "Idle" and s.fields["MPos"] == [1, 2.5, -3]
    assert g.parse(b"\xff\xfeok").kind == "unknown"


def _run(protocol, path, picks, settings=None):
    link = Link(open_port(path, 115200, "none"))
    r = Runner(link, make_protocol(protocol, settings or FAST.get(protocol, {})), None, HOME,
               say=lambda s: None)
    try:
        r.connect()
        return r.run_job("j", picks), r
    finally:
        link.close()


def test_grbl_framing_and_acks(peer):
    def reply(line):
        if line == b"\x18":
            return BANNER + b"[MSG:'$H'|'$X' to unlock]\r\n"
        return b"[MSG:chatter]\r\nok\r\n" if line.startswith(b"G1") else b"ok\r\n"

    p = peer(reply)
    picks = picks_for([{"label": "CAP", "center_cm": [5, 5]}])
    done, _ = _run("grbl", p.path, picks)
    assert [d.id for d in done] == ["p000"]
    lines = [x.decode() for x in p.lines]
    assert lines[:4] == ["\x18", "$H", "G21", "G90"]  # homing before anything else moves
    assert lines[4] == "G1 Z80 F3000" and lines[-1] == "G4 P0"
    assert "M3 S1000" in lines and "M5" in lines


def test_grbl_error_reply_aborts(peer):
    def reply(line):
        if line == b"\x18":
            return BANNER
        return b"error:22\r\n" if line.startswith(b"G1 X") else b"ok\r\n"

    p = peer(reply)
    with pytest.raises(ArmFault, match="error:22"):
        _run("grbl", p.path, picks_for([{"label": "CAP", "center_cm": [5, 5]}]))
    settle(p, b"\x18")
    i = next(k for k, x in enumerate(p.lines) if x.startswith(b"G1 X"))
    assert p.lines[i + 1 :] == [b"!", b"\x18"]  # abort, and nothing after the failing line


def test_grbl_unprompted_alarm_stops_before_next_command(peer):
    n = {"k": 0}

    def reply(line):
        if line == b"\x18":
            return BANNER
        n["k"] += 1
        return b"ok\r\nALARM:1\r\n" if n["k"] == 5 else b"ok\r\n"

    p = peer(reply)
    with pytest.raises(ArmFault, match="ALARM:1"):
        _run("grbl", p.path, picks_for([{"label": "CAP", "center_cm": [5, 5]}]))
    settle(p, b"\x18")
    # 5 commands answered, then the abort: the command after the alarm never left
    sent = [x for x in p.lines if x not in (b"\x18", b"!")]
    assert len(sent) == 5 and p.lines[-2:] == [b"!", b"\x18"]


def test_acl_framing_prompt_done(peer):
    def reply(line):
        text = line.decode()
        out = text.encode() + b"\r\n"  # the controller echoes
        if text.split()[:1] in (["HOME"], ["MOVED"], ["OPEN"], ["CLOSE"]):
            out += b"Done.\r\n"
        return out + b">"

    p = peer(reply, eol=b"\r")
    done, _ = _run("acl", p.path, picks_for([{"label": "RES", "center_cm": [10, 5]}]))
    assert len(done) == 1
    lines = [x.decode() for x in p.lines]
    assert lines[:3] == ["", "HOME", "DEFP P1"]
    assert "SETPVC P1 X -500" in lines and "MOVED P1" in lines and "CLOSE" in lines


def test_acl_error_and_silence(peer):
    def reply(line):
        if line == b"MOVED P1":
            return b"*** POSITION OUT OF RANGE\r\n>"
        return b"Done.\r\n>" if line == b"HOME" else b">"

    p = peer(reply, eol=b"\r")
    with pytest.raises(ArmFault, match="OUT OF RANGE"):
        _run("acl", p.path, picks_for([{"label": "RES", "center_cm": [10, 5]}]))
    settle(p, b"A")
    assert p.lines[-1] == b"A"

    p2 = peer(lambda line: b"Done.\r\n>" if line == b"HOME" else (b"" if line == b"CLOSE"
                                                                else b"Done.\r\n>"), eol=b"\r")
    with pytest.raises(ArmFault, match="timeout.*not retried"):
        _run("acl", p2.path, picks_for([{"label": "RES", "center_cm": [10, 5]}]))
    settle(p2, b"A")
    assert p2.lines.count(b"CLOSE") == 1 and p2.lines[-1] == b"A"


def test_uarm_matches_by_sequence(peer):
    state = {"polls": 0}

    def reply(line):
        n, _, cmd = line.decode().partition(" ")
        n = n.lstrip("#")
        out = b"@3 X1 Y2 Z3\n"  # unprompted report: ignored
        if cmd == "M2200":
            state["polls"] += 1
            moving = "V1" if state["polls"] % 2 else "V0"
            return out + f"$9998 ok V0\n${n} ok {moving}\n".encode()  # a stale n is ignored
        return out + f"${n} ok\n".encode()

    p = peer(reply)
    done, _ = _run("uarm", p.path, picks_for([{"label": "CAP", "center_cm": [5, 5]}]),
                   {"reply_s": 0.5})
    assert len(done) == 1
    cmds = [x.decode().split(" ", 1)[1] for x in p.lines]
    assert cmds[0] == "P2220" and cmds[1].startswith("G0 X200 Y0 Z150")
    assert "M2232 V1" in cmds and cmds.count("M2232 V0") == 2
    seqs = [int(x.decode().split()[0][1:]) for x in p.lines]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_uarm_error(peer):
    def reply(line):
        n, _, cmd = line.decode().partition(" ")
        n = n.lstrip("#")
        return f"${n} E22\n".encode() if cmd.startswith("G0 X-100") else f"${n} ok V0\n".encode()

    p = peer(reply)
    with pytest.raises(ArmFault, match="E22"):
        _run("uarm", p.path, picks_for([{"label": "CAP", "center_cm": [5, 5]}]), {"reply_s": 0.5})
    end = time.monotonic() + 1
    while time.monotonic() < end and not p.lines[-1].endswith(b"M2019"):
        time.sleep(0.01)
    assert p.lines[-1].endswith(b"M2019")


def test_journal_written(tmp_path, peer):
    p = peer(lambda line: BANNER if line == b"\x18" else b"ok\r\n")
    link = Link(open_port(p.path, 115200, "none"), tmp_path / "bytes.log")
    r = Runner(link, make_protocol("grbl", FAST["grbl"]), Journal(tmp_path / "j.jsonl"), HOME)
    r.connect()
    r.run_job("j", picks_for([{"label": "CAP", "center_cm": [5, 5]}]))
    link.close()
    text = (tmp_path / "j.jsonl").read_text()
    for s in ("planned", "sent", "acknowledged", "done"):
        assert f'"state": "{s}"' in text
    log = (tmp_path / "bytes.log").read_text().splitlines()
    assert any(" TX " in x and "G4 P0" in x for x in log) and any(" RX " in x for x in log)


def test_move_kinds_rejected():
    with pytest.raises(ValueError):
        make_protocol("grbl").steps(Move("x", "teleport"), [0, 0, 0])
