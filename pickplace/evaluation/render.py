"""Writing Table 2: metrics.json (strict JSON), table2.md (ours beside the paper's), table2.png
and pr.png (each class's precision-recall curve)."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from pickplace.atomic import write_file
from pickplace.paper import TABLE2


def jsonable(x):
    """NaN -> null, numpy scalars -> Python numbers: strict JSON."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def pct(v) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{100 * v:.1f} %"


PARTIAL_NOTE = (
    " Frames label some classes only, so false_detections also counts detections of unboxed"
    " parts; per class precision below is measured on the frames that label the class."
)


def render_markdown(m: dict) -> str:
    """table2.md: per-scene rows, totals, ours beside the paper's totals, per class scores."""
    cm = m["center_error_cm_median"] is not None
    cols = [
        "scene",
        "image",
        "capacitors",
        "non_capacitors",
        "fe_accuracy",
        "tp",
        "tn",
        "overall_accuracy",
        "detections",
        "false_detections",
    ]
    cols += ["centre_err_cm"] if cm else []
    lines = [
        f"# Table 2: {m.get('predictions', 'predictions')} on {m.get('source', '?')} "
        f"(split {m.get('split', '?')})",
        "",
        f"capacitors = {m['classes'][0]}, non_capacitors = {', '.join(m['classes'][1:]) or '–'}; "
        f"partial labelling: {m['partial']}. An object is found when exactly one detection centre "
        "lies inside its box; overall_accuracy = (TP + TN) / found."
        + PARTIAL_NOTE
        * (m["partial"] == "prefix"),
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for r in m["scenes"]:
        img = r["image"] + ("" if r["predicted"] else " (no predictions)")
        vals = [
            r["scene"],
            img,
            r["capacitors"],
            r["non_capacitors"],
            fmt(r["fe_accuracy"], 2),
            r["tp"],
            r["tn"],
            fmt(r["overall_accuracy"]),
            r["detections"],
            r["false_detections"],
        ] + ([fmt(r["center_error_cm_median"])] if cm else [])
        lines.append("| " + " | ".join(str(v) for v in vals) + " |")
    tot = [
        "**total**",
        f"{m['images']} images",
        m["capacitors"],
        m["non_capacitors"],
        fmt(m["fe_accuracy"], 2),
        m["tp"],
        m["tn"],
        fmt(m["classifier_accuracy"]),
        m["detections"],
        m["false_detections"],
    ]
    tot += [fmt(m["center_error_cm_median"])] if cm else []
    lines += ["| " + " | ".join(str(v) for v in tot) + " |", ""]
    body = comparison_lines(m) + class_lines(m) + pr_lines(m) + sorting_lines(m)
    return "\n".join(lines + body + missing_lines(m)) + "\n"


def comparison_lines(m: dict) -> list[str]:
    p, t = m["paper"]["table2"], m["paper"]["text"]
    rows = [
        ("scenes", m["images"], p["scenes"], ""),
        ("objects present", m["objects"], p["objects"], ""),
        ("objects found", m["found"], p["found"], ""),
        ("TP + TN", m["tp"] + m["tn"], p["tp"] + p["tn"], ""),
        (
            "FE accuracy (found / present)",
            pct(m["fe_accuracy"]),
            pct(p["fe_accuracy"]),
            pct(t["fe_accuracy"]),
        ),
        (
            "FE accuracy, mean of scenes",
            pct(m["fe_accuracy_scene_mean"]),
            pct(p["fe_accuracy_scene_mean"]),
            "",
        ),
        (
            "classifier accuracy ((TP + TN) / found)",
            pct(m["classifier_accuracy"]),
            pct(p["classifier_accuracy"]),
            pct(t["classifier_accuracy"]),
        ),
        (
            "whole system ((TP + TN) / present)",
            pct(m["whole_system_accuracy"]),
            pct(p["whole_system_accuracy"]),
            pct(t["whole_system_accuracy"]),
        ),
    ]
    out = [
        "## Totals beside the paper's",
        "",
        "| | ours | paper, Table 2 (29 scenes) | paper, text |",
        "|---|---|---|---|",
    ]
    return out + [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows] + [""]


def class_lines(m: dict) -> list[str]:
    out = [
        "## Per class (each on the frames that label it)",
        "",
        "| class | frames | objects | detections | precision | recall |",
        "|" + "---|" * 6,
    ]
    for c, v in m["per_class"].items():
        out.append(
            f"| {c} | {v['frames']} | {v['objects']} | {v['detections']} | "
            f"{fmt(v['precision'])} | {fmt(v['recall'])} |"
        )
    return out + [""]


def pr_lines(m: dict) -> list[str]:
    """Each class called at the `pr_thresholds` (largest output c and p_c >= t), and as labelled."""
    out = [
        "## Precision and recall by threshold (each class on the frames that label it)",
        "",
        "A detection is called c when c is its largest output and p_c >= threshold; "
        "`as labelled` is the file's own labels. Curves: pr.png.",
        "",
        "| class | threshold | detections called | precision | recall |",
        "|" + "---|" * 5,
    ]
    for c, v in m["pr"].items():
        rows = [(fmt(r["threshold"], 2), r) for r in v["table"]]
        for t, r in rows + [("as labelled", v["operating_point"])]:
            out.append(f"| {c} | {t} | {r['called']} | {fmt(r['precision'])} | "
                       f"{fmt(r['recall'])} |")
    return out + [""]


SORTING_ROWS = [
    ("picks (labelled a scored class)", "picks"),
    ("sorted right (hit a part of its class)", "sorted_right"),
    ("sorted wrong (another class's part, or junk on a frame that labels its class)",
     "sorted_wrong"),
    ("unchecked (no labelled part, on a frame that does not label its class)", "unchecked"),
    ("left on the table (OTHER)", "left"),
    ("of those, on a labelled part", "left_parts"),
    ("of those, on junk", "left_junk"),
    ("unclassified (no label)", "unclassified"),
    ("labelled objects not sorted right", "objects_left"),
]


def sorting_lines(m: dict) -> list[str]:
    """What a robot binning each pick by its label does with every detection."""
    s = m["sorting"]
    out = [
        "## Sorting (every detection of every frame)",
        "",
        f"{s['detections']} detections, {s['objects']} labelled objects.",
        "",
        "| | count |",
        "|---|---|",
    ]
    return out + [f"| {a} | {s[k]} |" for a, k in SORTING_ROWS] + [""]


def missing_lines(m: dict) -> list[str]:
    if not m["missing_images"]:
        return []
    return [
        f"{len(m['missing_images'])} image(s) had no predictions line and count as "
        "all missed: " + ", ".join(m["missing_images"]),
    ]


def plot_png(m: dict) -> bytes:
    """table2.png: per-scene FE and overall accuracy, ours vs the paper's scenes, and totals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(m["scenes"])
    fig, axes = plt.subplots(3, 1, figsize=(min(max(8.0, 0.22 * n), 40.0), 10))
    x = np.arange(1, n + 1)
    paper = {r[0]: r for r in TABLE2}
    for ax, key, col in ((axes[0], "fe_accuracy", 3), (axes[1], "overall_accuracy", 6)):
        ours = [np.nan if r[key] is None else r[key] for r in jsonable(m["scenes"])]
        ax.bar(x - 0.2, ours, 0.4, label="ours")
        px = [k for k in x if k in paper]
        ax.bar(np.array(px) + 0.2, [paper[k][col] for k in px], 0.4, label="paper")
        ax.set(ylabel=key, ylim=(0, 1.05), xlim=(0.3, n + 0.7))
        ax.legend(loc="lower right", fontsize=8)
    axes[1].set_xlabel("scene")
    keys = ["fe_accuracy", "classifier_accuracy", "whole_system_accuracy"]
    k = np.arange(len(keys))
    for off, label, src in (
        (-0.27, "ours", m),
        (0.0, "paper Table 2", m["paper"]["table2"]),
        (0.27, "paper text", m["paper"]["text"]),
    ):
        axes[2].bar(
            k + off, [np.nan if src[q] is None else src[q] for q in keys], 0.27, label=label
        )
    axes[2].set_xticks(k, keys)
    axes[2].set(ylim=(0, 1.05), title="totals")
    axes[2].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def plot_pr(m: dict) -> bytes:
    """pr.png: per class precision against recall as the threshold falls, the `pr_thresholds`
    marked on each curve and the file's own labels (the operating point) as a star."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 5))
    for c, v in m["pr"].items():
        cur = v["curve"]
        nan = np.nan
        r = [nan if x is None else x for x in cur["recall"]]
        p = [nan if x is None else x for x in cur["precision"]]
        (line,) = ax.plot(r, p, label=f"{c} ({v['objects']} objects)")
        for row in v["table"]:
            if row["precision"] is not None and row["recall"] is not None:
                ax.plot(row["recall"], row["precision"], "o", ms=4, color=line.get_color())
                ax.annotate(f"{row['threshold']:g}", (row["recall"], row["precision"]),
                            textcoords="offset points", xytext=(4, -10), fontsize=7)
        op = v["operating_point"]
        if op["precision"] is not None and op["recall"] is not None:
            ax.plot(op["recall"], op["precision"], "*", ms=12, color=line.get_color(),
                    markeredgecolor="k", label=f"{c} as labelled")
    ax.set(xlabel="recall", ylabel="precision", xlim=(0, 1.02), ylim=(0, 1.02),
           title="precision-recall, each class on the frames that label it")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def write_outputs(out: Path, metrics: dict) -> dict[str, Path]:
    """metrics.json, table2.md, table2.png and pr.png in `out`, each written atomically."""
    clean = jsonable(metrics)
    text = json.dumps(clean, indent=1) + "\n"
    return {
        "metrics": write_file(out / "metrics.json", text.encode()),
        "table": write_file(out / "table2.md", render_markdown(clean).encode()),
        "figure": write_file(out / "table2.png", plot_png(clean)),
        "pr": write_file(out / "pr.png", plot_pr(clean)),
    }
