"""Shared plumbing for the Hydra entry points: where configs live and one-line user errors.

A user mistake (an unknown option, a bad value, a missing file) must end in one line naming the
culprit and a non-zero exit, never a traceback; a bug in our code still shows its traceback.
"""

from __future__ import annotations

import functools
import itertools
import math
import sys
from collections.abc import Callable
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf, read_write

from pickplace import CONFIG_DIR  # entry points and tests import it from here
from pickplace.errors import ConfigError, UserError, missing_extra  # UserError: old scripts
from pickplace.schema import check, check_outputs


def fail(prog: str, message: str) -> None:
    """Print `prog: error: message` (first line only) and exit 2."""
    first = str(message).strip().splitlines()[0] if str(message).strip() else "failed"
    print(f"{prog}: error: {first}", file=sys.stderr)
    raise SystemExit(2)


# Flags after which Hydra prints something, or reads other configs, instead of running the task.
_NOT_A_RUN = ("help", "hydra_help", "cfg", "info", "shell_completion", "config_path", "config_name",
              "config_dir", "experimental_rerun", "resolve")
SWEEP_FULL = 64  # a sweep of more jobs checks each swept value once, not every combination


def _hydra_args(argv: list[str]):
    """Hydra's own reading of the command line, or None when it is not a plain run or sweep."""
    import contextlib
    import io

    from hydra._internal.utils import get_args_parser

    try:
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            ns = get_args_parser().parse_args(argv)
    except SystemExit:  # a flag Hydra itself will report (or --version)
        return None
    return None if any(getattr(ns, k, None) for k in _NOT_A_RUN) else ns


