"""What the user gave on the command line, and the options that have no effect as combined.

An option that changes nothing in the run asked for (`task=detect hidden=10`, an extractor for a
learned detector that finds its own boxes, a threshold with the reject turned off) is said, not
dropped in silence: one line `<cmd>: note: KEY=VALUE has no effect ...` on stderr, before any
work. A note and not an error: the run is still exactly the one the rest of the command line asks
for, and a script or a `-m` sweep that passes one option to runs it does not apply to should not
stop there; what the user must not be left believing is that the option did something.

What only the data or the export can tell (a heatnet export, a folder that is no YOLO root) is
noted where that is read (pickplace/runtime/load.py, pickplace/extract.py, pickplace/predict.py);
the notes of the config alone are the table NOTES below.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping, Sequence

from omegaconf import DictConfig

from pickplace.schema.rules import show
from pickplace.schema.tables import _at

__all__ = ["NOTES", "given", "notes", "overrides", "say", "setting", "split_note", "typed"]


def overrides() -> list[str]:
    """The running Hydra job's overrides as the user typed them (a sweep: this job's); [] outside
    a Hydra job (a library call, a test)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return []
    return list(HydraConfig.get().overrides.task)


def _key(override: str) -> str:
    """`+a.b@pkg=v` -> `a.b`: the key an override sets (or a group it picks)."""
    return override.split("=", 1)[0].lstrip("+~").split("@", 1)[0]


def typed(key: str, ovs: Sequence[str] | None = None) -> str | None:
    """The user's override of `key` or of a key under it (`extractor=paper`,
    `extractor.sigma=2`) as typed, the last one (Hydra's winner); None when not given."""
    ovs = overrides() if ovs is None else ovs
    hits = [o for o in ovs if _key(o) == key or _key(o).startswith(key + ".")]
    return hits[-1] if hits else None


def given(key: str, ovs: Sequence[str] | None = None) -> bool:
    """Whether the user set `key` (or a key under it, or the group of that name) on the command
    line; `ovs`: those overrides, the running Hydra job's by default."""
    return typed(key, ovs) is not None


def say(prog: str, lines: Iterable[str]) -> None:
    """Each note as `<prog>: note: <line>` on stderr."""
    for line in lines:
        print(f"{prog}: note: {line}", file=sys.stderr)


def _no_effect(keys: Sequence[str], why: str) -> Callable[[Mapping, Sequence[str]], str | None]:
    """A note when the user gave any of `keys`; `why` ends the line."""

    def rule(c: Mapping, ovs: Sequence[str]) -> str | None:
        got = [typed(k, ovs) for k in keys if given(k, ovs)]
        if not got:
            return None
        return f"{' '.join(got)} {'has' if len(got) == 1 else 'have'} no effect {why}"

    return rule


# heatnet's path (training/detect.py) reads data, model, optim, task, seed, device and log_every
# only: no crops are cut (no extractor, no preprocessing), there are no folds and no MLP, and
# its peak thresholds are chosen on the held-out frames (task.threshold), not by reject.precision.
_DETECT_IGNORES = ("hidden", "lam", "folds", "preprocess", "extractor", "reject.precision")


def _detect_ignores(c: Mapping, ovs: Sequence[str]) -> str | None:
    if _at(c, "task.name") != "detect":
        return None
    return _no_effect(_DETECT_IGNORES, "with task=detect (heatnet trains on whole frames: no "
                      "crops, no folds; its thresholds come from task.threshold and the held-out "
                      "frames)")(c, ovs)


def _debug_image_alone(c: Mapping, ovs: Sequence[str]) -> str | None:
    if c.get("debug"):
        return None
    return _no_effect(["debug_image"], "without debug=true (no stage pictures are saved)")(c, ovs)


NOTES: Mapping[str, list[Callable[[Mapping, Sequence[str]], str | None]]] = {
    "train": [_detect_ignores],
    "extract": [_debug_image_alone],
}


def notes(command: str, cfg: DictConfig | Mapping, ovs: Sequence[str] | None = None) -> list[str]:
    """The notes of `command`'s config for the options the user gave (`ovs`, the running Hydra
    job's overrides by default) that have no effect in it."""
    from pickplace.schema import plain

    rules = NOTES.get(command, [])
    if not rules:
        return []
    c, ovs = plain(cfg), overrides() if ovs is None else list(ovs)
    return [line for rule in rules if (line := rule(c, ovs))]


def setting(key: str, value) -> str:
    """`key=value` as it would be typed."""
    return f"{key}={show(value)}"


def split_note(split: str | None, source: str, root) -> list[str]:
    """`split=` picks a split of a YOLO dataset root only (`root`: the one the source is, or
    None): a note when the source is an image or a plain folder."""
    if split is None or root is not None:
        return []
    return [f"{setting('split', split)} has no effect: source={source} is no YOLO dataset root "
            "(no data.yaml)"]
