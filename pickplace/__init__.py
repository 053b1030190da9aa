"""pickplace: object detection and recognition for a pick-and-place robot."""

from functools import cache
from pathlib import Path
from typing import Any

__version__ = "0.1.0"

# The Hydra configs, the one place every entry point and the generator compose from. In a checkout
# `pickplace/configs` links to the top-level `configs/` (the house layout); a wheel carries them as
# package data under the same name, so an installed `pickplace` finds them without the repo.
CONFIG_DIR = str(Path(__file__).resolve().parent / "configs")


@cache
def config_file(*parts: str) -> dict[str, Any]:
    """One file of configs/ as plain YAML (`config_file("extractor", "robust.yaml")`), read once:
    the defaults a library caller with no composed config gets. Treat it as read-only."""
    import yaml  # only when a library caller needs it: not on every command's start-up

    return yaml.safe_load(Path(CONFIG_DIR).joinpath(*parts).read_text())


def config_default(file: tuple[str, ...], *keys: str) -> Any:
    """A settings dataclass's default: `keys` walked into `config_file(*file)`, a list as a
    tuple (the dataclasses are frozen and hashable)."""
    v: Any = config_file(*file)
    for k in keys:
        v = v[k]
    return tuple(v) if isinstance(v, list) else v
