"""The lines `python -m pickplace.evaluate` prints: the headline figures, then what a sorting
robot would have done (the files it writes say the rest: render.py)."""

from __future__ import annotations

from pathlib import Path

from pickplace.evaluation.render import pct


def sorting_line(s: dict) -> str:
    """What a robot sorting these detections would have done (`metrics.json`'s `sorting`)."""
    return (
        f"sorting: {s['picks']} picks, {s['sorted_right']} sorted right, {s['sorted_wrong']} "
        f"wrong bin, {s['unchecked']} unchecked; {s['left']} left on the table "
        f"({s['left_parts']} parts, {s['left_junk']} junk); {s['objects_left']} of "
        f"{s['objects']} objects not sorted right"
    )


def per_class_line(per_class: dict) -> str:
    """Each class's precision and recall (`metrics.json`'s `per_class`): `CAP P 96.1 % R 88.1 %`."""
    return ", ".join(f"{c} P {pct(v['precision'])} R {pct(v['recall'])}"
                     for c, v in per_class.items())


def summary(m: dict, out: Path) -> str:
    """Evaluate's summary of metrics `m`, written to `out`: counts, the paper's accuracies beside
    ours, sorting, and each class's precision and recall."""
    p = m["paper"]
    per = per_class_line(m["per_class"])
    return (
        f"evaluate: {m['images']} images, {m['objects']} objects, {m['found']} found, "
        f"{m['detections']} detections ({m['false_detections']} false); partial {m['partial']}\n"
        f"  FE accuracy {pct(m['fe_accuracy'])} (paper {pct(p['text']['fe_accuracy'])}), "
        f"classifier {pct(m['classifier_accuracy'])}, whole system "
        f"{pct(m['whole_system_accuracy'])} (paper {pct(p['text']['whole_system_accuracy'])})\n"
        f"  {sorting_line(m['sorting'])}\n"
        f"  {per} -> {out}/"
    )
