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

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pickplace.errors import ConfigError

MISSING = "???"


def show(v: Any) -> str:
    """A value as it would be typed on the command line."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        return v if v and not any(c.isspace() or c in ",[]{}" for c in v) else repr(v)
    if isinstance(v, list | tuple):
        return "[" + ",".join(show(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ",".join(f"{k}:{show(x)}" for k, x in v.items()) + "}"
    return str(v)


class Rule:
    """One key's type and range; `problem(v)` says what is wrong with `v`, or None."""

    null = False

    def problem(self, v: Any) -> str | None:
        if v is None:
            return None if self.null else f"expected {self.want()}, not null"
        return self.bad(v)

    def want(self) -> str:
        raise NotImplementedError

    def bad(self, v: Any) -> str | None:
        raise NotImplementedError


@dataclass(frozen=True)
class Num(Rule):
    """An int (`kind=int`: a whole number, not 1.5, not true) or a finite float, in a range."""

    kind: type = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo < v instead of lo <= v
    hi_open: bool = False
    null: bool = False

    def want(self, finite: bool = False) -> str:
        what = "an integer" if self.kind is int else "a finite number" if finite else "a number"
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            return f"{what} in {left}{lo:g}, {hi:g}{right}"
        if lo is not None:
            return f"{what} {'>' if self.lo_open else '>='} {lo:g}"
        if hi is not None:
            return f"{what} {'<' if self.hi_open else '<='} {hi:g}"
        return what

    def bad(self, v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int | float) or (
            self.kind is int and not isinstance(v, int)
        ):
            return f"expected {self.want()}"
        if not math.isfinite(v):
            return f"expected {self.want(finite=True)}, not NaN or inf"
        lo, hi = self.lo, self.hi
        if (lo is not None and (v <= lo if self.lo_open else v < lo)) or (
            hi is not None and (v >= hi if self.hi_open else v > hi)
        ):
            return f"expected {self.want()}"
        return None


def Int(lo: float | None = None, hi: float | None = None, null: bool = False) -> Num:
    return Num(int, lo, hi, null=null)


def Float(lo=None, hi=None, gt=None, lt=None, null: bool = False) -> Num:
    """A finite number: lo <= v <= hi, or gt < v < lt."""
    return Num(float, gt if gt is not None else lo, lt if lt is not None else hi,
               lo_open=gt is not None, hi_open=lt is not None, null=null)


SHARE = Float(0, 1)  # a share or a probability
POSITIVE = Float(gt=0)  # a size, a scale, a rate, a timeout
NONNEG = Float(0)  # a length that may be zero, a lambda
COUNT = Int(1)  # sizes and counts


@dataclass(frozen=True)
class Choice(Rule):
    names: tuple[str, ...]
    null: bool = False

    def want(self) -> str:
        return "one of " + ", ".join(self.names)

    def bad(self, v: Any) -> str | None:
        return None if isinstance(v, str) and v in self.names else f"choose {self.want()}"


def choice(*names: str, null: bool = False) -> Choice:
    return Choice(names, null)


@dataclass(frozen=True)
class Bool(Rule):
    null: bool = False

    def want(self) -> str:
        return "true or false"

    def bad(self, v: Any) -> str | None:
        return None if isinstance(v, bool) else f"expected {self.want()}"


@dataclass(frozen=True)
class Text(Rule):
    """A path, a name or a command line; `regex`: it must compile; `pattern`: it must match."""

    null: bool = False
    regex: bool = False
    pattern: str | None = None
    hint: str = "a name"
    numbers: bool = False  # a bare 123 counts (an image stem, as Hydra reads `exclude=[123]`)

    def want(self) -> str:
        return self.hint

    def bad(self, v: Any) -> str | None:
        if self.numbers and isinstance(v, int) and not isinstance(v, bool):
            return None
        if isinstance(v, int | float) and not isinstance(v, bool):  # Hydra read it as a number
            return f"expected {self.want()} (quote a number meant as text: '{v}')"
        if not isinstance(v, str) or not v:
            return f"expected {self.want()}"
        if self.pattern and not re.fullmatch(self.pattern, v):
            return f"expected {self.want()}"
        if self.regex:
            try:
                re.compile(v)
            except re.error as e:
                return f"not a regular expression ({e})"
        return None


