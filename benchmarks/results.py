"""What the benchmarks that write a results table share: the table, written whole.

Each of them (`extract.py`, `extract_accuracy.py`, `deploy.py`, `synth.py`, `predict.py`) prints
its figures as it measures them, then writes one markdown file under experiments/results/ that
the docs include: the command line that measured it, in italics, and the table.
"""

from __future__ import annotations

from pathlib import Path

from pickplace.atomic import write_file


def table(caption: str, header: list[str], rows: list[str], after: str = "") -> str:
    """`*caption*`, then the table with `header` and its `rows` ("| a | b |" lines), then
    `after` (a paragraph, or nothing)."""
    return (f"*{caption}*\n\n| {' | '.join(header)} |\n|{'---|' * len(header)}\n"
            + "".join(r + "\n" for r in rows) + after)


def write(out: Path, text: str) -> None:
    """`text` into `out`, whole or not at all, and say where."""
    write_file(out, text.encode())
    print(f"wrote {out}")
