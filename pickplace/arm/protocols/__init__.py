"""Wire protocols: each turns moves into lines and parses replies (totally: never raises)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pickplace.arm.protocols.base import Protocol, Reply, Step

__all__ = ["Protocol", "Reply", "Step", "make_protocol", "NAMES"]
NAMES = ("grbl", "acl", "uarm")


def make_protocol(name: str, settings: Mapping[str, Any] | None = None) -> Protocol:
    """The protocol `name` with its settings (gripper codes, regexes, homing...)."""
    if name == "grbl":
        from pickplace.arm.protocols.grbl import Grbl as cls
    elif name == "acl":
        from pickplace.arm.protocols.acl import Acl as cls
    elif name == "uarm":
        from pickplace.arm.protocols.uarm import Uarm as cls
    else:
        raise ValueError(f"protocol={name!r}: choose one of {', '.join(NAMES)}")
    return cls(**dict(settings or {}))
