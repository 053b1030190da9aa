"""An export folder and the user's overrides -> a ready Predictor (used by predict and deploy).

A classify export gives the extract-then-classify Predictor; a detect export (heatnet) the
DetectPredictor, optionally with `classifier=` (a classify export) labelling its boxes.
"""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

from pickplace.detections import OTHER
from pickplace.errors import UserError
from pickplace.runtime.bundle import BundleError, load_bundle
from pickplace.runtime.detector import DetectPredictor
from pickplace.runtime.predictor import Predictor
from pickplace.schema.given import say, setting


def _plain(cfg: Any, key: str):
    return OmegaConf.to_container(cfg[key], resolve=True) if cfg.get(key) else None


def _over(bundle, ws: dict | None) -> dict | None:
    """The user's workspace over the export's: a whole group (`workspace=NAME`) replaces every
    key, a lone `workspace.calibration=FILE` (predict's and deploy's only key by default) adds
    the camera's homography to the export's scale."""
    return None if not ws else {**bundle.meta["workspace"], **ws}


def unused(cfg: Any, detect: bool) -> list[str]:
    """The notes for settings of predict's or deploy's `cfg` that this export ignores (`detect`:
    a task=detect export, heatnet): said, since a run that drops them looks like one that used
    them. Settings left at their defaults (null; reject.enabled=true) are never noted."""
    out, w = [], f"weights={cfg.weights}"
    ex, rej = cfg.get("extractor"), cfg.get("reject") or {}
    thr, off = rej.get("threshold"), rej.get("enabled", True) is False
    if detect and ex is not None:
        out.append(f"{setting('extractor', ex.get('name'))} has no effect: {w} is a learned "
                   "detector (it finds its own boxes)")
    if detect and not cfg.get("classifier"):
        if off:
            out.append(f"reject.enabled=false has no effect: {w} is a learned detector without "
                       "classifier= (no reject: each peak is its heat's class)")
    elif off and thr is not None:
        out.append(f"{setting('reject.threshold', thr)} has no effect with "
                   "reject.enabled=false (the plain argmax)")
    return out


def detections_unused(cfg: Any) -> list[str]:
    """deploy with a detections .jsonl source (predict's output) runs no model: the settings
    that only shape one (weights, classifier, extractor, reject) are noted when given."""
    if not str(cfg.get("source")).endswith(".jsonl"):
        return []
    rej = cfg.get("reject") or {}
    got = [setting(k, cfg.get(k)) for k in ("weights", "classifier") if cfg.get(k) is not None]
    if cfg.get("extractor") is not None:
        got.append(setting("extractor", cfg.extractor.get("name")))
    if rej.get("threshold") is not None:
        got.append(setting("reject.threshold", rej["threshold"]))
    if rej.get("enabled", True) is False:
        got.append("reject.enabled=false")
    if not got:
        return []
    return [f"{' '.join(got)} {'has' if len(got) == 1 else 'have'} no effect: "
            f"source={cfg.source} holds detections already (no model runs)"]


def predictor_from(cfg: Any, prog: str | None = None) -> Predictor | DetectPredictor:
    """`cfg.weights` (an export folder), `cfg.threads`, and optional `extractor` / `workspace` /
    `reject` / `detector` / `classifier` overrides; a missing or inconsistent export, or one that
    does not fit `detector=`, is a UserError naming the file. Settings this export ignores are
    said on stderr as `<prog>: note: ...` (prog: deploy for a config with an arm, else predict)."""
    pred = _predictor(cfg)
    say(prog or ("deploy" if cfg.get("arm") is not None else "predict"),
        unused(cfg, pred.bundle.task == "detect"))
    return pred


def _predictor(cfg: Any) -> Predictor | DetectPredictor:
    if cfg.weights is None:
        raise UserError("weights=DIR (an export folder from pickplace.export) is required")
    detector = None if cfg.get("detector") == "auto" else cfg.get("detector")
    if int(cfg.threads) > 0:  # OpenCV's resizes and filters too: "one core" means one core
        import cv2

        cv2.setNumThreads(int(cfg.threads))
    try:
        bundle = load_bundle(cfg.weights, int(cfg.threads))
        ex, ws, rej = _plain(cfg, "extractor"), _plain(cfg, "workspace"), _plain(cfg, "reject")
        if bundle.task != "detect":
            if detector == "learned":
                raise UserError(f"detector=learned: weights={cfg.weights} is a classifier export;"
                                " give a task=detect export (heatnet), the classifier as "
                                "classifier=DIR")
            if cfg.get("classifier"):
                raise UserError("classifier= relabels a learned detector's boxes: weights= must "
                                "then be a task=detect export")
            return Predictor(bundle, ex, _over(bundle, ws), rej)
        if detector not in (None, "learned"):
            raise UserError(f"detector={detector}: weights={cfg.weights} is a learned detector "
                            "(heatnet) export; use detector=learned")
        clf = None
        if cfg.get("classifier"):
            cb = load_bundle(cfg.classifier, int(cfg.threads))
            if cb.task != "classify":
                raise UserError(f"classifier={cfg.classifier}: not a classifier export")
            clf = Predictor(cb, ex, _over(cb, ws), rej)
        # Without a classifier, reject.threshold is the one peak threshold of every class.
        thr = None
        if clf is None and rej and rej.get("threshold") is not None:
            thr = {c: float(rej["threshold"]) for c in bundle.classes}
        return DetectPredictor(bundle, _over(bundle, ws), thr, clf)
    except (BundleError, ValueError, TypeError) as e:
        raise UserError(str(e)) from None


def decides(pred: Predictor | DetectPredictor, detector: str, classifier: str | None,
            n_other: int) -> str:
    """How `pred` found and labelled, as predict's last line says it: `(pipeline), 14 rejected
    as OTHER (below CAP 0.261, RES 0.629)`, or a heatnet's peak thresholds and its classifier."""
    learned = pred.bundle.task == "detect"
    kind = ("learned" if learned else "pipeline") if detector == "auto" else detector
    thr = pred.classifier.thresholds if learned and pred.classifier else pred.thresholds
    rej = (f", {n_other} rejected as {OTHER} (below " + ", ".join(
        f"{c} {v:.3f}" for c, v in thr.items()) + ")") if thr else ", no reject (argmax)"
    if learned:
        rej = ", heat peaks above " + ", ".join(
            f"{c} {v:.2f}" for c, v in pred.thresholds.items()) + (
            f", relabelled by classifier={classifier}{rej}" if pred.classifier else "")
    return f"({kind}){rej}"
