"""Every command checks that it can write its outputs before any work (pickplace/atomic.py
`cannot_write`, the schema's `Out` rules): an output under a file, or in a read-only folder, is one
line `<cmd>: error: <key>=...: cannot write there (<reason>)`, exit 2, and nothing is created."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from pickplace.atomic import cannot_write
from pickplace.schema import outputs
from tests.conftest import compose_cfg, run_module
from tests.test_config_checks import COMMANDS, _main

# (command, the overrides that aim one output at BAD, the key the line names). The inputs need
# not exist: the outputs are checked first, so a missing input would only show the order is wrong.
CASES = [
    ("train", ["hydra.run.dir=BAD/run"], "hydra.run.dir"),
    ("train", ["-m", "hidden=4,5", "hydra.sweep.dir=BAD/sweep"], "hydra.sweep.dir"),
    ("train", ["cache_dir=BAD/cache"], "cache_dir"),
    ("synth", ["out=BAD/ds"], "out"),
    ("extract", ["source=in", "out=BAD/x.jsonl"], "out"),
    ("predict", ["weights=w", "source=in", "out=BAD/x.jsonl"], "out"),
    ("evaluate", ["predictions=p.jsonl", "source=in", "out=BAD/eval"], "out"),
    ("evaluate", ["predictions=BAD/p.jsonl", "source=in"], "out"),  # out=null: BAD/p_eval
    ("export", ["run=r", "out=BAD/exp"], "out"),
    ("deploy", ["weights=w", "source=in", "out=BAD/dep"], "out"),
    ("calibrate", ["source=in.jpg", "out=BAD/cal.json"], "out"),
    ("preview", ["root=in", "out=BAD/prev"], "out"),
    ("gap", ["synth=in", "out=BAD/gap"], "out"),
]


@pytest.fixture
def read_only(tmp_path):
    """A folder nobody can write into: root ignores mode bits, so for root a read-only tmpfs."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)
        return
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                       capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f"root and no read-only mount here ({r.stderr.strip()})")
    yield ro
    subprocess.run(["umount", str(ro)], check=True)


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _walk(tmp_path, bad: str, monkeypatch, capfd, reason: str) -> None:
    before = _tree(tmp_path)
    wrong = []
    for command, args, key in CASES:
        args = [a.replace("BAD", bad) for a in args]
        code, err = _main(command, args, monkeypatch, capfd, tmp_path)
        lines = err.strip().splitlines()
        want = f"{COMMANDS[command][1]}: error: {key}="
        if code != 2 or len(lines) != 1 or not lines[0].startswith(want) \
                or f"cannot write there ({reason}" not in lines[0].replace(str(tmp_path) + "/", ""):
            wrong.append(f"{command} {' '.join(args)}: exit {code}: {err.strip()!r}")
    assert not wrong, "\n".join(wrong)
    assert _tree(tmp_path) == before  # nothing created, not even an empty folder


def test_an_output_under_a_file_is_one_line_for_every_command(tmp_path, monkeypatch, capfd):
    (tmp_path / "notadir.jpg").write_bytes(b"a file")
    _walk(tmp_path, "notadir.jpg/sub", monkeypatch, capfd, "notadir.jpg is a file, not a folder")


def test_an_output_in_a_read_only_folder_is_one_line_for_every_command(tmp_path, read_only,
                                                                       monkeypatch, capfd):
    why = "read-only file system" if os.geteuid() == 0 else "permission denied"
    _walk(tmp_path, "ro", monkeypatch, capfd, f"ro: {why}")


def test_the_real_process_says_it_in_one_line_and_creates_nothing(tmp_path):
    (tmp_path / "notadir.jpg").write_bytes(b"a file")
    r = run_module("pickplace.predict", "weights=w", "source=in", "out=notadir.jpg/x.jsonl",
                   "save_images=true", cwd=tmp_path, fresh=True)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("predict: error: out=notadir.jpg/x.jsonl: cannot write there "
                                "(notadir.jpg is a file, not a folder)")
    assert _tree(tmp_path) == ["notadir.jpg"]


def test_a_sibling_folder_blocked_by_a_file_is_named(tmp_path, monkeypatch, capfd):
    (tmp_path / "x_images").write_bytes(b"in the way")
    code, err = _main("predict", ["weights=w", "source=in", "out=x.jsonl", "save_images=true"],
                      monkeypatch, capfd, tmp_path)
    assert code == 2
    assert err.strip() == ("predict: error: out=x.jsonl: cannot write there "
                           "(x_images is a file, not a folder)")
    code, err = _main("predict", ["weights=w", "source=in", "out=x.jsonl"], monkeypatch, capfd,
                      tmp_path)  # without save_images the folder is not written: no complaint
    assert "cannot write" not in err


def test_cannot_write_reads_the_path_as_its_kind(tmp_path):
    (tmp_path / "f").write_text("x")
    (tmp_path / "d").mkdir()
    assert cannot_write(tmp_path / "new" / "deeper" / "x.json") is None
    assert cannot_write(tmp_path / "f") is None  # a file is replaced
    assert cannot_write(tmp_path / "d", "file") == "it is a folder"
    assert cannot_write(tmp_path / "f", "folder") == "it is a file, not a folder"
    assert cannot_write(tmp_path / "f", "swap") == "it is a file, not a folder"
    assert cannot_write(tmp_path / "d", "swap") is None
    assert cannot_write(tmp_path / "f" / "x", "folder") == f"{tmp_path}/f is a file, not a folder"
    assert not list((tmp_path / "d").iterdir()) and not (tmp_path / "new").exists()


def test_outputs_lists_what_each_command_writes():
    cfg = compose_cfg("extract", ["out=a/b.jsonl", "save_images=true", "debug=true"])
    assert [(k, p, kind) for k, _, p, kind in outputs("extract", cfg)] == [
        ("out", "a/b.jsonl", "file"), ("out", "a/b_images", "folder"),
        ("out", "a/b_debug", "folder")]
    cfg = compose_cfg("train", ["hydra.run.dir=r", "cache_dir=c"])
    assert {(k, p) for k, _, p, _ in outputs("train", cfg)} == {
        ("cache_dir", "c"), ("hydra.run.dir", "r")}
    assert outputs("train", compose_cfg("train", ["hydra.sweep.dir=s", "cache_dir=null"]),
                   multirun=True)[-1][:3] == ("hydra.sweep.dir", "s", "s")
    # a command whose Hydra folder is '.' with no .hydra record makes no folder of its own
    assert [k for k, *_ in outputs("predict", compose_cfg("predict"))] == ["out"]