@dataclass(frozen=True)
class Seq(Rule):
    """A list of `item`s: exactly `n`, or at least `min_n`; `ordered`: [min, max], min <= max."""

    item: Rule
    n: int | None = None
    min_n: int = 0
    ordered: bool = False
    unique: bool = False
    null: bool = False
    why: str = ""

    def want(self) -> str:
        if self.ordered:
            return f"[min, max] with min <= max, each {self.item.want()}"
        count = f"{self.n} " if self.n is not None else ""
        count = f"at least {self.min_n} " if self.min_n else count
        why = f" ({self.why})" if self.why else ""
        return f"a list of {count}items, each {self.item.want()}{why}"

    def bad(self, v: Any) -> str | None:
        if not isinstance(v, list | tuple):
            return f"expected {self.want()}"
        n = 2 if self.ordered else self.n
        if (n is not None and len(v) != n) or len(v) < self.min_n:
            return f"expected {self.want()}"
        for i, x in enumerate(v):
            p = self.item.problem(x)
            if p:
                return f"item {i} ({show(x)}): {p}"
        if self.ordered and v[0] > v[1]:
            return f"expected {self.want()}"
        if self.unique and len({show(x) for x in v}) < len(v):
            return "expected no name twice"
        return None


def pair(item: Rule | None = None, null: bool = False) -> Seq:
    """[min, max] (of finite numbers unless `item` says more)."""
    return Seq(item or Float(), ordered=True, null=null)


def xy(n: int = 2, null: bool = False) -> Seq:
    """A point: n finite numbers."""
    return Seq(Float(), n=n, null=null)


@dataclass(frozen=True)
class Each(Rule):
    """A mapping whose every value follows `value` (e.g. label -> bin position)."""

    value: Rule
    null: bool = False

    def want(self) -> str:
        return f"a mapping of names to {self.value.want()}"

    def bad(self, v: Any) -> str | None:  # the values: checked by the walker, which names them
        return None if isinstance(v, Mapping) else f"expected {self.want()}"


@dataclass(frozen=True)
class Pick:
    """A config group: the option named by its `by` key (e.g. optim.name) picks its table."""

    by: str
    options: Mapping[str, Mapping]


@dataclass(frozen=True)
class ByKey:
    """A mapping of option names to tables, several at once (arm.settings.grbl / .acl)."""

    options: Mapping[str, Mapping]


Table = Mapping[str, "Rule | Pick | ByKey | Table"]

# ---- config groups (configs/<group>/*.yaml) -------------------------------------------------

WORKSPACE: Table = {
    "px_per_cm": POSITIVE,
    "size_cm": Seq(POSITIVE, n=2, null=True),  # [w, h]
    "corners_px": Seq(xy(), n=4, null=True),  # TL, TR, BR, BL
}

PAPER: Table = {
    "name": choice("paper"),
    "canny_input": choice("binary", "gray"),
    "canny": choice("matlab", "fast"),
    "sigma": POSITIVE,
    "dilate": Seq(COUNT, n=2),  # [rows, cols] of the rectangle
    "min_area_px": Int(0),
    "max_area_frac": Float(gt=0, hi=1),
    "gray_weights": choice("matlab", "paper"),
}

ROBUST: Table = {
    "name": choice("robust"),
    "work_scale": Float(gt=0, hi=1),
    "workspace": choice("auto", "full", "none"),
    "workspace_rel": SHARE,
    "workspace_margin_cm": NONNEG,
    "workspace_close_cm": NONNEG,
    "workspace_full_share": SHARE,
    "foreground": choice("contrast", "edges", "both"),
    "background_cm": POSITIVE,
    "dark_rel": SHARE,
    "core_dark_rel": SHARE,  # <= dark_rel: no cores
    "core_reach_cm": NONNEG,
    "chroma_above": Float(),  # <= 0: colour off
    "edge_close_cm": NONNEG,
    "lead_open_cm": NONNEG,
    "join_cm": NONNEG,
    "split": choice("dents", "necks", "none"),
    "split_min_area_cm2": NONNEG,
    "split_dent_cm": NONNEG,
    "split_waist_cm": NONNEG,
    "split_solidity": SHARE,
    "split_lone_solidity": NONNEG,  # >= 1: always cut
    "split_one_body_cm2": NONNEG,
    "split_neck": SHARE,
    "split_min_radius_cm": NONNEG,
    "min_area_cm2": NONNEG,
    "max_area_cm2": POSITIVE,
    "min_side_cm": NONNEG,
    "max_side_cm": POSITIVE,
    "max_aspect": Float(),  # <= 0: off
    "reopen": Float(),  # <= 1: off
    "reject_edge": Bool(),
}

EXTRACTOR = Pick("name", {"paper": PAPER, "robust": ROBUST})

DATA: Table = {
    "name": Text(),
    "root": Text(hint="a dataset root folder"),
    "split": Text(),
    "scene_split": Text(),
    "classes": Seq(Text(hint="a class name"), min_n=2, unique=True,
                   why="a classifier needs two classes or more"),
    "crops": choice("both", "extractor", "labels"),
    "px_per_cm": POSITIVE,
    "group_by": choice("none", "run"),
    "run_gap_s": NONNEG,
    "holdout": Float(0, lt=1),
    "exclude": Seq(Text(numbers=True, hint="image names")),
}