def sweep_jobs(overrides: list[str], loader=None) -> list[list[str]]:
    """The overrides of each job Hydra's basic sweeper would run for `-m overrides`.

    Every combination, as the sweeper makes them; past SWEEP_FULL jobs, the first combination
    and each other swept value once in it (each value is still checked, in fewer composes).
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    axes: dict[str, list[str]] = {}
    for o in OverridesParser.create(config_loader=loader).parse_overrides(overrides):
        key = o.get_key_element()
        if o.is_sweep_override():
            if not o.is_discrete_sweep():
                raise ValueError(f"{o.input_line}: the basic sweeper takes lists and ranges")
            axes[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        else:
            axes[key] = [f"{key}={o.get_value_element_as_str()}"]
    lists = list(axes.values())
    if math.prod(len(v) for v in lists) <= SWEEP_FULL:
        return [list(job) for job in itertools.product(*lists)]
    first = [v[0] for v in lists]
    return [first] + [first[:i] + [x] + first[i + 1:] for i, v in enumerate(lists) for x in v[1:]]


def _compose_problem(e: Exception, overrides: list[str]) -> str:
    msg = " ".join(str(e).split()).split(" Config search path")[0]
    key = next((o.split("=")[0] for o in overrides if o.split("=")[0].lstrip("+~") in msg), None)
    return f"invalid option {key!r}: {msg}" if key else msg


def _split_groups(job: list[str]) -> tuple[list[str], list[str]]:
    """A job's overrides that need composing (a group, a folder of configs/; `+` / `~`; Hydra's
    own `hydra...` keys) and the plain `key=value` ones that can be set on a composed config."""
    groups, values = [], []
    for o in job:
        key = o.split("=", 1)[0]
        plain = "=" in o and not key.startswith(("+", "~", "hydra"))
        (values if plain and not (Path(CONFIG_DIR) / key).is_dir() else groups).append(o)
    return groups, values


def _with_values(base: DictConfig | None, values: list[str]) -> DictConfig | None:
    """`base` (a sweep job's groups, composed once) with its plain overrides set, as Hydra would
    set them; None where that cannot be done here (then the job is composed in full)."""
    if base is None:
        return None
    from hydra.core.override_parser.overrides_parser import OverridesParser

    cfg = base.copy()
    for o in OverridesParser.create().parse_overrides(values):
        key = o.key_or_group
        if OmegaConf.select(cfg, key, default="<absent>") == "<absent>":
            return None  # Hydra would refuse it: let compose say so
        OmegaConf.update(cfg, key, o.value(), merge=False)
    return cfg


def _precheck(config_name: str, argv: list[str]) -> str | None:
    """Compose the config of each job the command line asks for and check its values.

    Returns the first problem as one line (Hydra's complaint about an override, or the first
    key out of its range, see pickplace/schema/), or None. A `-m` sweep is expanded first, so
    a bad value in any of its jobs stops it before the first job starts.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    ns = _hydra_args(argv)
    if ns is None:
        return None
    sweeper = [o.split("=", 1)[1] for o in ns.overrides if o.startswith("hydra/sweeper=")]
    if ns.multirun and set(sweeper) - {"basic"}:
        return None  # another sweeper reads the overrides its own way: each job checks itself
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            loader = GlobalHydra.instance().config_loader()
            try:
                jobs = sweep_jobs(ns.overrides, loader) if ns.multirun else [ns.overrides]
                params = None
                if ns.multirun:  # the basic sweeper puts the config's sweeper params first
                    first = compose(config_name, overrides=jobs[0], return_hydra_config=True)
                    params = first.hydra.sweeper.get("params")
                if params:
                    line = [f"{k}={v}" for k, v in params.items()] + ns.overrides
                    jobs = sweep_jobs(line, loader)
            except Exception as e:  # Hydra's grammar, sweep and composition errors
                return _compose_problem(e, ns.overrides)
            composed: dict[tuple[str, ...], DictConfig] = {}
            for job in jobs:
                groups, values = _split_groups(job)
                try:
                    cfg = None
                    if len(jobs) > 1:  # a sweep: compose each choice of groups once
                        key = tuple(groups)
                        if key not in composed:
                            composed[key] = compose(config_name, overrides=groups,
                                                    return_hydra_config=True)
                        cfg = _with_values(composed[key], values)
                    if cfg is None:
                        cfg = compose(config_name, overrides=job, return_hydra_config=True)
                except Exception as e:  # Hydra raises several types; all mean one thing here
                    return _compose_problem(e, job)
                try:
                    check(config_name, cfg)
                    check_outputs(config_name, cfg, bool(ns.multirun))
                except ConfigError as e:
                    return str(e)
                _note_existing(cfg, bool(ns.multirun))
    finally:
        GlobalHydra.instance().clear()
    return None


_EXISTING: set[Path] = set()  # the nearest folders above Hydra's run folders that existed


def _note_existing(cfg: DictConfig, multirun: bool) -> None:
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    where = OmegaConf.select(cfg, key, default=None)
    if where is not None:
        a = Path(str(where)).absolute()
        while not a.exists() and a != a.parent:
            a = a.parent
        _EXISTING.add(a)


def _drop_empty_run_dir() -> None:
    """After a user error, remove the run folder Hydra made for this job when it holds nothing
    but Hydra's own record (`.hydra/`): a failed start leaves no run behind. A folder that
    holds anything else (an earlier run's results) is left alone."""
    import shutil

    from hydra.core.hydra_config import HydraConfig

    try:
        hc = HydraConfig.get()
    except ValueError:
        return
    run = Path(hc.runtime.output_dir)
    sub = hc.output_subdir
    if not sub or run.resolve() == Path.cwd().resolve() or not run.is_dir():
        return
    if {p.name for p in run.iterdir()} > {sub}:
        return
    shutil.rmtree(run, ignore_errors=True)
    up = run.absolute().parent
    if hc.mode is not None and hc.mode.name == "MULTIRUN" and up.is_dir() and \
            {p.name for p in up.iterdir()} <= {"multirun.yaml"}:
        shutil.rmtree(up, ignore_errors=True)  # a sweep folder with only Hydra's record
        up = up.parent
    while up not in _EXISTING and up not in (up.parent, Path.cwd()) and up.is_dir() \
            and not any(up.iterdir()):
        up.rmdir()  # the empty folders Hydra made above it (none that were there before)
        up = up.parent


def _other_rank() -> bool:
    """A torchrun process but the first (rank 0 writes the run folder)."""
    import os

    return int(os.environ.get("WORLD_SIZE", "1")) > 1 and int(os.environ.get("RANK", "0")) != 0


def _scratch_for_other_ranks() -> None:
    """Under torchrun only rank 0 writes the run folder: the other ranks get a scratch folder,
    removed at exit, so a `${now:...}` that ticks between the ranks' starts leaves no stray run."""
    import atexit
    import shutil
    import tempfile

    if not _other_rank():
        return
    d = tempfile.mkdtemp(prefix="pickplace-rank")
    atexit.register(shutil.rmtree, d, True)
    keep = [a for a in sys.argv[1:] if not a.startswith(("hydra.run.dir=", "hydra.output_subdir="))]
    sys.argv[1:] = [*keep, f"hydra.run.dir={d}", "hydra.output_subdir=null"]


def hydra_main(config_name: str, task: Callable[[DictConfig], object], prog: str) -> None:
    """Run `task` as a Hydra app whose user errors come out as one line.

    Hydra reports a bad override over several lines; composing first lets us say it in one, and
    checking the composed values (pickplace/schema/) stops a bad value before Hydra makes a
    run folder. A plain run is composed once and run as Hydra's main runs it (`_run_once`);
    Hydra's main itself runs the rest. A `-m` sweep is checked job by job before its first job
    starts. Each job checks its config again before its task (flags such as `--config-dir` skip
    the first check).
    """
    @hydra.main(config_path=CONFIG_DIR, config_name=config_name, version_base="1.3")
    def _run(cfg: DictConfig, checked: bool = False):
        try:
            if not checked:  # `_run_once` checked this very config before Hydra's folder
                check(config_name, cfg)
            check_outputs(config_name, cfg)  # Hydra's own folder exists by now: the rest
            return task(cfg)
        except (UserError, FileNotFoundError, PermissionError) as e:
            _drop_empty_run_dir()
            fail(prog, str(e))
        except ModuleNotFoundError as e:  # a lazy import of what an extra brings (plots...)
            if missing_extra(e) is None:
                raise
            _drop_empty_run_dir()
            fail(prog, missing_extra(e))

    if _run_once(config_name, _run, prog):
        return
    problem = _precheck(config_name, sys.argv[1:])
    if problem:
        fail(prog, problem)
    _scratch_for_other_ranks()
    _run()


def _run_once(config_name: str, main, prog: str) -> bool:
    """A plain run (no `-m`, no flag of Hydra's own) composed once, checked, and run as Hydra's
    main would run it; False where Hydra's main must do it (a sweep the config asks for, a
    command line that does not compose: Hydra's main then says why; a torchrun rank but the
    first, which checks the command line as rank 0 does, then runs in a scratch folder).

    Hydra's main composes the config twice (once only to read `hydra.mode`) and the check
    before it once more: ~0.1 s each, most of a command's start after its imports."""
    from hydra._internal.callbacks import Callbacks
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import (
        create_automatic_config_search_path,
        detect_calling_file_or_module_from_task_function,
        detect_task_name,
        run_and_report,
    )
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.utils import run_job
    from hydra.types import HydraContext, RunMode

    ns = _hydra_args(sys.argv[1:])
    if ns is None or ns.multirun or _other_rank():
        return False  # a torchrun rank but the first checks what rank 0 checks, then a scratch run
    overrides = ns.overrides
    file, module = detect_calling_file_or_module_from_task_function(main)
    search = create_automatic_config_search_path(file, module, CONFIG_DIR)
    app = run_and_report(lambda: Hydra.create_main_hydra2(detect_task_name(file, module), search))
    try:
        try:
            cfg = app.compose_config(config_name, overrides, RunMode.RUN,
                                     with_log_configuration=True)
        except Exception:  # Hydra's main composes again and says why
            return False
        if cfg.hydra.mode not in (None, RunMode.RUN):
            return False  # the config asks for a sweep (hparams_search=...)
        try:
            check(config_name, cfg)
            check_outputs(config_name, cfg, False)
        except ConfigError as e:
            fail(prog, str(e))
        _note_existing(cfg, False)
        if cfg.hydra.mode is None:  # as Hydra's main records a run it was not told the mode of
            cfg.hydra.mode = RunMode.RUN
            with read_write(cfg.hydra.overrides):
                cfg.hydra.overrides.hydra.append("hydra.mode=RUN")

        def job() -> None:
            callbacks = Callbacks(cfg)
            callbacks.on_run_start(config=cfg, config_name=config_name)
            ret = run_job(task_function=functools.partial(main.__wrapped__, checked=True),
                          config=cfg, job_dir_key="hydra.run.dir", job_subdir_key=None,
                          hydra_context=HydraContext(config_loader=app.config_loader,
                                                     callbacks=callbacks))
            callbacks.on_run_end(config=cfg, config_name=config_name, job_return=ret)
            _ = ret.return_value  # the task's exception, reported as Hydra's main reports it

        run_and_report(job)
    finally:
        GlobalHydra.instance().clear()
    return True
