"""Shared test helpers: compose the project's Hydra configs as an entry point would."""

from __future__ import annotations

import contextlib
import copy
import functools
import os
import signal
import subprocess
import sys
from pathlib import Path

# Under pytest-xdist each worker is one core: torch's, OpenMP's and OpenCV's thread pools would
# each take every core again, and the workers' spinning threads then fight (a heatnet fixture
# took 60 s instead of 6). One thread per worker, set before any of them is imported, and
# inherited by the commands a test starts.
if os.environ.get("PYTEST_XDIST_WORKER"):
    for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                 "OPENCV_FOR_THREADS_NUM"):
        os.environ.setdefault(_var, "1")

# `make test` starts the `alone` part in the background, and a shell starts a background command
# with SIGINT ignored: Ctrl-C (or the Makefile's `kill -INT`) would then kill nothing, and a
# test's `finally` that kills the deploy it started would never run. Interruptible again here,
# for the tests and the commands they start.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from pickplace.cli import CONFIG_DIR

ROOT = Path(__file__).resolve().parent.parent
PARTSCOUNTER = ROOT.parent / "shared" / "data" / "partscounter"


def compose_cfg(name: str, overrides: list[str] | None = None) -> DictConfig:
    """The config `python -m ...` would run with these overrides (Hydra's Compose API): a copy
    of its first compose in this worker, so a test may change it."""
    return copy.deepcopy(_composed(name, tuple(overrides or []), os.getcwd()))


@functools.cache
def _composed(name: str, overrides: tuple[str, ...], cwd: str) -> DictConfig:
    """A quarter of the suite's composes repeat one (~0.13 s each; a copy is ~0.01 s). The
    configs do not change while the tests run; the working folder is part of what Hydra
    records (`hydra.runtime.cwd`), so it is part of the key. A compose that fails is not kept."""
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(name, overrides=list(overrides), return_hydra_config=True)


def run_module(module: str, *args: str, cwd: Path | None = None, timeout: float = 300,
               fresh: bool = False) -> subprocess.CompletedProcess:
    """Run `python -m module args...` as a user would; returns the CompletedProcess.

    In this process by default: the same `__main__` code, argv, exit code and printed lines,
    without the ~2 s a fresh interpreter pays to import torch, Hydra and OpenCV again (most of
    the suite's subprocesses were that). `fresh=True`, or PICKPLACE_TESTS_FRESH=1 for the whole
    suite, runs a real child process: for what only a process boundary shows (a timeout, an
    import that must not happen, a signal)."""
    if fresh or os.environ.get("PICKPLACE_TESTS_FRESH") == "1":
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd or ROOT, env=env,
                              capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
    return _in_process(module, list(args), Path(cwd or ROOT), timeout)


def _python_warning_filters() -> None:
    """The filters a fresh `python -m` starts with (not pytest's), so what it would print shows."""
    import warnings

    warnings.resetwarnings()
    for category in (ResourceWarning, ImportWarning, PendingDeprecationWarning,
                     DeprecationWarning):
        warnings.filterwarnings("ignore", category=category)
    warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
    # runpy's note that the module was imported before (by a test): it runs afresh all the same
    warnings.filterwarnings("ignore", "'pickplace", RuntimeWarning)


class _Late(BaseException):
    """The in-process run's timeout (SIGALRM), raised where the command stands: a BaseException,
    so no `except Exception` in the command swallows it."""