PREPROCESS = Pick("method", {
    m: {"method": choice(m), "size": COUNT} for m in ("resize", "center")
})

MODEL = Pick("name", {
    "mlp": {"name": choice("mlp"), "init": choice("ex4", "torch")},
    "cnn": {"name": choice("cnn"), "channels": Seq(COUNT, n=2)},
})

OPTIM = Pick("name", {
    "gd": {"name": choice("gd"), "lr": POSITIVE, "iters": COUNT, "passes": COUNT},
    "cg": {"name": choice("cg"), "iters": COUNT, "passes": COUNT},
    "lbfgs": {"name": choice("lbfgs"), "iters": COUNT, "passes": COUNT, "history": COUNT},
    "adam": {"name": choice("adam"), "lr": POSITIVE, "epochs": COUNT, "batch_size": COUNT,
             "passes": COUNT},
})

MARGIN = POSITIVE  # a wait for motion may take this many times the estimated time
PROTOCOL_SETTINGS: Mapping[str, Table] = {
    "grbl": {
        "grip_close": Text(), "grip_open": Text(), "grip_dwell_s": NONNEG,
        "home_command": Text(), "setup_lines": Seq(Text()), "rapid": Bool(),
        "reply_s": POSITIVE, "home_s": POSITIVE, "startup_s": POSITIVE, "motion_margin": MARGIN,
    },
    "acl": {
        "prompt_re": Text(regex=True), "prompt_token": Text(), "done_re": Text(regex=True),
        "error_re": Text(regex=True), "point": Text(), "max_speed": POSITIVE,
        "grip_waits": Bool(), "reply_s": POSITIVE, "home_min": POSITIVE, "startup_s": POSITIVE,
        "motion_margin": MARGIN,
    },
    "uarm": {
        "home_pose": xy(3), "grip_close": Text(), "grip_open": Text(), "moving_query": Text(),
        "moving_re": Text(regex=True), "abort_line": Text(), "grip_dwell_s": NONNEG,
        "reply_s": POSITIVE, "home_s": POSITIVE, "startup_s": POSITIVE, "motion_margin": MARGIN,
    },
}

FAULT = Int(0, null=True)  # the N+1-th command gets the fault; null: none
ARM: Table = {
    "protocol": choice(*PROTOCOL_SETTINGS),
    "port": Text(hint="sim, a device path or a URL"),
    "baud": COUNT,
    "parity": choice("none", "even", "odd"),
    "query_retries": Int(0),
    "settings": ByKey(PROTOCOL_SETTINGS),
    "home": xy(3),
    "limits": {"x": pair(), "y": pair(), "z": pair(), "reach": pair(NONNEG, null=True)},
    "transform": {
        "offset": xy(),
        "rotation_deg": Float(),
        "scale": POSITIVE,
        "mirror": Bool(),
        "points_ws_cm": Seq(xy(), null=True),
        "points_arm": Seq(xy(), null=True),
    },
    "bins": Each(xy(3)),
    "heights": {k: Float() for k in ("travel_z", "approach_z", "pick_z", "lift_z")},
    "speed": POSITIVE,
    "speed_cap": POSITIVE,
    "slow_share": Float(gt=0, hi=1),
    "sim": {
        "transport": choice("pty", "socket"),
        "time_scale": NONNEG,
        "homing_s": NONNEG,
        "grip_radius": POSITIVE,
        "bin_radius": POSITIVE,
        "echo": Bool(),
        "faults": {k: FAULT for k in ("fail_after", "alarm_after", "garbage_after",
                                       "silent_after", "disconnect_after")},
    },
}

# ---- commands (configs/<command>.yaml) ------------------------------------------------------

PATH = Text(hint="a path")
MAYBE = Text(null=True, hint="a path or a name")  # null: not given (the command says if required)
OUT = Text(hint="an output path")
SEED = Int(0)
THREADS = Int(0)  # onnxruntime threads; 0: onnxruntime picks

