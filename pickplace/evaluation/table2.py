"""The paper's Table 2 for any detections file: per scene FE accuracy, TP, TN, overall accuracy.

An object is FOUND when exactly one detection centre lies inside its body box (`match.py`). Of the
found objects, a capacitor whose one detection says CAP is a TP and a non-capacitor whose one
detection says its own class is a TN. Per scene: overall accuracy = (TP + TN) / found; over all
scenes the whole system = (TP + TN) / objects present (the paper's figures: pickplace/paper.py).

Real frames may be labelled for one class only (partscounter: `3_*` frames box every CAP and no
RES, `1_*` the reverse). There a frame scores only the classes it labels: a RES detection on a `3_*`
frame lands on an unboxed part or on nothing, and we cannot tell which, so it counts for nobody.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pickplace.atomic import write_file
from pickplace.data.sources import keep_only
from pickplace.data.yolo import label_path, pixel_box, read_data_yaml, read_labels, split_images
from pickplace.evaluation.match import match_frame
from pickplace.paper import TABLE2, TABLE2_TOTALS, TEXT
from pickplace.vision.geometry import centres_in_boxes


def ratio(num: float, den: float) -> float:
    """num / den, NaN when there is nothing to divide by (written as null in JSON)."""
    return num / den if den else float("nan")


@dataclass(frozen=True)
class Frame:
    """One image: its labelled objects (classes it labels only) and its detections."""

    image: str
    boxes: np.ndarray  # (n, 4) body boxes [x, y, w, h] in the detections' pixels
    labels: tuple[str, ...]  # (n,) class of each box
    labelled: tuple[str, ...]  # the classes this frame labels (all of them unless partial)
    detections: list[dict] | None  # None: the predictions file has no line for this image
    centers_cm: np.ndarray | None = None  # (n, 2) true centres from meta, when known


@dataclass
class ClassCount:
    """One class on the frames that label it."""

    objects: int = 0  # labelled objects of the class
    correct: int = 0  # of those, found and their one detection carries the class
    detections: int = 0  # detections carrying the class
    hits: int = 0  # of those, the one hit of an object of the class

    def add(self, other: ClassCount) -> None:
        for k in ("objects", "correct", "detections", "hits"):
            setattr(self, k, getattr(self, k) + getattr(other, k))


@dataclass
class SceneScore:
    """A row of Table 2 plus what the extra columns need."""

    image: str
    labelled: tuple[str, ...]
    predicted: bool
    capacitors: int
    non_capacitors: int
    found: int
    tp: int
    tn: int
    detections: int
    false_detections: int
    per_class: dict[str, ClassCount]
    errors_px: np.ndarray
    errors_cm: np.ndarray | None

    @property
    def objects(self) -> int:
        return self.capacitors + self.non_capacitors

    @property
    def fe_accuracy(self) -> float:
        return ratio(self.found, self.objects)

    @property
    def overall_accuracy(self) -> float:
        return ratio(self.tp + self.tn, self.found)

    def row(self) -> dict:
        """The scene as metrics.json writes it."""
        return {
            "image": self.image,
            "predicted": self.predicted,
            "labelled_classes": list(self.labelled),
            "capacitors": self.capacitors,
            "non_capacitors": self.non_capacitors,
            "objects": self.objects,
            "found": self.found,
            "fe_accuracy": self.fe_accuracy,
            "tp": self.tp,
            "tn": self.tn,
            "overall_accuracy": self.overall_accuracy,
            "detections": self.detections,
            "false_detections": self.false_detections,
            "center_error_px_median": median(self.errors_px),
            "center_error_cm_median": None if self.errors_cm is None else median(self.errors_cm),
        }


def median(values: np.ndarray | None) -> float:
    return float(np.median(values)) if values is not None and len(values) else float("nan")


def one_detection(boxes: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(n_boxes,) the index of the one detection centre inside each box, or -1 (not found)."""
    inside = centres_in_boxes(boxes, centres)
    hits = match_frame(boxes, centres).hits
    if inside.shape[1] == 0:
        return np.full(len(hits), -1, int)
    return np.where(hits == 1, inside.argmax(axis=1), -1)


def score_frame(frame: Frame, classes: Sequence[str]) -> SceneScore:
    """Table 2's row for one frame; `classes[0]` is the paper's capacitor, the rest are not."""
    dets = frame.detections or []
    centres = np.array([d["center_px"] for d in dets], np.float64).reshape(-1, 2)
    one = one_detection(frame.boxes, centres)
    said = [d.get("label") for d in dets]
    truth = np.array(frame.labels, dtype=object)
    right = np.array([j >= 0 and said[j] == t for j, t in zip(one, truth, strict=True)], bool)
    is_cap = truth == classes[0]
    owned = {int(j) for j in one if j >= 0}
    return SceneScore(
        image=frame.image,
        labelled=frame.labelled,
        predicted=frame.detections is not None,
        capacitors=int(is_cap.sum()),
        non_capacitors=int((~is_cap).sum()),
        found=int((one >= 0).sum()),
        tp=int((right & is_cap).sum()),
        tn=int((right & ~is_cap).sum()),
        detections=len(dets),
        false_detections=len(dets) - len(owned),
        per_class={c: count_class(c, truth, right, one, said) for c in frame.labelled},
        errors_px=centre_errors(box_centres(frame.boxes), dets, one, "center_px"),
        errors_cm=None
        if frame.centers_cm is None
        else centre_errors(frame.centers_cm, dets, one, "center_cm"),
    )


