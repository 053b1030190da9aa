"""The base install as the robot PC gets it (the wheel, no extras, in a fresh venv): its size,
what it leaves out, and `pickplace predict`'s start-up there beside the full install's.

    .venv/bin/python benchmarks/lean_install.py [--weights checkpoints/demo] [--starts 7]
        [--out experiments/results/lean_install.md]

Start-up is timed two ways on one frame: from spawning the process to its exit (imports,
composing the config, loading the export, the frame, writing the JSONL), and as the command
prints it ("first result N s after start": from the command's start, its config composed, to
the frame's detections). The two installs alternate, so a busy moment hits both. Beside them,
the floor: a Python in the base venv that only imports the deployed path's libraries. The venv is
built in a temp folder and removed; tests/test_lean_install.py builds it the same way (`build`).
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import ROOT, shown, table, write

# What the base install must leave out: the training stack, the physics sim and their helpers.
LEFT_OUT = ("torch", "torchvision", "tensorboard", "matplotlib", "scipy", "onnx", "pybullet")


def _run(*args, cwd: Path | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def build(base: Path) -> Path:
    """The wheel, then a venv with it and its dependencies; returns the venv. Built with this
    venv's setuptools (no isolated build env to install) and this venv's pip (`pip --python`:
    the new venv needs no pip of its own): ~10 s less than the user's `pip install`, which
    installs the same."""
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
             wheel)
    assert r.returncode == 0, r.stderr
    return venv


def size_mb(venv: Path) -> int:
    """The venv on disk, with this venv's pip standing in for the pip a user's venv has of its
    own (this one was installed into from outside): the user's figure within a few MB."""
    import pip

    dirs = (venv, Path(pip.__file__).parent)
    return sum(int(_run("du", "-sm", d).stdout.split()[0]) for d in dirs)


def present(venv: Path, work: Path) -> list[str]:
    """Those of LEFT_OUT the venv's Python can import."""
    code = f"import importlib.util as u; print(*[m for m in {LEFT_OUT!r} if u.find_spec(m)])"
    r = _run(venv / "bin" / "python", "-c", code, cwd=work)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


# What any start of the deployed path pays before its first line runs: its libraries' imports.
FLOORS = {"OpenCV, numpy and onnxruntime": "cv2, numpy, onnxruntime",
          "those, Hydra and omegaconf": "cv2, numpy, onnxruntime, hydra, omegaconf"}


def imports(venv: Path, mods: str, work: Path) -> float:
    """Seconds from spawning the venv's Python to its exit, having imported `mods`."""
    t0 = time.perf_counter()
    r = _run(venv / "bin" / "python", "-c", f"import {mods}", cwd=work)
    assert r.returncode == 0, r.stderr
    return time.perf_counter() - t0


def start(cmd: list, work: Path) -> tuple[float, float]:
    """(spawn to exit, the printed first result after start), in s, of one predict."""
    t0 = time.perf_counter()
    r = _run(*cmd, cwd=work)
    wall = time.perf_counter() - t0
    m = re.search(r"first result (\d+\.\d+) s after start", r.stdout + r.stderr)
    if r.returncode or not m:
        sys.exit(f"lean_install: {' '.join(map(str, cmd))} failed:\n{r.stderr[-2000:]}")
    return wall, float(m.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=Path, default=ROOT / "checkpoints" / "demo")
    ap.add_argument("--source", type=Path,
                    default=ROOT / "data" / "synthetic" / "images" / "scenes" / "scene_000.jpg")
    ap.add_argument("--starts", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "experiments/results/lean_install.md")
    args = ap.parse_args()
    for p in (args.weights / "model.onnx", args.source):
        if not p.is_file():
            sys.exit(f"lean_install: {p} not found (make demo makes it)")
    with tempfile.TemporaryDirectory(prefix="pickplace-lean-") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        venv = build(tmp)
        print(f"built the base install in {time.perf_counter() - t0:.0f} s")
        work = tmp / "work"  # outside the repo: the configs come from the package
        work.mkdir()
        mb, there = size_mb(venv), present(venv, work)
        print(f"base venv {mb} MB; of {', '.join(LEFT_OUT)}: {', '.join(there) or 'none'}")
        opts = [f"weights={args.weights.resolve()}", f"source={args.source.resolve()}"]
        cmds = {"base install": [venv / "bin" / "pickplace", "predict", *opts],
                "full install (.venv)": [ROOT / ".venv" / "bin" / "pickplace", "predict", *opts]}
        times: dict[str, list] = {k: [] for k in [*cmds, *FLOORS]}
        for i in range(args.starts + 1):  # the first of each warms the disk cache: not counted
            for name, cmd in cmds.items():
                t = start([*cmd, f"out={work}/{i}.jsonl"], work)
                if i:
                    times[name].append(t)
            for name, mods in FLOORS.items():
                t = imports(venv, mods, work)
                if i:
                    times[name].append(t)
    floors = {name: statistics.median(times.pop(name)) for name in FLOORS}
    for name, t in floors.items():
        print(f"{name}: {t:.2f} s")
    rows = []
    for name, ts in times.items():
        wall = statistics.median(t[0] for t in ts)
        first = statistics.median(t[1] for t in ts)
        print(f"{name}: spawn to exit {wall:.2f} s, first result {first:.2f} s after start")
        rows.append(f"| {name} | {wall:.2f} s | {first:.2f} s |")
    cap = (f".venv/bin/python benchmarks/lean_install.py --weights {shown(args.weights)} "
           f"--source {shown(args.source)} --starts {args.starts}` (`pickplace predict` on that "
           "frame, each install's median, the two alternating; the full install is this "
           "checkout's .venv")
    text = table(f"`{cap}):", ["install", "spawn to exit", "first result after start"], rows,
                 f"\nThe base venv: {mb} MB, without "
                 f"{', '.join(m for m in LEFT_OUT if m not in there)}"
                 + (f"; but with {', '.join(there)}" if there else "") + ". In it, from spawn "
                 "to exit, a Python that only imports "
                 + "; ".join(f"{name}: {t:.2f} s" for name, t in floors.items()) + ".\n")
    write(args.out, text)


if __name__ == "__main__":
    main()
