"""The one atomic writer: whole files and folders, readable modes, nothing left on failure."""

import os
import stat

import pytest

from pickplace.atomic import build_dir, write_file


def test_files_appear_whole_with_plain_modes(tmp_path):
    p = write_file(tmp_path / "a" / "x.txt", b"hello")
    assert p.read_bytes() == b"hello"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask
    write_file(p, lambda f: f.write(b"again"))
    assert p.read_bytes() == b"again" and os.listdir(p.parent) == ["x.txt"]


def test_a_failed_write_keeps_the_old_file(tmp_path):
    p = write_file(tmp_path / "x", b"old")

    def boom(f):
        f.write(b"partial")
        raise OSError("disk full")

    with pytest.raises(OSError):
        write_file(p, boom)
    assert p.read_bytes() == b"old" and os.listdir(tmp_path) == ["x"]


def test_folders_are_swapped_in_whole(tmp_path):
    target = tmp_path / "out"
    with build_dir(target) as d:
        (d / "f").write_text("1")
    assert (target / "f").read_text() == "1"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o777 & ~mask  # not tempfile's private 0700
    with pytest.raises(RuntimeError):
        with build_dir(target) as d:
            (d / "f").write_text("2")
            raise RuntimeError("stop")
    assert (target / "f").read_text() == "1" and sorted(os.listdir(tmp_path)) == ["out"]