@contextlib.contextmanager
def _alarm(timeout: float):
    """Raise _Late after `timeout` s in the main thread (as subprocess.run's timeout ends a
    child); nothing where a signal cannot be had."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or not timeout:
        yield
        return

    def late(*_):
        raise _Late()

    old = signal.signal(signal.SIGALRM, late)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def _fds():
    """File descriptors 1 and 2 into temp files for the run: what a child process the command
    starts (the simulated controller, the generator's workers) or C code writes there lands in
    the result's stdout / stderr, as it would in a child's pipes."""
    import tempfile

    files = [tempfile.TemporaryFile(), tempfile.TemporaryFile()]
    saved = [os.dup(1), os.dup(2)]
    try:
        for fd, f in zip((1, 2), files, strict=True):
            os.dup2(f.fileno(), fd)
        yield files
    finally:
        for fd, old in zip((1, 2), saved, strict=True):
            os.dup2(old, fd)
            os.close(old)
        for f in files:  # read by then; left open, their collection later is a warning
            f.close()


def _in_process(module: str, args: list[str], cwd: Path,
                timeout: float) -> subprocess.CompletedProcess:
    import io
    import logging
    import runpy
    import traceback
    import warnings

    from hydra.core.global_hydra import GlobalHydra

    out, err = io.StringIO(), io.StringIO()
    argv, stdin, here, root = sys.argv, sys.stdin, Path.cwd(), logging.getLogger()
    handlers, level = list(root.handlers), root.level
    code, late = 0, False
    try:
        os.chdir(cwd)
        sys.argv = [module.rsplit(".", 1)[-1], *args]
        sys.stdin = io.StringIO("")  # as subprocess.run's child without a terminal: EOF
        GlobalHydra.instance().clear()  # as a fresh interpreter finds it
        with _fds() as raw, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings(record=True) as caught:
            _python_warning_filters()
            try:
                with _alarm(timeout):
                    runpy.run_module(module, run_name="__main__", alter_sys=True)
            except _Late:  # as subprocess.run says it, once this process is back in order
                late = True
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
                if isinstance(e.code, str):
                    print(e.code, file=sys.stderr)
            except Exception:  # what a real process would print on its way out
                traceback.print_exc()
                code = 1
            for w in caught:  # a warning a user would see is on stderr, as in a process
                err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno))
            for f, text in zip(raw, (out, err), strict=True):  # the children's and C's lines
                f.seek(0)
                text.write(f.read().decode(errors="replace"))
    finally:
        sys.argv, sys.stdin = argv, stdin
        os.chdir(here)
        GlobalHydra.instance().clear()
        for h in list(root.handlers):  # Hydra's job logging pointed these at `out`
            if h not in handlers:
                root.removeHandler(h)
        root.setLevel(level)
    if late:
        raise subprocess.TimeoutExpired([module, *args], timeout, out.getvalue(), err.getvalue())
    return subprocess.CompletedProcess([sys.executable, "-m", module, *args], code,
                                       out.getvalue(), err.getvalue())


def run_without_torch(module: str, *args: str, timeout: float = 180):
    """Run `python -m module args...` in a fresh interpreter that fails unless the command
    exits 0 without torch ever imported (the deployed path's promise); returns the
    CompletedProcess, whose stdout ends with NO_TORCH."""
    argv = [module.rsplit(".", 1)[-1], *args]
    code = (
        f"import sys, runpy; sys.argv = {argv!r}\n"
        f"try:\n    runpy.run_module({module!r}, run_name='__main__')\n"
        "except SystemExit as e:\n    assert not e.code, e.code\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\nprint('NO_TORCH')"
    )
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def tiny_export(root: Path, work: Path) -> Path:
    """A small MLP trained on `root`'s label boxes and exported: `work`/exp, for arm tests.
    Two classes only (no negatives): 300 steps are too few to learn a reject, and these tests
    are about the arm."""
    r = run_module("pickplace.train", f"data.root={root}", f"hydra.run.dir={work}/run",
                   f"cache_dir={work}/cache", "data.crops=labels", "data.negatives=false",
                   "optim.iters=300",
                   "optim.passes=1", "folds=2", "progress=false", "log_every=100")
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.export", f"run={work}/run", f"out={work}/exp")
    assert r.returncode == 0, r.stderr
    return work / "exp"


def built_once(tmp_path_factory, name: str, build) -> Path:
    """`build(folder)` run once per test session, the pytest-xdist workers' one included: the
    first worker to ask builds `name` under the run's shared temp root (under a lock, so the
    others wait for it rather than build it again); returns the folder. A build that raises
    leaves no mark, and the next to ask tries again. `make test` runs two sessions (the
    parallel part, and the `alone` one beside it) on one tree: PICKPLACE_TESTS_SHARED, a folder
    it makes for that one run, lets each reuse what the other built."""
    import fcntl

    temp = tmp_path_factory.getbasetemp()
    shared = temp.parent if os.environ.get("PYTEST_XDIST_WORKER") else temp
    if os.environ.get("PICKPLACE_TESTS_SHARED"):
        shared = Path(os.environ["PICKPLACE_TESTS_SHARED"])
    base = shared / name
    with open(shared / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (shared / f"{name}.done").is_file():
            build(base)
            (shared / f"{name}.done").touch()
    return base


def _build_small_export(base: Path) -> None:
    from pickplace.data.synth import SynthConfig, build, write

    cfg = SynthConfig(n_train=60, n_train_other=30, n_scenes=1, n_scene_objects=8,
                      touch_share=0.0, distractors_per_scene=2)
    root = write(cfg, build(cfg), base / "ds")
    r = run_module("pickplace.train", f"data.root={root}", f"hydra.run.dir={base}/run",
                   f"cache_dir={base}/cache", "hidden=12", "optim.iters=800", "optim.passes=1",
                   "folds=2", "progress=false", "log_every=200")
    assert r.returncode == 0, r.stderr
    r = run_module("pickplace.export", f"run={base}/run", f"out={base}/exp")
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="session")
def small_export(tmp_path_factory) -> Path:
    """A trained MLP export with its reject (OTHER photos in training), as `make demo` makes
    checkpoints/demo but small, and one scene of 8 parts and 2 distractors beside it
    (`exp/../ds/images/scenes/scene_000.jpg`): built once per session, for every worker.
    Tests only read it."""
    return built_once(tmp_path_factory, "small_export", _build_small_export) / "exp"


def _train_config(overrides: list[str]) -> dict:
    cfg = compose_cfg("train", overrides)
    return OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]),
                                  resolve=True)


def untrained_exports(base: Path) -> dict[str, Path]:
    """{"mlp": a classify export, "heatnet": a task=detect export} in `base`, both real (written
    by the export code) but untrained: for tests of what an export reads, not of its aim."""
    import torch

    from pickplace.models import MLP
    from pickplace.models.heatnet import HeatNet
    from pickplace.training import checkpoint
    from pickplace.training.export import export, export_checkpoint
    from pickplace.training.kfold import classify_arch

    torch.manual_seed(0)
    cfg = _train_config([])
    size, classes = int(cfg["preprocess"]["size"]), list(cfg["data"]["classes"])
    ck = {"task": "classify", "model": "mlp",
          "arch": classify_arch(OmegaConf.create(cfg), 5, size * size, len(classes)),
          "state_dict": MLP(size * size, 5, len(classes)).state_dict(),
          "hidden": 5, "input_size": size, "preprocess": dict(cfg["preprocess"]),
          "classes": classes, "thresholds": {c: 0.5 for c in classes}, "config": cfg,
          "metrics": {"cv_accuracy_mean": 0.5}}
    (base / "run").mkdir(parents=True)
    checkpoint.save(base / "run" / "model.pt", ck)  # the one writer, its format
    mlp = export(base / "run", base / "mlp")
    dcfg = _train_config(["task=detect", "model.channels=[4,8,8,8]", "model.blocks=0",
                          "model.other=false"])  # the two channels of this state_dict
    dk = {"state_dict": HeatNet(2, (4, 8, 8, 8), 0).state_dict(), "classes": ["CAP", "RES"],
          "config": dcfg, "px_per_cm": 20.0, "thresholds": {"CAP": 0.3, "RES": 0.3},
          "metrics": {"steps": 0, "held_out": None, "train_seconds": 0.0}}
    heat = export_checkpoint({**dk, "task": "detect"}, base / "run", base / "heatnet")
    return {"mlp": mlp, "heatnet": heat}


@pytest.fixture
def compose_config():
    return compose_cfg
