"""The base install as the robot PC gets it: the wheel, no extras, in a fresh venv, run from a
folder outside the repo. No torch, under 500 MB, and the deployed path (predict, deploy on the
simulated arm) gives on an export exactly what the full install gives."""

from __future__ import annotations

import json
import select
import subprocess
import sys
import urllib.request
from pathlib import Path

import cv2
import pytest

from tests.conftest import ROOT, built_once, run_module


def _benchmark():
    """benchmarks/lean_install.py as a module (the build, and the measures it reports), loaded
    by path: putting benchmarks/ on sys.path would shadow names for the whole worker."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("lean_install", ROOT / "benchmarks" /
                                                  "lean_install.py")
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(ROOT / "benchmarks"))  # its own `from results import ...`, only now
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return mod


lean_install = _benchmark()

LIMIT_MB = 500  # the robot PC's venv at most (the full one is ~6.5 GB)


def _run(*args, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def lean(tmp_path_factory) -> dict:
    """The wheel with no extras in a fresh venv (benchmarks/lean_install.py's `build`, which
    measures it), built once per test session: under pytest-xdist the workers share one (two
    `pip wheel` of one source tree at once collide)."""
    base = built_once(tmp_path_factory, "lean", lean_install.build)
    work = tmp_path_factory.mktemp("lean_work")  # outside the repo: configs from the package
    return {"venv": base / "venv", "bin": base / "venv" / "bin" / "pickplace", "work": work}


def test_the_base_install_is_small_and_has_no_torch(lean):
    assert lean_install.present(lean["venv"], lean["work"]) == []
    r = _run(lean["venv"] / "bin" / "python", "-c", "import pickplace; print(pickplace.CONFIG_DIR)",
             cwd=lean["work"])
    assert r.returncode == 0, r.stderr
    config_dir = r.stdout.strip()
    assert "site-packages" in config_dir and (Path(config_dir) / "predict.yaml").is_file()
    mb = lean_install.size_mb(lean["venv"])
    assert mb <= LIMIT_MB, f"the base venv is {mb} MB"


def _detections(path: Path) -> list:
    return [json.loads(line)["detections"] for line in path.read_text().splitlines()]


def test_predict_gives_what_the_full_install_gives(lean, small_export, tmp_path):
    scene = small_export.parent / "ds" / "images" / "scenes" / "scene_000.jpg"
    args = [f"weights={small_export}", f"source={scene}"]
    r = _run(lean["bin"], "predict", *args, f"out={tmp_path}/lean.jsonl", cwd=lean["work"])
    assert r.returncode == 0, r.stderr
    assert "first result" in r.stderr + r.stdout
    full = run_module("pickplace.predict", *args, f"out={tmp_path}/full.jsonl")
    assert full.returncode == 0, full.stderr
    got, want = _detections(tmp_path / "lean.jsonl"), _detections(tmp_path / "full.jsonl")
    assert len(got[0]) >= 8 and got == want


def test_deploy_on_the_sim_gives_what_the_full_install_gives(lean, small_export, tmp_path):
    scene = small_export.parent / "ds" / "images" / "scenes" / "scene_000.jpg"
    args = [f"weights={small_export}", f"source={scene}", "arm=sim"]
    r = _run(lean["bin"], "deploy", *args, f"out={tmp_path}/lean", cwd=lean["work"])
    assert r.returncode == 0, r.stderr
    full = run_module("pickplace.deploy", *args, f"out={tmp_path}/full")
    assert full.returncode == 0, full.stderr
    got, want = (json.loads((tmp_path / o / "summary.json").read_text()) for o in ("lean", "full"))
    for s in (got, want):  # the one timing in it; everything else is the arm's doing
        s.pop("first_command_ms_median"), s.pop("line")
    assert got == want and got["sim_present"] == 8 and sum(got["picks_by_label"].values()) >= 4
    assert " TX " in (tmp_path / "lean" / "bytes.log").read_text()


def test_calibrate_and_the_studio_run_there(lean, small_export):
    """The rest of the deployed path: calibrate prints a marker sheet, the studio serves its
    frames page over a dataset (no torch to import: the venv has none)."""
    r = _run(lean["bin"], "calibrate", "print=sheet.png", cwd=lean["work"])
    assert r.returncode == 0 and cv2.imread(str(lean["work"] / "sheet.png")) is not None, r.stderr
    root = small_export.parent / "ds"
    p = subprocess.Popen([lean["bin"], "studio", "data=yolo", f"data.root={root}", "port=0"],
                         cwd=lean["work"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        ready, _, _ = select.select([p.stdout], [], [], 60)  # its line once it listens
        line = p.stdout.readline() if ready else ""
        if not line.startswith(f"studio: {root} ("):
            p.terminate()
            pytest.fail(f"no studio line: {line!r}; stderr: {p.communicate(timeout=30)[1]}")
        url = line.split(" at ")[1].strip()
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
    finally:
        p.terminate()
        p.wait(30)


@pytest.mark.parametrize(("args", "extra", "missing"), [
    (["train", "model=mlp"], "train", "torch"),
    (["deploy", "arm=sim", "arm.world=physics", "source=x.jpg"], "sim", "pybullet"),
])
def test_what_needs_an_extra_says_which_in_one_line(lean, args, extra, missing):
    r = _run(lean["bin"], *args, cwd=lean["work"])
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line
    assert missing in line and f"pip install 'pickplace[{extra}]'" in line


@pytest.mark.parametrize(("module", "prog"), [("pickplace.train", "train"),
                                            ("pickplace.export", "export")])
def test_python_m_of_a_mode_that_needs_torch_is_one_line_too(lean, module, prog):
    r = _run(lean["venv"] / "bin" / "python", "-m", module, cwd=lean["work"])
    assert r.returncode == 2 and r.stderr == (
        f"{prog}: error: needs torch, which the base install leaves out: "
        "pip install 'pickplace[train]'\n"), r.stderr


def test_an_unknown_mode_is_one_line(lean):
    r = _run(lean["bin"], "trian", cwd=lean["work"])
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "unknown mode 'trian'" in r.stderr and "train" in r.stderr
