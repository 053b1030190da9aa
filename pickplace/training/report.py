"""What a run leaves in its folder: metrics.json, model.pt and TensorBoard events.

Everything is written to a temporary file and renamed, so a killed run never leaves a half file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pickplace.atomic import write_file
from pickplace.training import checkpoint, reject, trainers
from pickplace.training.data import TrainData, holdout_file
from pickplace.training.kfold import ConfigResult, classify_arch


def confusion(y_true: np.ndarray, y_pred: np.ndarray, k: int) -> np.ndarray:
    """k x k counts, rows = truth, columns = prediction."""
    cm = np.zeros((k, k), np.int64)
    np.add.at(cm, (y_true, y_pred), 1)
    return cm


def thresholds(cfg: DictConfig, res: ConfigResult, data: TrainData) -> dict[str, Any]:
    """The reject section: per class the threshold reaching `reject.precision` on the CV
    predictions (`training/reject.py`), with the precision and recall it gives there."""
    target = float(cfg.reject.precision)
    t = data.t.numpy()[res.val_index]
    chosen = reject.choose(res.val_prob, t, data.classes, target)
    return {
        "precision_target": target,
        "thresholds": {c: th.threshold for c, th in chosen.items()},
        "cv": {c: th.row() for c, th in chosen.items()},
        "negatives": int((data.y.numpy() < 0).sum()),
    }


def metrics(cfg: DictConfig, res: ConfigResult, data: TrainData) -> dict[str, Any]:
    """The run's metrics.json: CV accuracy (mean, std, per fold), the reject thresholds, timing,
    the resolved config. The confusion matrix counts the crops that are one of the classes."""
    y = data.y.numpy()[res.val_index]
    cls = y >= 0
    cm = confusion(y[cls], res.val_pred[cls], len(data.classes))
    m = {
        "cv_accuracy_mean": res.mean,
        "cv_accuracy_std": res.std,
        "fold_accuracy": res.fold_acc,
        "train_seconds": res.seconds / max(res.batched_with, 1),
        "batch": {"configs": res.batched_with, "seconds": res.seconds},
        "classes": data.classes,
        "confusion": cm.tolist(),
        "n_crops": int(len(data.y)),
        "reject": thresholds(cfg, res, data),
        "crop_stats": data.crops.stats,
        "final_train_accuracy": res.final_history[-1]["train_acc"] if res.final_history else None,
        "stalled": stalled(res, data),
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    if data.sets:  # a mix: what each dataset gave (n_crops and crop_stats above are their sums)
        m["sets"] = sets_section(data)
    return m


def stalled(res: ConfigResult, data: TrainData) -> list[dict[str, Any]]:
    """The fits (`fold0`.., `final`) whose loss stopped moving far from where a fit gets
    (`trainers.stalls`); [] when none."""
    fits = {f"fold{f}": h for f, h in enumerate(res.histories)}
    if res.final_history:
        fits["final"] = res.final_history
    return trainers.stalls(fits, trainers.chance(data.y.numpy()))


def stall_note(rows: list[dict[str, Any]]) -> str:
    """`; stalled: ...` for a run's summary line, '' when no fit stalled."""
    if not rows:
        return ""
    return "; stalled: " + ", ".join(
        f"{r['fit']} loss flat at {r['loss']:.3g} from step {r['step']} "
        f"(train {100 * r['train_acc']:.0f} %)" for r in rows)


def sets_section(data: TrainData) -> dict[str, Any]:
    """Per set of a mix: its dataset, the crops it gave, and the file listing its holdout."""
    return {
        k: {
            "name": s.name,
            "root": str(s.root),
            "split": s.spec.split,
            "n_crops": s.n_crops,
            "crop_stats": s.stats,
            "holdout": holdout_file(k) if s.holdout else None,
        }
        for k, s in data.sets.items()
    }


def save_checkpoint(
    path: Path, cfg: DictConfig, res: ConfigResult, data: TrainData, m: dict
) -> Path:
    """model.pt of a classifier (training/checkpoint.py says the format)."""
    size, k = int(cfg.preprocess.size), len(data.classes)
    ckpt = {
        "task": "classify",
        "arch": classify_arch(cfg, res.hidden, size * size, k),
        "model": cfg.model.name,
        "state_dict": res.final_state,
        "hidden": res.hidden,
        "input_size": int(cfg.preprocess.size),
        "preprocess": {"method": res.preprocess, "size": int(cfg.preprocess.size)},
        "classes": data.classes,
        "thresholds": m["reject"]["thresholds"],  # export copies them into pickplace.json
        "config": OmegaConf.to_container(cfg, resolve=True),
        "metrics": {k: v for k, v in m.items() if k != "config"},
    }
    return checkpoint.save(path, ckpt)