def count_class(c: str, truth: np.ndarray, right: np.ndarray, one: np.ndarray, said) -> ClassCount:
    """Precision and recall counts of class c on a frame that labels c."""
    # A detection is a hit of c when it is the one detection of some object of class c; counted
    # per detection (one detection can be the one hit of two overlapping boxes).
    hit_dets = {int(j) for j, t in zip(one, truth, strict=True) if j >= 0 and t == c}
    return ClassCount(
        objects=int((truth == c).sum()),
        correct=int((right & (truth == c)).sum()),
        detections=sum(s == c for s in said),
        hits=sum(said[j] == c for j in hit_dets),
    )


def box_centres(boxes: np.ndarray) -> np.ndarray:
    return boxes[:, :2] + boxes[:, 2:] / 2


def centre_errors(true: np.ndarray, dets: list[dict], one: np.ndarray, key: str) -> np.ndarray:
    """Distance from each found object's true centre to its one detection's `key` centre."""
    errs = [
        np.hypot(*(np.asarray(dets[j][key], float) - true[i])) for i, j in enumerate(one) if j >= 0
    ]
    return np.asarray(errs, np.float64)


@dataclass
class Evaluation:
    """Scores of a split plus what the loader had to say about the inputs."""

    scenes: list[SceneScore]
    classes: list[str]
    partial: str
    warnings: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)  # images with no predictions line
    unknown: list[str] = field(default_factory=list)  # predictions lines for no image of the split


def summarize(ev: Evaluation, extra: Mapping | None = None) -> dict:
    """metrics.json: totals, per class precision/recall, every scene, the paper's figures."""
    s = ev.scenes
    objects, found = sum(x.objects for x in s), sum(x.found for x in s)
    right = sum(x.tp + x.tn for x in s)
    has_cm = any(x.errors_cm is not None for x in s)
    cm = [x.errors_cm for x in s if x.errors_cm is not None]
    return {
        **(extra or {}),
        "classes": ev.classes,
        "partial": ev.partial,
        "images": len(s),
        "objects": objects,
        "found": found,
        "detections": sum(x.detections for x in s),
        "false_detections": sum(x.false_detections for x in s),
        "capacitors": sum(x.capacitors for x in s),
        "non_capacitors": sum(x.non_capacitors for x in s),
        "tp": sum(x.tp for x in s),
        "tn": sum(x.tn for x in s),
        "fe_accuracy": ratio(found, objects),
        "classifier_accuracy": ratio(right, found),
        "whole_system_accuracy": ratio(right, objects),
        "fe_accuracy_scene_mean": ratio(
            sum(x.fe_accuracy for x in s if x.objects), sum(1 for x in s if x.objects)
        ),
        "per_class": per_class(ev),
        "center_error_px_median": median(np.concatenate([x.errors_px for x in s] or [[]])),
        "center_error_cm_median": median(np.concatenate(cm)) if has_cm else None,
        "missing_images": ev.missing,
        "unknown_images": ev.unknown,
        "paper": {"table2": TABLE2_TOTALS, "text": TEXT},
        "scenes": [dict(scene=k, **x.row()) for k, x in enumerate(s, 1)],
    }


def per_class(ev: Evaluation) -> dict[str, dict]:
    out = {}
    for c in ev.classes:
        tot, frames = ClassCount(), 0
        for x in ev.scenes:
            if c in x.per_class:
                tot.add(x.per_class[c])
                frames += 1
        out[c] = {
            "precision": ratio(tot.hits, tot.detections),
            "recall": ratio(tot.correct, tot.objects),
            "objects": tot.objects,
            "detections": tot.detections,
            "correct": tot.correct,
            "frames": frames,
        }
    return out


# --- reading a split -------------------------------------------------------------------------


def resolve_partial(
    images: Sequence[str], classes: Sequence[str], partial: str, mapping: Mapping[str, Sequence]
) -> tuple[str, dict[str, tuple[str, ...]]]:
    """('none'|'prefix', image name -> classes it labels). `auto`: prefix when all names match."""
    if partial not in ("auto", "none", "prefix"):
        raise ValueError(f"partial={partial!r}: choose auto, none or prefix")
    if partial == "auto":
        fits = bool(images) and all(any(n.startswith(k) for k in mapping) for n in images)
        partial = "prefix" if fits else "none"
    out = {}
    for name in images:
        keys = [k for k in mapping if partial == "prefix" and name.startswith(k)]
        # The longest prefix wins; a frame no prefix names is taken as fully labelled.
        want = set(mapping[max(keys, key=len)]) if keys else set(classes)
        out[name] = tuple(c for c in classes if c in want)
    return partial, out


