"""The extractors' settings from the one place they live, configs/extractor/<name>.yaml.

The settings dataclasses (`PaperConfig`, `RobustConfig`) take their defaults from here, so a
library caller (`extract_robust(frame)`) gets what `extractor=robust` gives on the command line;
their ranges are the schema's (`check`), the rule the command line applies.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pickplace import config_default


def default(name: str, key: str) -> Any:
    """Extractor `name`'s value of `key` as its config file has it (lists as tuples)."""
    return config_default(("extractor", f"{name}.yaml"), key)


def check(name: str, settings: Mapping[str, Any]) -> None:
    """A ValueError naming the first setting out of its rule (the schema's, as on the command
    line: `extractor.work_scale=0: expected a number in (0, 1]`)."""
    from pickplace.schema import problem

    plain = {k: v.item() if hasattr(v, "item") and not isinstance(v, tuple) else v
             for k, v in settings.items()}  # numpy scalars, as a sweep computes them
    found = problem("extract", {"extractor": {"name": name, **plain}})
    if found:
        raise ValueError(found)
