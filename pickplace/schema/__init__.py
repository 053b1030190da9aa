"""What each command's config may hold: a typed rule with a range per key, checked before any work.

In the spirit of Ultralytics' `check_cfg`: a table per config group and per command, mirroring
the YAML files in `configs/`, checked by one small walker. `check(command, cfg)` raises
`ConfigError` naming the first bad key as the user types it (`hidden=-5: expected an integer
>= 1`); `pickplace/cli.py` runs it after composing the config and before Hydra starts the run,
so a bad value writes nothing. A key the table does not know is left alone (Hydra already
rejects unknown keys); a key the config lacks is skipped (groups differ in their keys).
What can only be checked against the data (folds <= samples, classes in data.yaml) is checked
where the data is read.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pickplace.errors import ConfigError
from pickplace.schema.rules import MISSING, ByKey, Each, Out, Pick, Rule, Sets, Table, show
from pickplace.schema.tables import COMMANDS, CROSS, _at

__all__ = ["COMMANDS", "check", "check_outputs", "message", "outputs", "plain", "problem",
           "show"]

# ---- the walker -----------------------------------------------------------------------------

def _walk(table: Table, cfg: Mapping, prefix: str) -> tuple[str, Any, str] | None:
    for key, rule in table.items():
        if not isinstance(cfg, Mapping) or key not in cfg:
            continue  # this option of the group has no such key
        v, name = cfg[key], prefix + key
        if isinstance(v, str) and v == MISSING:
            return name, v, "required"
        if isinstance(rule, Each) and isinstance(v, Mapping):
            for k, x in v.items():
                p = rule.value.problem(x)
                if p:
                    return f"{name}.{k}", x, p
        elif isinstance(rule, Rule):
            p = rule.problem(v)
            if p:
                return name, v, p
        elif isinstance(rule, Pick):
            if not isinstance(v, Mapping):
                continue
            which = v.get(rule.by)
            sub = rule.options.get(which) if isinstance(which, str) else None
            if sub is None:
                return f"{name}.{rule.by}", which, f"choose one of {', '.join(rule.options)}"
            found = _walk(sub, v, name + ".")
            if found:
                return found
        elif isinstance(rule, Sets):
            if not isinstance(v, Mapping) or len(v) < rule.min_n:
                return name, v, f"expected a mapping of at least {rule.min_n} {rule.what}"
            for k, sv in v.items():
                found = _walk(rule.table, sv, f"{name}.{k}.")
                if found:
                    return found
        elif isinstance(rule, ByKey):
            if v is None:
                continue
            for opt, sv in v.items():
                if opt not in rule.options:
                    return f"{name}.{opt}", sv, f"unknown; known: {', '.join(rule.options)}"
                found = _walk(rule.options[opt], sv, f"{name}.{opt}.")
                if found:
                    return found
        elif v is not None:  # a nested table
            found = _walk(rule, v, name + ".")
            if found:
                return found
    return None


def problem(command: str, cfg: Mapping) -> str | None:
    """The message for the first key of a plain `cfg` out of `command`'s rules (its own rules
    and its cross-key ones), or None: `check` without the raise, for library callers."""
    found = _walk(COMMANDS[command], cfg, "")
    if found:
        return message(*found)
    for rule in CROSS.get(command, ()):
        bad = rule(cfg)
        if bad:
            key, why = bad
            return message(key, _at(cfg, key), why)
    return None


def message(key: str, value: Any, problem: str) -> str:
    if problem == "required":
        return f"{key} is required: give {key}=..."
    return f"{key}={show(value)}: {problem}"


def plain(cfg: DictConfig | Mapping) -> dict:
    """The config as plain values, interpolations resolved, Hydra's own settings left out."""
    if not isinstance(cfg, DictConfig):
        return dict(cfg)
    mine = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    try:
        return OmegaConf.to_container(mine, resolve=True, throw_on_missing=False)
    except OmegaConfBaseException as e:
        key = getattr(e, "full_key", None) or "config"
        raise ConfigError(f"{key}: {' '.join(str(e).split())}") from None


def check(command: str, cfg: DictConfig | Mapping) -> None:
    """Raise ConfigError naming the first key of `cfg` out of its type or range."""
    if command in COMMANDS:
        found = problem(command, plain(cfg))
        if found:
            raise ConfigError(found)


# ---- what a command writes ------------------------------------------------------------------

def outputs(command: str, cfg: DictConfig | Mapping, multirun: bool = False
            ) -> list[tuple[str, str, str, str]]:
    """(key, its value as given, path, kind) of everything the command will write: its `Out`
    rules, their siblings whose flag is on, and Hydra's run (or sweep) folder where it makes one.
    """
    c = plain(cfg)
    found: list[tuple[str, str, str, str]] = []

    def walk(table: Table, sub: Mapping, prefix: str) -> None:
        for key, rule in table.items():
            if not isinstance(sub, Mapping):
                continue
            if isinstance(rule, Out) and sub.get(key) is None and rule.beside:
                b = sub.get(rule.beside[0])  # null: a folder beside another input, as named
                if isinstance(b, str):
                    p = Path(b)
                    where = str(p.with_name(p.stem + rule.beside[1]))
                    found.append((prefix + key, where, where, rule.kind))
            if sub.get(key) is None:
                continue
            if isinstance(rule, Out) and isinstance(sub[key], str):
                found.append((prefix + key, sub[key], sub[key], rule.kind))
                p = Path(sub[key])  # a sibling as the command names it: <out stem><suffix>
                found.extend((prefix + key, sub[key], str(p.with_name(p.stem + suffix)), "folder")
                             for flag, suffix in rule.siblings if sub.get(flag))
            elif isinstance(rule, dict):
                walk(rule, sub[key], f"{prefix}{key}.")

    walk(COMMANDS.get(command, {}), c, "")
    h = cfg.get("hydra") if isinstance(cfg, DictConfig) else None
    if h is not None:
        key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
        where = OmegaConf.select(cfg, key, default=None)
        if where is not None and (multirun or str(where) != "." or h.get("output_subdir")):
            found.append((key, str(where), str(where), "folder"))
    return found


def check_outputs(command: str, cfg: DictConfig | Mapping, multirun: bool = False) -> None:
    """Raise ConfigError for the first output that cannot be written, before any work is done."""
    from pickplace.atomic import cannot_write

    for key, given, path, kind in outputs(command, cfg, multirun):
        why = cannot_write(path, kind)
        if why and path != given and why.startswith("it "):  # a sibling: say which
            why = f"{path} {why[3:]}"
        if why:
            raise ConfigError(f"{key}={show(given)}: cannot write there ({why})")
