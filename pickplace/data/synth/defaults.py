"""The generator's defaults from the one place they live, configs/synth.yaml and configs/look/.

`SynthConfig`, `Look` and `TrayLook` take every default from here, so a library caller
(`generate(SynthConfig())`) gets what `python -m pickplace.data.synth` gives; the ranges are
`SynthConfig.validate`'s. Lists come back as tuples: the dataclasses are frozen and hashable.
"""

from __future__ import annotations

from typing import Any

from pickplace import config_default, config_file


def synth(key: str) -> Any:
    """configs/synth.yaml's `key` (the paper look's counts and sizes)."""
    return config_default(("synth.yaml",), key)


def look(name: str, key: str) -> Any:
    """configs/look/<name>.yaml's `look.key`; `px_per_cm` is the file's top-level scale, which
    look=tray sets and look=paper leaves to synth.yaml."""
    file = ("look", f"{name}.yaml")
    if key == "px_per_cm":
        return config_file(*file).get("px_per_cm", synth("px_per_cm"))
    return config_default(file, "look", key)
