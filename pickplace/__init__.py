"""pickplace: object detection and recognition for a pick-and-place robot."""

from pathlib import Path

__version__ = "0.1.0"

# The Hydra configs, the one place every entry point and the generator compose from. In a checkout
# `pickplace/configs` links to the top-level `configs/` (the house layout); a wheel carries them as
# package data under the same name, so an installed `pickplace` finds them without the repo.
CONFIG_DIR = str(Path(__file__).resolve().parent / "configs")
