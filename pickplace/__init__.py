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
