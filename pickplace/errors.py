"""The project's error types, in one place below every floor.

Library code raises these; only the entry points (`pickplace/cli.py`) turn them into one line and
exit status 2, so nothing below the entry points needs to import the CLI.
"""

from __future__ import annotations


class PickplaceError(Exception):
    """Base of the errors this package raises on purpose."""


class UserError(PickplaceError):
    """A mistake in what the user asked for; reported as one line, exit status 2."""


class ConfigError(UserError):
    """A config value out of its range or of the wrong type; the message names the key."""
