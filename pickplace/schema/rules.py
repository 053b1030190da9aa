"""The rule types of the config schema: a type with a range, names, a list, a mapping."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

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
class Out(Text):
    """A path the command writes: `kind` says how (pickplace/atomic.py `cannot_write`), and
    `siblings` the folders written beside a file when a flag of the same config is on
    (`save_images=true`: `<out stem>_images/`). The writability is checked before any work."""

    kind: str = "file"  # file | folder | swap
    siblings: tuple[tuple[str, str], ...] = ()  # (flag key, suffix of the folder beside `out`)
    beside: tuple[str, str] | None = None  # (key, suffix): null is <stem of that key><suffix>
    hint: str = "an output path"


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
class Labelled(Rule):
    """`all`, or a mapping of image-name patterns to lists of class names (data.exhaustive)."""

    null: bool = False

    def want(self) -> str:
        return "all or a mapping of image-name patterns to lists of classes, e.g. {'3_*': [CAP]}"

    def bad(self, v: Any) -> str | None:
        if v == "all":
            return None
        ok = isinstance(v, Mapping) and v and all(
            isinstance(x, list | tuple) and all(isinstance(c, str) for c in x) for x in v.values())
        return None if ok else f"expected {self.want()}"


@dataclass(frozen=True)
class Pick:
    """A config group: the option named by its `by` key (e.g. optim.name) picks its table."""

    by: str
    options: Mapping[str, Mapping]


@dataclass(frozen=True)
class Sets:
    """A mapping of names the user picks to configs that each follow `table` (a data mix's
    datasets, data.sets.<name>), at least `min_n` of them."""

    table: Mapping[str, Any]
    min_n: int = 1
    what: str = "entry"


@dataclass(frozen=True)
class ByKey:
    """A mapping of option names to tables, several at once (arm.settings.grbl / .acl)."""

    options: Mapping[str, Mapping]


Table = Mapping[str, "Rule | Pick | ByKey | Sets | Table"]
