"""`python -m pickplace.evaluate predictions=FILE.jsonl source=YOLO_ROOT [split=NAME] [out=DIR]
[classes=[CAP,RES]] [partial=auto|none|prefix] [pr_thresholds=[0.5,0.9,0.99]] [montage=true]`: the
paper's Table 2 for a detections file, each class's precision-recall curve and what a sorting robot
would do.

Writes `table2.md`, `metrics.json`, `table2.png` and `pr.png` to `out` (default `<stem>_eval/`
beside the predictions); `montage=true` adds `misses.png` and `false_picks.png`. Scoring,
loading and rendering live in `pickplace.evaluation` (`score.py`, `load.py`, `render.py`,
`montage.py`); this file only wires them to Hydra.
"""

from __future__ import annotations

import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pickplace.cli import hydra_main
from pickplace.data.audit import read_audit, resolve_audit
from pickplace.data.sources import list_source, read_names
from pickplace.detections import read_jsonl
from pickplace.errors import UserError
from pickplace.evaluation.lines import summary
from pickplace.evaluation.load import evaluate_split
from pickplace.evaluation.montage import write_montages
from pickplace.evaluation.pr import PR_THRESHOLDS
from pickplace.evaluation.render import write_outputs
from pickplace.evaluation.score import summarize


def options(cfg: DictConfig) -> tuple[list[str], dict[str, list[str]]]:
    """`classes` and `labelled_classes` as plain lists, validated."""
    classes = OmegaConf.to_container(cfg.classes, resolve=True) if cfg.classes else None
    if not isinstance(classes, list) or not all(isinstance(c, str) for c in classes):
        raise UserError(f"classes={cfg.classes}: give a list of class names, e.g. [CAP,RES]")
    mapping = OmegaConf.to_container(cfg.labelled_classes, resolve=True) or {}
    if not isinstance(mapping, dict) or not all(isinstance(v, list) for v in mapping.values()):
        raise UserError("labelled_classes: map image-name patterns (3_* or 3_) to lists of classes")
    return classes, {str(k): v for k, v in mapping.items()}


def thresholds(cfg: DictConfig) -> list[float]:
    """`pr_thresholds` (the schema checked each is a share), sorted; the default when unset."""
    t = cfg.get("pr_thresholds")
    return sorted({float(v) for v in t}) if t else list(PR_THRESHOLDS)


def run(cfg: DictConfig) -> None:
    if cfg.predictions is None:
        raise UserError("predictions=FILE.jsonl is required")
    if cfg.source is None:
        raise UserError("source=YOLO_ROOT is required")
    classes, mapping = options(cfg)
    pred = Path(cfg.predictions)
    try:
        records = read_jsonl(pred)
        _, root, split = list_source(cfg.source, cfg.split)
        if root is None:
            raise UserError(f"source={cfg.source}: not a YOLO dataset root (no data.yaml)")
        only = read_names(cfg.only) if cfg.only else None
        a = resolve_audit(cfg.audit, "audit")
        ev = evaluate_split(records, root, split, classes, str(cfg.partial), mapping, only,
                            read_audit(a) if a else None)
    except (ValueError, FileNotFoundError) as e:
        raise UserError(str(e)) from None
    if records and len(ev.missing) == len(ev.scenes):
        raise UserError(f"{pred}: no line names an image of split {split} in {root}")
    for w in ev.warnings:
        print(f"evaluate: warning: {w}", file=sys.stderr)
    out = Path(cfg.out) if cfg.out else pred.with_name(pred.stem + "_eval")
    extra = {"predictions": str(pred), "source": str(root), "split": split,
             "audit": None if a is None else str(a)}
    m = summarize(ev, extra, thresholds(cfg))
    try:
        write_outputs(out, m)
        if cfg.montage:
            write_montages(out, ev.frames, ev.paths, classes)
    except OSError as e:
        raise UserError(f"out={out}: cannot write there ({e.strerror or e})") from None
    print(summary(m, out))
    if cfg.montage:
        print(f"  montages of the misses and false picks: {out}/misses.png, {out}/false_picks.png")


def main() -> None:
    hydra_main("evaluate", run, "evaluate")


if __name__ == "__main__":
    main()
