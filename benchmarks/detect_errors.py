"""What heatnet gets wrong, from `make detect`'s predictions: one file the heatnet page includes.

    .venv/bin/python benchmarks/detect_errors.py [--workdir experiments/detect]
        [--out experiments/results/detect_errors.md]

Real held-out capture runs: `pickplace.evaluate` on heatnet's detections, scored on the first
audit (the labels it trained on) and on the second look at these frames
(data/audits/partscounter.pass2.audit.json), each line with its false capacitor picks by what they
lie on (`per_class.CAP.false_picks`: no box, another class's box, or `shared`, a box holding two
centres) and its parts not found by how many centres their box holds
(`per_class.<c>.misses`); each evaluation, with its `misses.png` and `false_picks.png`
(`montage=true`), is left in the workdir as `heatnet_real_errors_audit/` and
`heatnet_real_errors_pass2/` (the photos have no license: the crops stay outside the repo). Tray
scenes: `benchmarks/touching.py`'s tables (found by centres, the
parts of neither class, and with the export each miss told by its heatmap). Needs `make detect`
(or `benchmarks/detect.py --rows heatnet`) to have run; without its files it says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import touching  # noqa: E402  (the tray tables)
from results import command, pct, shown, write  # noqa: E402
from sim2real import compose_train  # noqa: E402  (the roots and splits detect.py used)

SECOND = Path("data/audits/partscounter.pass2.audit.json")  # the second look (docs/audit.md)
DEFAULT_OUT = Path("experiments/results/detect_errors.md")


def scored(w: Path, src: list[str], audit: Path, name: str) -> dict:
    """evaluate's metrics.json for heatnet's real detections against `audit`, its montages
    beside it in `w / heatnet_real_errors_<name>`."""
    out = w / f"heatnet_real_errors_{name}"
    command("detect_errors", "pickplace.evaluate", f"predictions={w / 'heatnet_real.jsonl'}",
            *src, "partial=prefix", f"audit={audit}", "montage=true", f"out={out}")
    return json.loads((out / "metrics.json").read_text())


def real_table(w: Path, real, audits: dict[str, Path]) -> list[str]:
    src = [f"source={real.root}", f"split={real.split}", f"only={w / 'heldout_real.txt'}"]
    md = ["| scored on | parts | found % | found, nearest rule % | whole system % | CAP "
          "precision % | RES precision % | found but called OTHER | CAP false picks, by the box "
          "they lie on | not found: no centre / 2+ centres |",
          "|---|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for name, a in audits.items():
        m = scored(w, src, a, name)
        pc, fp = m["per_class"], m["per_class"]["CAP"]["false_picks"]
        miss = sum((Counter(pc[c]["misses"]) for c in pc), Counter())
        two = sum(v for k, v in miss.items() if k != "no centre")
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(fp.items(), key=lambda kv: -kv[1]))
        md.append(f"| {a} | {m['objects']} | {pct(m['fe_accuracy'])} | "
                  f"{pct(m['fe_accuracy_nearest'])} | {pct(m['whole_system_accuracy'])} | "
                  f"{pct(pc['CAP']['precision'])} | {pct(pc['RES']['precision'])} | "
                  f"{m['sorting']['left_parts']} | {sum(fp.values())}"
                  f"{': ' + kinds if kinds else ''} | {miss.get('no centre', 0)} / {two} |")
    return md


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, default=Path("experiments/detect"),
                    help="benchmarks/detect.py's run folder (relative: to the repo, as there)")
    ap.add_argument("--out", type=Path, default=None, help=f"default: the repo's {DEFAULT_OUT}")
    a = ap.parse_args(argv)
    out = a.out.resolve() if a.out else ROOT / DEFAULT_OUT
    os.chdir(ROOT)  # the configs' relative roots, as `make` runs the product
    w = a.workdir.resolve()
    need = [w / n for n in ("heatnet_real.jsonl", "heatnet_tray.jsonl", "heldout_real.txt",
                            "heatnet_export/model.onnx")]
    if missing := [p for p in need if not p.is_file()]:
        print(f"detect_errors: {shown(missing[0])} is missing: run `make detect` first; "
              "nothing was measured")
        return 0
    cfg = compose_train(["task=detect"])
    real, tray = cfg.data.sets.real, cfg.data.sets.tray
    audits = {"audit": Path(real.audit), "pass2": SECOND}
    head = f"*`.venv/bin/python benchmarks/detect_errors.py --workdir {shown(w)}`*"
    md = [head, "", f"Heatnet's detections on the held-out real capture runs "
          f"(`{shown(w / 'heatnet_real.jsonl')}`), scored by `pickplace.evaluate` on each "
          "audit:", "", *real_table(w, real, audits), "",
          f"On the synthetic tray scenes (`{shown(w / 'heatnet_tray.jsonl')}`), by the "
          "generator's `touching` flag:", "",
          *touching.tables(w / "heatnet_tray.jsonl", Path(tray.root), str(tray.scene_split),
                           tuple(cfg.data.classes), w / "heatnet_export")]
    write(out, "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
