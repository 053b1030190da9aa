"""The job journal: one JSON line per event, fsync'd, so a stopped job says what was done.

Per pick: `planned`, `sent` (its first command left), `acknowledged` (every command answered),
`done` (motion ended, object released). Each command sent and answered is journalled too, so
the journal can be compared line by line with what the controller recorded. A job's `planned`
record names the image it was planned from (`image`), so that a resumed run can tell which of
its looks left a pick of unknown outcome: sent, never done (`unknown_picks`).
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

STATES = ("planned", "sent", "acknowledged", "done")


class Journal:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(self.path, "a")  # closed in close()
        # an abort from the console's thread journals its fault while the job's thread writes
        self.lock = threading.Lock()

    def write(self, sync: bool = True, **rec) -> None:
        """Append a record; `sync` makes it durable now (before a command leaves, say)."""
        rec = {"t": round(time.time(), 6), **rec}
        with self.lock:
            if self.f.closed:  # a late abort after the job ended: nothing left to journal
                return
            self.f.write(json.dumps(rec, default=list) + "\n")
            self.f.flush()
            if sync:
                os.fsync(self.f.fileno())

    def close(self) -> None:
        with self.lock:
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


def furthest(records: list[dict]) -> dict[tuple[str, str], str]:
    """The furthest state each pick of each job reached, keyed (job, pick)."""
    best: dict[tuple[str, str], str] = {}
    for r in records:
        if r.get("pick") and r.get("state") in STATES:
            key = (r.get("job"), r["pick"])
            if STATES.index(r["state"]) >= STATES.index(best.get(key, "planned")):
                best[key] = r["state"]
    return best


def pick_states(records: list[dict], job: str) -> dict[str, str]:
    """The furthest state each pick of `job` reached."""
    return {p: s for (j, p), s in furthest(records).items() if j == job}


def done_picks(records: list[dict], job: str) -> set[str]:
    return {p for p, s in pick_states(records, job).items() if s == "done"}


def unknown_picks(records: list[dict]) -> dict[tuple[str, str], dict]:
    """{(job, pick): what is known of it} for each pick sent (or acknowledged) and never done:
    its outcome is unknown, the part may be anywhere. The values hold `job`, `pick`, `label`,
    `state`, `image` (None in a journal from before it was written), the plan's `source_cm`,
    `target` and `bin`, `last`, the last command line that left for it, and `may_hold`: the
    jaws closed for it and never opened again, so they may hold its part."""
    plans: dict[str, tuple[str | None, dict]] = {}
    last: dict[tuple[str, str], str] = {}
    steps: dict[tuple[str, str], set] = {}  # the steps whose commands left, per pick
    for r in records:
        key = (r.get("job"), r.get("pick"))
        if r.get("event") == "pick" and r.get("pick") is None and r.get("state") == "planned":
            plans[key[0]] = (r.get("image"), {p.get("id"): p for p in r.get("picks", [])})
        elif r.get("event") == "cmd" and key[1] and r.get("state") == "sent":
            last[key] = r.get("line")
            steps.setdefault(key, set()).add(r.get("step"))
    out = {}
    for (job, pick), state in furthest(records).items():
        if state == "done":
            continue
        image, picks = plans.get(job, (None, {}))
        p = picks.get(pick, {})
        out[(job, pick)] = {"job": job, "pick": pick, "label": p.get("label"), "state": state,
                            "image": image, "source_cm": p.get("source_cm"),
                            "target": p.get("target"), "bin": p.get("bin"),
                            "last": last.get((job, pick)),
                            "may_hold": _may_hold(steps.get((job, pick), set()))}
    return out


def _may_hold(steps: set) -> bool:
    """The grip's commands left and the release's did not; a journal that does not name its
    steps (older than this) cannot tell, so its jaws may hold a part too."""
    if not steps:
        return False  # no command left for it: the jaws did not move
    if None in steps:
        return "release" not in steps
    return "grip" in steps and "release" not in steps
