"""How far the parts stand out from their surround, real against synthetic: `pickplace.data.gap`'s
printed lines for the tray look as it ships and with its resistors paled, as one markdown file.

    .venv/bin/python benchmarks/gap.py [--out experiments/results/gap.md]

The pictures gap writes hold crops of the real photos, which never enter the repo: they go to
a temporary folder, and only the printed lines (sizes and contrast per class) are kept. The
pale look is built here, in that folder, with the command the docs print.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from results import ROOT, command, write

REAL = ROOT.parent / "shared" / "data" / "partscounter"
PALE = ["look=tray", "look.resistor_saturation=[0.05,0.4]"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "experiments" / "results" / "gap.md")
    args = ap.parse_args()
    if not (ROOT / "data" / "tray" / "data.yaml").is_file() or not REAL.is_dir():
        sys.exit("gap.py: needs data/tray (`make tray`) and ../shared/data/partscounter")
    parts = []
    with tempfile.TemporaryDirectory() as tmp:
        command("gap.py", "pickplace.data.synth", *PALE, f"out={tmp}/tray_pale")
        for name, synth, shown, made in (
            ("the tray look", "data/tray", "data/tray", ""),
            ("its resistors paled", f"{tmp}/tray_pale", "data/tray_pale",
             "; made by `python -m pickplace.data.synth look=tray out=data/tray_pale "
             "'look.resistor_saturation=[0.05,0.4]'`"),
        ):
            out = command("gap.py", "pickplace.data.gap", f"synth={synth}", f"real={REAL}",
                       f"out={tmp}/gap_{len(parts)}")
            lines = [ln for ln in out.splitlines() if ln.startswith("gap ") and ": " in ln]
            print(f"{name}:\n" + "\n".join(lines))
            parts.append(f"*{name}: `python -m pickplace.data.gap synth={shown} "
                         f"real=../shared/data/partscounter out=/tmp/gap`{made}*\n\n"
                         "```text\n" + "\n".join(lines) + "\n```\n")
    write(args.out, "*`.venv/bin/python benchmarks/gap.py`:*\n\n" + "\n".join(parts))


if __name__ == "__main__":
    main()