def match_records(images: Sequence[Path], records: Sequence[dict]):
    """(image name -> record, warnings, unknown image strings): by file name, else by stem."""
    by_name = {p.name: p.name for p in images}
    by_stem = {p.stem: p.name for p in images}
    got, warnings, unknown = {}, [], []
    for rec in records:
        p = Path(rec["image"])
        name = by_name.get(p.name) or by_stem.get(p.stem)
        if name is None:
            unknown.append(rec["image"])
        elif name in got:
            warnings.append(f"{rec['image']}: a second line for {name}, ignored")
        else:
            got[name] = rec
    if unknown:
        more = f" (+{len(unknown) - 3} more)" if len(unknown) > 3 else ""
        warnings.append(
            f"{len(unknown)} predictions line(s) for images not in the split, ignored: "
            + ", ".join(unknown[:3])
            + more
        )
    return got, warnings, unknown


def read_meta(root: Path, split: str) -> dict[str, dict] | None:
    """meta/<split>.json (the synthetic generator's truth) by image file name, when present."""
    path = Path(root) / "meta" / f"{split}.json"
    if not path.is_file():
        return None
    try:
        meta = json.loads(path.read_text())
        return {Path(im["file"]).name: im for im in meta["images"]}
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a meta file with images[].file ({e})") from None


def read_frame(
    root: Path,
    split: str,
    image: Path,
    names: list[str],
    labelled: tuple[str, ...],
    rec: dict | None,
    meta: dict | None,
) -> tuple[Frame, str | None]:
    """One image's frame (boxes of the classes it labels) and a warning, if any."""
    size = rec or meta or {"width": 1, "height": 1}  # sizes matter only to place detections
    w, h = size["width"], size["height"]
    boxes = read_labels(root, split, image, w, h)
    for b in boxes:
        if b.cls >= len(names):
            lp = label_path(root, split, image)
            raise ValueError(f"{lp}: class id {b.cls} is not among data.yaml names {names}")
    keep = [k for k, b in enumerate(boxes) if names[b.cls] in labelled]
    centers, warning = None, None
    if meta is not None:
        objs = meta.get("objects", [])
        if len(objs) == len(boxes):
            centers = np.array([objs[k]["center_cm"] for k in keep], np.float64).reshape(-1, 2)
        else:
            warning = f"{image.name}: meta lists {len(objs)} objects, labels {len(boxes)}; no cm"
    frame = Frame(
        image=image.name,
        # The label box in whole pixels, as the model was trained on and is served for it.
        boxes=np.array([pixel_box(boxes[k].bbox, w, h) for k in keep], np.float64).reshape(-1, 4),
        labels=tuple(names[boxes[k].cls] for k in keep),
        labelled=labelled,
        detections=None if rec is None else rec["detections"],
        centers_cm=centers,
    )
    return frame, warning


def evaluate_split(
    records: Sequence[dict],
    root: str | Path,
    split: str,
    classes: Sequence[str],
    partial: str = "auto",
    mapping: Mapping[str, Sequence] | None = None,
    only: set[str] | None = None,
) -> Evaluation:
    """Score predictions records (the JSONL contract) against a YOLO split's labels.

    `only` (image names or stems) restricts the split, e.g. to a run's held-out frames."""
    root = Path(root)
    names = read_data_yaml(root)["names"]
    bad = [c for c in classes if c not in names]
    if not classes or bad:
        raise ValueError(f"classes={list(classes)}: {bad or 'none'} not in {root}/data.yaml names")
    images = keep_only(split_images(root, split), only)
    mode, labelled = resolve_partial([p.name for p in images], classes, partial, mapping or {})
    got, warnings, unknown = match_records(images, records)
    meta = read_meta(root, split)
    scenes = []
    for p in images:
        m = None if meta is None else meta.get(p.name)
        frame, warn = read_frame(root, split, p, names, labelled[p.name], got.get(p.name), m)
        warnings += [warn] if warn else []
        scenes.append(score_frame(frame, classes))
    missing = [p.name for p in images if p.name not in got]
    if missing:
        warnings.append(
            f"{len(missing)} image(s) without a predictions line, counted as all "
            f"missed: " + ", ".join(missing[:3]) + (" ..." if len(missing) > 3 else "")
        )
    return Evaluation(scenes, list(classes), mode, warnings, missing, unknown)


# --- writing ---------------------------------------------------------------------------------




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
    return "\n".join(lines + comparison_lines(m) + class_lines(m)) + "\n"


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
    if m["missing_images"]:
        out += [
            "",
            f"{len(m['missing_images'])} image(s) had no predictions line and count as "
            "all missed: " + ", ".join(m["missing_images"]),
        ]
    return out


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


def write_outputs(out: Path, metrics: dict) -> dict[str, Path]:
    """metrics.json, table2.md and table2.png in `out`, each written atomically."""
    clean = jsonable(metrics)
    text = json.dumps(clean, indent=1) + "\n"
    return {
        "metrics": write_file(out / "metrics.json", text.encode()),
        "table": write_file(out / "table2.md", render_markdown(clean).encode()),
        "figure": write_file(out / "table2.png", plot_png(clean)),
    }
