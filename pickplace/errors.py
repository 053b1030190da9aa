"""The project's error types, in one place below every floor.

Library code raises these; only the entry points (`pickplace/cli.py`) turn them into one line and
exit status 2, so nothing below the entry points needs to import the CLI.
"""

from __future__ import annotations


class PickplaceError(Exception):
    """Base of the errors this package raises on purpose."""


class UserError(PickplaceError):
    """A mistake in what the user asked for; reported as one line, exit status 2."""


class ConfigError(UserError):
    """A config value out of its range or of the wrong type; the message names the key."""


# What the base install (`pip install pickplace`) leaves out, by the extra that brings it.
EXTRAS = {
    "train": ("torch", "torchvision", "tensorboard", "matplotlib", "scipy", "onnx", "tqdm"),
    "sim": ("pybullet", "pybullet_data", "pybullet_utils"),
}


def missing_extra(e: ModuleNotFoundError | str) -> str | None:
    """The one line for a module an extra brings (`needs torch ...: pip install
    'pickplace[train]'`), from the import's error or the module's name, or None when the
    missing module is none of theirs (a real bug)."""
    top = ((e if isinstance(e, str) else e.name) or "").split(".")[0]
    for extra, modules in EXTRAS.items():
        if top in modules:
            return (f"needs {top}, which the base install leaves out: "
                    f"pip install 'pickplace[{extra}]'")
    return None


def require(prog: str, module: str) -> None:
    """For an entry point, before the imports that need `module` (an extra's): on an install
    without it, `prog: error: needs torch, ...` and exit 2, not an import traceback."""
    import importlib.util
    import sys

    if importlib.util.find_spec(module) is None:
        line = missing_extra(module) or f"needs {module}"
        print(f"{prog}: error: {line}", file=sys.stderr)
        raise SystemExit(2)
