"""One way to build an extractor from its settings, so configs and exports name it the same way.

An extractor's settings are a plain mapping (`{"name": "paper", ...}` from `configs/extractor/`);
they travel inside an export so deployment extracts exactly as training did.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pickplace.paper import PX_PER_CM_96DPI
from pickplace.vision.types import Blob

NAMES = ("paper", "robust")


def _settings(cls, settings: Mapping[str, Any]):
    """A frozen settings dataclass from a mapping; lists become tuples; unknown keys are errors."""
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(settings) - fields)
    if unknown:
        raise ValueError(f"unknown extractor setting(s) {unknown}; known: {sorted(fields)}")
    conv = {k: tuple(v) if isinstance(v, list | tuple) else v for k, v in settings.items()}
    return cls(**conv)


@dataclass(frozen=True)
class Extractor:
    """A configured extractor: `ex(bgr)` -> blobs; `ex.debug(bgr)` -> (blobs, stage pictures)."""

    name: str
    config: Any
    px_per_cm: float
    _run: Callable[..., Any] = dataclasses.field(repr=False, compare=False)

    def __call__(self, bgr: np.ndarray) -> list[Blob]:
        return self._run(bgr, debug=False)

    def debug(self, bgr: np.ndarray) -> tuple[list[Blob], dict[str, np.ndarray]]:
        return self._run(bgr, debug=True)

    def settings(self) -> dict[str, Any]:
        """JSON-ready settings that rebuild this extractor with `make_extractor`."""
        d = dataclasses.asdict(self.config)
        return {
            "name": self.name,
            **{k: list(v) if isinstance(v, tuple) else v for k, v in d.items()},
        }


def make_extractor(settings: Mapping[str, Any], px_per_cm: float = PX_PER_CM_96DPI) -> Extractor:
    """Build the extractor named by `settings["name"]` with the rest of `settings`."""
    s = dict(settings)
    name = s.pop("name", None)
    if name == "paper":
        from pickplace.vision.paper import PaperConfig, extract_paper

        cfg = _settings(PaperConfig, s)
        return Extractor(
            name, cfg, px_per_cm, lambda bgr, debug: extract_paper(bgr, cfg, debug=debug)
        )
    if name == "robust":
        from pickplace.vision.robust import RobustConfig, extract_robust

        cfg = _settings(RobustConfig, s)
        return Extractor(
            name,
            cfg,
            px_per_cm,
            lambda bgr, debug: extract_robust(bgr, cfg, px_per_cm=px_per_cm, debug=debug),
        )
    raise ValueError(f"extractor={name!r}: choose one of {list(NAMES)}")
