"""Which classes each frame labels in full: the one rule behind partial-label training and scoring.

A fully labelled dataset (the synthetic one, most YOLO sets) boxes every object of every class:
`all`. A partially labelled one lists, per image-name pattern, the classes its frames box
exhaustively (LVIS's "exhaustive categories"): partscounter's `3_*` frames box every capacitor and
no resistor, `1_*` frames the reverse. On such a frame an unboxed blob is known not to be a
capacitor, but may well be a resistor: training leaves that target unknown, scoring counts a RES
detection there for nobody.

Patterns are shell globs matched against the image file name (`3_*`); a pattern without a
wildcard is a name prefix (`3_`, evaluate's older spelling). The longest matching pattern wins.

A frame of an audit file (`data.audit`, pickplace/data/audit.py) states its own classes: they
replace the rule's for that frame (`overrides`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fnmatch import fnmatchcase
from typing import Any

ALL = "all"


def _glob(pattern: str) -> str:
    return pattern if any(c in pattern for c in "*?[") else pattern + "*"


def rule_for(name: str, rule: Mapping[str, Sequence[str]]) -> Sequence[str] | None:
    """The classes of the longest pattern of `rule` that matches `name`, or None."""
    keys = [k for k in rule if fnmatchcase(name, _glob(str(k)))]
    return rule[max(keys, key=len)] if keys else None


def check_rule(rule: Any, classes: Sequence[str], what: str = "data.exhaustive") -> None:
    """ValueError naming the culprit unless `rule` is `all` or patterns -> lists of `classes`."""
    if rule == ALL:
        return
    if not isinstance(rule, Mapping) or not rule:
        raise ValueError(f"{what}={rule!r}: give 'all' or a mapping of image-name patterns "
                         "to the classes such frames label, e.g. {'3_*': [CAP]}")
    for k, v in rule.items():
        if isinstance(v, str) or not isinstance(v, Sequence):
            raise ValueError(f"{what}.{k}={v!r}: give a list of class names")
        bad = [c for c in v if c not in classes]
        if bad:
            raise ValueError(f"{what}.{k}: class {bad[0]!r} is not one of {list(classes)}")


def audit_overrides(audit: Mapping[str, Any] | None, split: str) -> dict[str, tuple[str, ...]]:
    """Image file name -> the classes its audited frame boxes in full, for the frames of `split`
    in `audit` (`split/name` -> FrameAudit)."""
    prefix = f"{split}/"
    return {k[len(prefix):]: tuple(f.exhaustive) for k, f in (audit or {}).items()
            if k.startswith(prefix)}


def exhaustive_classes(
    names: Sequence[str], classes: Sequence[str], rule: Any, what: str = "data.exhaustive",
    overrides: Mapping[str, Sequence[str]] | None = None,
) -> dict[str, tuple[str, ...]]:
    """Image file name -> the classes (in `classes` order) that frame labels in full.

    With patterns, a frame no pattern matches labels nothing in full (its boxes still teach
    their classes; nothing on it is taught as background); a pattern that matches no frame is an
    error, since it is most likely a typo.
    """
    check_rule(rule, classes, what)
    out = _by_rule(names, classes, rule, what)
    for n, own in (overrides or {}).items():
        if n in out:
            out[n] = tuple(c for c in classes if c in set(own))
    return out


def _by_rule(names: Sequence[str], classes: Sequence[str], rule: Any, what: str
             ) -> dict[str, tuple[str, ...]]:
    if rule == ALL:
        return {n: tuple(classes) for n in names}
    for k in rule:
        if names and not any(fnmatchcase(n, _glob(str(k))) for n in names):
            raise ValueError(f"{what}: pattern {k!r} matches none of the {len(names)} frames "
                             f"(e.g. {names[0]})")
    out = {}
    for n in names:
        want = set(rule_for(n, rule) or ())
        out[n] = tuple(c for c in classes if c in want)
    return out
