"""The bad-input table of docs/bad-input.md, run row by row as printed: each command in a fresh
folder laid out as the table says (`notadir.jpg` a file, `ro/` a folder nobody may write, ...),
its exit status and its stderr compared with the row, character for character. A row with exit 2
must also leave that folder exactly as it was: nothing written, nothing renamed."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import ROOT, run_module, untrained_exports

START, END = "<!-- bad-input table -->", "<!-- end of the bad-input table -->"


def rows() -> list[tuple[str, str, int, str]]:
    """(case, command, exit status, stderr) of each row of the docs' table."""
    text = (ROOT / "docs" / "bad-input.md").read_text()
    body = text[text.index(START) + len(START):text.index(END)]
    out = []
    for line in body.strip().splitlines()[2:]:  # past the header and its rule
        case, cmd, code, err = (c.strip() for c in line.strip().strip("|").split(" | "))
        out.append((case, cmd.strip("`"), int(code), err.strip("`").replace("\\|", "|")))
    return out


@pytest.fixture(scope="module")
def stock(tmp_path_factory):
    """What every row's folder is made from: a small dataset, and an MLP and a heatnet export
    (real, untrained: these rows are about what is said, not about aim)."""
    base = tmp_path_factory.mktemp("stock")
    cfg = SynthConfig(n_train=24, n_train_other=0, n_scenes=2, n_scene_objects=8,
                      touch_share=0.0, distractors_per_scene=0)
    write(cfg, build(cfg), base / "data" / "small")
    untrained_exports(base / "work")
    return base


def _desk(stock: Path, where: Path) -> Path:
    """The folder a row runs in; the docs' table says what each name in it is."""
    where.mkdir()
    shutil.copytree(stock / "data" / "small", where / "data" / "small")
    shutil.copytree(stock / "work" / "mlp", where / "exp")
    shutil.copytree(stock / "work" / "heatnet", where / "heat")
    (where / "notadir.jpg").write_bytes(b"a file, not a folder")
    (where / "bad.jpg").write_bytes(b"\xff\xd8 not really a JPEG")
    (where / "notjson.json").write_text("{'objects': this is not JSON")
    frames = where / "frames"  # a good scene, a corrupt one, another good one
    frames.mkdir()
    scenes = sorted((where / "data" / "small" / "images" / "scenes").iterdir())
    shutil.copy(scenes[0], frames / "a.jpg")
    (frames / "b.jpg").write_bytes(b"\xff\xd8 torn")
    shutil.copy(scenes[1], frames / "c.jpg")
    meta = json.loads((where / "data" / "small" / "meta" / "scenes.json").read_text())
    im = meta["images"][0]  # what extract writes: boxes, no labels
    dets = [{"label": None, "score": None, "bbox": o["bbox"], "center_px": o["center_px"],
             "center_cm": o["center_cm"]} for o in im["objects"]]
    rec = {"image": str(scenes[0]), "width": im["width"], "height": im["height"]}
    (where / "unlabelled.jsonl").write_text(json.dumps({**rec, "detections": dets}) + "\n")
    for d, o in zip(dets, im["objects"], strict=True):  # what predict writes: labelled
        d.update(label=o["label"], score=1.0)
    (where / "labelled.jsonl").write_text(json.dumps({**rec, "detections": dets}) + "\n")
    (where / "ro").mkdir()
    return where


def _tree(root: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(root.rglob("*")) if "data/cache" not in str(p)}


def _run(stock: Path, base: Path, k: int, cmd: str, fresh: bool = False) -> tuple[int, str, bool]:
    where = _desk(stock, base / f"row{k}")
    ro = where / "ro"
    root = os.geteuid() == 0  # root writes past mode bits: a read-only file system stops it
    if root:
        subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                       check=True)
    else:
        ro.chmod(0o555)
    try:
        before = _tree(where)
        python, flag, module, *args = shlex.split(cmd)
        assert (python, flag) == ("python", "-m"), cmd  # every row is a `python -m` command
        r = run_module(module, *args, cwd=where, fresh=fresh)
        err = r.stderr.strip()
        if root:
            err = err.replace("ro: read-only file system", "ro: permission denied")
        return r.returncode, err, _tree(where) == before
    finally:
        subprocess.run(["umount", str(ro)], check=False) if root else ro.chmod(0o755)


def test_the_table_has_every_case():
    assert len(rows()) >= 20
    assert all(code in (0, 2) for _, _, code, _ in rows())


def _can_mount(where: Path) -> bool:
    where.mkdir()
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(where)],
                        capture_output=True).returncode == 0
    if ok:
        subprocess.run(["umount", str(where)], check=True)
    return ok


def test_every_row_of_the_readme_table_says_what_it_prints(stock, tmp_path):
    if os.geteuid() == 0 and not _can_mount(tmp_path / "probe"):
        pytest.skip("root without mount: no read-only folder to be had")
    table = rows()
    got = [_run(stock, tmp_path, k, cmd) for k, (_, cmd, _, _) in enumerate(table)]
    wrong = []
    for (case, cmd, code, want), (rc, err, same) in zip(table, got, strict=True):
        if rc != code or err != want:
            wrong.append(f"{case}: `{cmd}`\n  want {code} {want!r}\n  got  {rc} {err!r}")
        elif code == 2 and not same:
            wrong.append(f"{case}: `{cmd}` exited 2 but changed its folder")
        elif "Traceback" in err:
            wrong.append(f"{case}: a traceback")
    assert not wrong, "\n".join(wrong)


def test_the_harness_reads_the_real_stderr(stock, tmp_path):
    """The rows run in this process (tests/conftest.py run_module); these run as real processes,
    one row of each kind of command, so what a user's terminal gets is checked too."""
    rc, err, _ = _run(stock, tmp_path, 0, "python -m pickplace.train hidden=-5", fresh=True)
    assert rc == 2 and re.fullmatch(r"train: error: hidden=-5: expected an integer >= 1", err)
    table, seen = rows(), set()
    for k, (case, cmd, code, want) in enumerate(table):
        module = cmd.split()[2]
        if module in seen or module == "pickplace.train":
            continue
        seen.add(module)
        assert _run(stock, tmp_path, 100 + k, cmd, fresh=True)[:2] == (code, want), case
    assert len(seen) >= 6
