"""The base install as the robot PC gets it: the wheel, no extras, in a fresh venv, run from a
folder outside the repo. No torch, under 500 MB, and the deployed path (predict, deploy on the
simulated arm) gives on an export exactly what the full install gives."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT, built_once, run_module

LIMIT_MB = 500  # issue 25's target for the robot PC's venv (the full one is ~6.5 GB)
LEFT_OUT = ("torch", "torchvision", "tensorboard", "matplotlib", "scipy", "onnx", "pybullet")


def _run(*args, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def lean(tmp_path_factory) -> dict:
    """The wheel with no extras in a fresh venv, built once per test session: under pytest-xdist
    the workers share one (two `pip wheel` of one source tree at once collide)."""
    base = built_once(tmp_path_factory, "lean", _build)
    work = tmp_path_factory.mktemp("lean_work")  # outside the repo: configs from the package
    return {"venv": base / "venv", "bin": base / "venv" / "bin" / "pickplace", "work": work}


def _build(base: Path) -> None:
    """The wheel, then a venv with it and its dependencies. Built with this venv's setuptools
    (no isolated build env to install) and this venv's pip (`pip --python`: the new venv needs
    no pip of its own): ~10 s less than the user's `pip install`, which installs the same."""
    import importlib.util

    reuse = (["--no-build-isolation", "--check-build-dependencies"]  # setuptools>=68 still
             if importlib.util.find_spec("setuptools") else [])
    r = _run(sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *reuse, "-w",
             base / "wheel", ROOT)
    assert r.returncode == 0, r.stderr
    (wheel,) = (base / "wheel").glob("pickplace-*.whl")
    venv = base / "venv"
    r = _run(sys.executable, "-m", "venv", "--without-pip", venv)
    assert r.returncode == 0, r.stderr
    r = _run(sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "-q",
             wheel, timeout=600)
    assert r.returncode == 0, r.stderr


def test_the_base_install_is_small_and_has_no_torch(lean):
    py = lean["venv"] / "bin" / "python"
    code = ("import importlib.util as u, pickplace; "
            f"print([m for m in {LEFT_OUT!r} if u.find_spec(m)]); print(pickplace.CONFIG_DIR)")
    r = _run(py, "-c", code, cwd=lean["work"])
    assert r.returncode == 0, r.stderr
    present, config_dir = r.stdout.splitlines()
    assert present == "[]"
    assert "site-packages" in config_dir and (Path(config_dir) / "predict.yaml").is_file()
    # A user's venv has a pip of its own too (this one was installed into from outside): this
    # venv's pip stands in for it, so the figure is the user's within a few MB.
    import pip

    mb = sum(int(_run("du", "-sm", d).stdout.split()[0])
             for d in (lean["venv"], Path(pip.__file__).parent))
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
