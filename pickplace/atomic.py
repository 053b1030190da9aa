"""Nothing half-written: files and folders appear whole, by rename, or not at all.

Temp files and folders from `tempfile` are private (0600 / 0700); what we publish gets the modes
a plain `open()` / `mkdir()` would give under the user's umask, so other users can read results.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_file(path: str | Path, write: Callable[[BinaryIO], object] | bytes) -> Path:
    """Write `path` via a temp file beside it; `write` is bytes or a function of the open file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            if isinstance(write, bytes | bytearray):
                f.write(write)
            else:
                write(f)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextmanager
def build_dir(target: str | Path) -> Iterator[Path]:
    """Yield a temp folder beside `target`; on success it replaces `target` whole.

    On any failure the temp folder is removed and `target` stays as it was (old or absent).
    """
    target = Path(target).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        old = None
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            target.rename(old)
        tmp.rename(target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def cannot_write(path: str | Path, kind: str = "file") -> str | None:
    """Why `path` cannot be written, or None; looks only, creates nothing.

    `kind`: "file" (written by rename beside itself: its folder must take a new entry), "folder"
    (files are written inside it) or "swap" (a folder built beside itself and renamed into place,
    as `build_dir` does). Folders that do not exist yet are fine when the nearest one that does
    exists as a folder and can take a new entry. Root may write where the mode bits say no, so
    `os.access` (which knows that, and knows a read-only file system) decides, not the bits.
    """
    p = Path(path).expanduser()
    if p.exists() or p.is_symlink():
        if kind == "file" and p.is_dir():
            return "it is a folder"
        if kind != "file" and not p.is_dir():
            return "it is a file, not a folder"
        if kind == "folder":
            return None if os.access(p, os.W_OK | os.X_OK) else _denied(p)
        if kind == "file" and not os.access(p, os.W_OK):
            return _denied(p)
    a = p.parent
    while not (a.exists() or a.is_symlink()) and a != a.parent:
        a = a.parent
    if not a.is_dir():
        return f"{a} is a file, not a folder"
    if not os.access(a, os.W_OK | os.X_OK):
        return _denied(a)
    return None


def _denied(p: Path) -> str:
    import errno

    try:  # a read-only file system says so; anything else is a permission
        ro = bool(os.statvfs(p).f_flag & os.ST_RDONLY)
    except OSError:
        ro = False
    return f"{p}: " + os.strerror(errno.EROFS if ro else errno.EACCES).lower()
