"""Shared plumbing for the Hydra entry points: where configs live and one-line user errors.

A user mistake (an unknown option, a bad value, a missing file) must end in one line naming the
culprit and a non-zero exit, never a traceback; a bug in our code still shows its traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import hydra
from omegaconf import DictConfig

from pickplace.errors import UserError  # re-exported: older scripts import it from here

CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "configs")


def fail(prog: str, message: str) -> None:
    """Print `prog: error: message` (first line only) and exit 2."""
    first = str(message).strip().splitlines()[0] if str(message).strip() else "failed"
    print(f"{prog}: error: {first}", file=sys.stderr)
    raise SystemExit(2)


def _precheck(config_name: str, overrides: list[str]) -> str | None:
    """Compose the config once with the user's overrides; return Hydra's complaint, if any."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            compose(config_name, overrides=overrides, return_hydra_config=True)
    except Exception as e:  # Hydra raises several types; all mean the same to a user
        msg = " ".join(str(e).split()).split(" Config search path")[0]
        key = next(
            (o.split("=")[0] for o in overrides if o.split("=")[0].lstrip("+~") in msg), None
        )
        return f"invalid option {key!r}: {msg}" if key else msg
    finally:
        GlobalHydra.instance().clear()
    return None


def hydra_main(config_name: str, task: Callable[[DictConfig], object], prog: str) -> None:
    """Run `task` as a Hydra app whose user errors come out as one line.

    Hydra reports a bad override over several lines; composing first lets us say it in one. Flags
    (`--help`, `--cfg`, `-m` sweeps) go straight to Hydra, which knows them best.
    """
    args = sys.argv[1:]
    if not any(a.startswith("-") for a in args):
        problem = _precheck(config_name, args)
        if problem:
            fail(prog, problem)

    @hydra.main(config_path=CONFIG_DIR, config_name=config_name, version_base="1.3")
    def _run(cfg: DictConfig):
        try:
            return task(cfg)
        except (UserError, FileNotFoundError, PermissionError) as e:
            fail(prog, str(e))

    _run()