COMMANDS: Mapping[str, Table] = {
    "train": {
        "data": DATA, "preprocess": PREPROCESS, "model": MODEL, "optim": OPTIM,
        "extractor": EXTRACTOR,
        "hidden": COUNT,
        "lam": NONNEG,
        "folds": Int(2),  # and at most the samples: checked when the crops are loaded
        "seed": SEED,
        "final_model": Bool(),
        "device": Text(pattern=r"auto|cpu|cuda(:\d+)?|mps", hint="auto, cpu, cuda or cuda:N"),
        "dtype": choice("float32", "float64"),
        "log_every": COUNT,
        "batch_sweep": Bool(),
        "cache_dir": Text(null=True, hint="a folder"),
        "progress": Bool(),
    },
    "synth": {
        "out": OUT,
        "seed": SEED,
        "n_train": Int(0),  # 0: a dataset of scenes only
        "n_scenes": Int(0),
        "n_scene_objects": Int(0),
        "touch_share": SHARE,
        "distractors_per_scene": Int(0),
        "workspace_cm": Seq(POSITIVE, n=2),
        "train_size_cm": Seq(POSITIVE, n=2),
        "gap_cm": NONNEG,
        "px_per_cm": POSITIVE,
        "look": {
            "size_spread": Float(0, lt=1),
            "lead_len_cm": pair(NONNEG),
            "lead_w_cm": NONNEG,
            "blue_resistor_share": SHARE,
            "shadow": SHARE,
            "lighting": SHARE,
            "noise": pair(NONNEG),
            "blur": pair(NONNEG),
            "jpeg_quality": pair(Int(1, 100)),
        },
    },
    "extract": {
        "extractor": EXTRACTOR, "workspace": WORKSPACE,
        "source": MAYBE, "split": MAYBE, "only": MAYBE, "out": OUT,
        "save_images": Bool(), "debug": Bool(), "debug_image": Int(0),
    },
    "predict": {
        "extractor": EXTRACTOR, "workspace": WORKSPACE,
        "weights": MAYBE, "source": MAYBE, "split": MAYBE, "only": MAYBE,
        "detector": choice("pipeline", "labels"),
        "out": OUT, "save_images": Bool(), "threads": THREADS,
    },
    "evaluate": {
        "predictions": MAYBE, "source": MAYBE, "split": MAYBE, "only": MAYBE,
        "out": Text(null=True, hint="an output path"),
        "classes": Seq(Text(hint="a class name"), min_n=1, unique=True),
        "partial": choice("none", "prefix", "auto"),
        "labelled_classes": Each(Seq(Text()), null=True),
    },
    "export": {
        "run": MAYBE, "out": OUT,
        "opset": Int(7, 20),  # the range of torch's TorchScript-based ONNX exporter
    },
    "deploy": {
        "arm": ARM, "extractor": EXTRACTOR, "workspace": WORKSPACE,
        "weights": MAYBE, "split": MAYBE,
        "source": Text(null=True, numbers=True, hint="a path or a camera index"),
        "frames": COUNT,
        "passes": COUNT,
        "min_score": SHARE,
        "dry_run": Bool(), "resume": Bool(), "yes": Bool(),
        "threads": THREADS,
        "out": OUT,
        "scene": MAYBE,
    },
    "preview": {
        "root": PATH, "out": OUT, "scene": Int(0),
        "stages": Seq(choice("paper", "robust")),
    },
}


# ---- checks across keys ---------------------------------------------------------------------

def _at(cfg: Mapping, key: str) -> Any:
    for part in key.split("."):
        if not isinstance(cfg, Mapping) or part not in cfg:
            return None
        cfg = cfg[part]
    return cfg


def _not_above(small: str, big: str) -> Callable[[Mapping], tuple[str, str] | None]:
    def rule(c: Mapping):
        a, b = _at(c, small), _at(c, big)
        if a is not None and b is not None and a > b:
            return small, f"must not exceed {big}={show(b)}"
        return None

    return rule


def _cnn_size(c: Mapping):
    if _at(c, "model.name") == "cnn" and (_at(c, "preprocess.size") or 4) < 4:
        return "preprocess.size", "expected an integer >= 4 with model=cnn (two 2x2 poolings)"
    return None


def _one_per_scene(c: Mapping):
    if c.get("n_scenes") and c.get("n_scene_objects", 0) < c["n_scenes"]:
        return "n_scene_objects", f"need at least one per scene (n_scenes={c['n_scenes']})"
    return None


_ROBUST_ORDER = [_not_above(f"extractor.min_{k}", f"extractor.max_{k}")
                 for k in ("area_cm2", "side_cm")]
CROSS: Mapping[str, list[Callable[[Mapping], tuple[str, str] | None]]] = {
    "train": [_cnn_size, *_ROBUST_ORDER],
    "synth": [_one_per_scene],
    "extract": _ROBUST_ORDER,
    "predict": _ROBUST_ORDER,
    "deploy": _ROBUST_ORDER,  # arm.speed above arm.speed_cap is valid: the planner caps it
}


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
    table = COMMANDS.get(command)
    if table is None:
        return
    c = plain(cfg)
    found = _walk(table, c, "")
    if found:
        raise ConfigError(message(*found))
    for rule in CROSS.get(command, []):
        bad = rule(c)
        if bad:
            raise ConfigError(message(bad[0], _at(c, bad[0]), bad[1]))
