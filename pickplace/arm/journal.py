"""The job journal: one JSON line per event, fsync'd, so a stopped job says what was done.

Per pick: `planned`, `sent` (its first command left), `acknowledged` (every command answered),
`done` (motion ended, object released). Each command sent and answered is journalled too, so
the journal can be compared line by line with what the controller recorded.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

STATES = ("planned", "sent", "acknowledged", "done")


class Journal:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(self.path, "a")  # closed in close()

    def write(self, sync: bool = True, **rec) -> None:
        """Append a record; `sync` makes it durable now (before a command leaves, say)."""
        rec = {"t": round(time.time(), 6), **rec}
        self.f.write(json.dumps(rec, default=list) + "\n")
        self.f.flush()
        if sync:
            os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


def read(path: str | Path) -> list[dict]:
    """Journal records; a torn last line (power cut mid-write) is ignored, not fatal."""
    p = Path(path)
    if not p.is_file():
        return []
    out = []
    for line in p.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def pick_states(records: list[dict], job: str) -> dict[str, str]:
    """The furthest state each pick of `job` reached."""
    best: dict[str, str] = {}
    for r in records:
        if r.get("job") == job and r.get("pick") and r.get("state") in STATES:
            if STATES.index(r["state"]) >= STATES.index(best.get(r["pick"], "planned")):
                best[r["pick"]] = r["state"]
    return best


def done_picks(records: list[dict], job: str) -> set[str]:
    return {p for p, s in pick_states(records, job).items() if s == "done"}