def cv_outputs(res: ConfigResult, data: TrainData) -> bytes:
    """cv_outputs.jsonl: every crop's held-out outputs, one line per frame
    (`{"image", "crops": [{"bbox": [x, y, w, h] px, "target": [1/0/null per class], "cv":
    {class: p}}]}`). Folds keep capture runs whole, so each output comes from a model that never
    saw the frame: the studio's review queue reads them as out-of-fold proposals
    (`studio.proposals=`)."""
    rows: dict[int, list[dict]] = {}
    t = data.t.numpy()
    for i, p in zip(res.val_index, res.val_prob, strict=True):
        img = int(data.crops.image[i])
        rows.setdefault(img, []).append({
            "bbox": [int(v) for v in data.crops.box[i]],
            "target": [None if np.isnan(v) else float(v) for v in t[i]],
            "cv": {c: round(float(v), 4) for c, v in zip(data.classes, p, strict=True)}})
    return "".join(json.dumps({"image": data.crops.files[k], "crops": rows[k]}) + "\n"
                   for k in sorted(rows)).encode()


def write_metrics(path: Path, m: dict) -> Path:
    return write_file(path, lambda f: f.write((json.dumps(m, indent=1) + "\n").encode()))


def tensorboard(
    run_dir: Path, cfg: DictConfig, res: ConfigResult, data: TrainData, m: dict
) -> None:
    """Loss and accuracy per fold per step, hparams with the final metrics, the confusion matrix
    and a grid of misclassified crops."""
    from torch.utils.tensorboard import SummaryWriter
    from torch.utils.tensorboard.summary import hparams

    w = SummaryWriter(str(run_dir))
    try:
        for f, hist in enumerate(res.histories):
            for r in hist:
                for key in ("loss", "train_acc", "val_acc"):
                    if key in r:
                        w.add_scalar(f"fold{f}/{key}", r[key], r["step"])
        for r in res.final_history:
            w.add_scalar("final/loss", r["loss"], r["step"])
            w.add_scalar("final/train_acc", r["train_acc"], r["step"])
        hp = {
            "model": cfg.model.name,
            "optim": cfg.optim.name,
            "preprocess": res.preprocess,
            "hidden": res.hidden,
            "lam": float(cfg.lam),
            "data": cfg.data.name,
            "folds": int(cfg.folds),
            "seed": int(cfg.seed),
        }
        final = {"hparam/cv_accuracy_mean": res.mean, "hparam/cv_accuracy_std": res.std}
        # Written into this run's own file (add_hparams would open a new subfolder per call).
        for s in hparams(hp, final):
            w.file_writer.add_summary(s)
        for k, v in final.items():
            w.add_scalar(k, v, 0)
        w.add_figure("confusion_matrix", _confusion_figure(np.array(m["confusion"]), data.classes))
        # Per class the PR curve of the CV outputs over the crops whose target is known: what
        # the reject threshold was chosen on.
        t = data.t.numpy()[res.val_index]
        for k, c in enumerate(data.classes):
            known = ~np.isnan(t[:, k])
            if known.any():
                w.add_pr_curve(f"pr/{c}", t[known, k] >= 1, res.val_prob[known, k], 0)
        y = data.y.numpy()[res.val_index]
        wrong = res.val_index[(res.val_pred != y) & (y >= 0)]
        if len(wrong):
            import torchvision

            grid = torchvision.utils.make_grid(data.x[wrong[:64]], nrow=8, padding=2, pad_value=0.5)
            w.add_image("misclassified", grid, 0)
        w.add_text("config", "```\n" + OmegaConf.to_yaml(cfg) + "\n```", 0)
    finally:
        w.close()


def _confusion_figure(cm: np.ndarray, classes: list[str]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3.2, 3.2), dpi=100)
    ax.imshow(cm, cmap="Blues")
    for (i, j), v in np.ndenumerate(cm):
        ax.text(
            j, i, str(v), ha="center", va="center", color="white" if v > cm.max() / 2 else "black"
        )
    ax.set_xticks(range(len(classes)), classes)
    ax.set_yticks(range(len(classes)), classes)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    fig.tight_layout()
    return fig
