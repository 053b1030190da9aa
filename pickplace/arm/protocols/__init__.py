"""Wire protocols: each turns moves into lines and parses replies (totally: never raises)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pickplace import config_file
from pickplace.arm.protocols.base import Protocol, Reply, Step

__all__ = ["Protocol", "Reply", "Step", "make_protocol", "defaults", "NAMES"]
NAMES = ("grbl", "acl", "uarm")


def defaults(name: str) -> dict[str, Any]:
    """The protocol's settings as configs/arm/settings/<name>.yaml has them: the one source of
    every default (the classes keep none), for a caller with no composed config (the bare
    simulated controller, a test)."""
    return config_file("arm", "settings", f"{name}.yaml")


def make_protocol(name: str, settings: Mapping[str, Any] | None = None) -> Protocol:
    """The protocol `name` with its settings (gripper codes, regexes, homing...): `settings`
    over the config file's defaults."""
    if name == "grbl":
        from pickplace.arm.protocols.grbl import Grbl as cls
    elif name == "acl":
        from pickplace.arm.protocols.acl import Acl as cls
    elif name == "uarm":
        from pickplace.arm.protocols.uarm import Uarm as cls
    else:
        raise ValueError(f"protocol={name!r}: choose one of {', '.join(NAMES)}")
    return cls(**{**defaults(name), **dict(settings or {})})
