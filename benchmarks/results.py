"""What the benchmarks that write a results file share: the table, written whole, and the
project's commands run as a user runs them.

Each of them (`extract.py`, `extract_accuracy.py`, `deploy.py`, `synth.py`, `predict.py`,
`train.py`, `train_choices.py`, `calibrate.py`, `canny_agreement.py`, `seeds.py`, `gap.py`,
`preprocess.py`, `detect_errors.py`) prints its figures as it measures them, then writes one
markdown file under experiments/results/ that the docs include: the command line that measured
it, in italics, and the table.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from pickplace.atomic import write_file

ROOT = Path(__file__).resolve().parent.parent


def table(caption: str, header: list[str], rows: list[str], after: str = "") -> str:
    """`*caption*`, then the table with `header` and its `rows` ("| a | b |" lines), then
    `after` (a paragraph, or nothing)."""
    return (f"*{caption}*\n\n| {' | '.join(header)} |\n|{'---|' * len(header)}\n"
            + "".join(r + "\n" for r in rows) + after)


def pct(v: float | None) -> str:
    """A share as the tables print it, in %, one decimal; "—" where there is none (None, NaN)."""
    return "—" if v is None or v != v else f"{100 * v:.1f}"


def shown(path: Path) -> Path:
    """`path` as a caption shows it: relative to the repo when it lies inside."""
    p = Path(path).resolve()
    return p.relative_to(ROOT) if p.is_relative_to(ROOT) else p


def invocation(script: str, weights: Path) -> str:
    """How the caption says the run was made: `taskset -c 0 ` first when this process may use
    one core only."""
    pin = "taskset -c 0 " if len(os.sched_getaffinity(0)) == 1 else ""
    return f"{pin}.venv/bin/python benchmarks/{script} --weights {shown(weights)}"


def write(out: Path, text: str) -> None:
    """`text` into `out`, whole or not at all, and say where."""
    write_file(out, text.encode())
    print(f"wrote {out}")


def compose(name: str, overrides: list[str]):
    """configs/<name>.yaml with `overrides`, as `python -m pickplace.<name>` composes it (Hydra's
    Compose API; the `hydra` node left out)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from pickplace import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return hydra_compose(name, overrides=overrides)


def command(prog: str, module: str, *args: str) -> str:
    """`python -m module args` in the repo as a user runs it; its stdout. A failure ends the
    benchmark `prog` with the command and the tail of its stderr."""
    p = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True,
                       text=True)
    if p.returncode:
        sys.exit(f"{prog}: {module} {' '.join(args)} failed:\n{p.stderr[-2000:]}")
    return p.stdout
