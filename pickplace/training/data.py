"""The training crops a config asks for, as tensors, with the groups folds must keep whole."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from pickplace.data.crops import CropSet, CropSpec, load
from pickplace.data.folds import capture_runs
from pickplace.data.sources import resolve_root
from pickplace.errors import UserError


@dataclass
class TrainData:
    x: torch.Tensor  # (n, 1, size, size) float32 in [0, 1]
    y: torch.Tensor  # (n,) int64 class index; -1: a crop that is no class (a negative)
    t: torch.Tensor  # (n, K) float32 per-class targets 1/0, NaN where unknown (partial labels)
    classes: list[str]
    groups: np.ndarray | None  # (n,) capture run of each crop, or None
    crops: CropSet
    root: Path
    spec: CropSpec
    holdout: list[str] = field(default_factory=list)  # image names kept out of training


def holdout_images(files: list[str], runs: np.ndarray, share: float, seed: int) -> set[int]:
    """Whole capture runs (or single images), drawn by seed until `share` of the images."""
    if not 0 <= share < 1:
        raise UserError(f"data.holdout={share}: must lie in [0, 1)")
    if share == 0:
        return set()
    rng = np.random.default_rng(seed + 7919)  # not the folds' stream: a new seed, new holdout
    out: set[int] = set()
    for r in rng.permutation(np.unique(runs)):
        if len(out) >= share * len(files):
            break
        out |= set(np.nonzero(runs == r)[0].tolist())
    return out


def crop_spec(cfg: DictConfig, preprocess: str | None = None) -> CropSpec:
    """The CropSpec of a train config (optionally with another preprocessing, for sweeps)."""
    root = resolve_root(cfg.data.root, cfg.data.name)
    return CropSpec(
        root=str(root),
        split=str(cfg.data.split),
        classes=tuple(cfg.data.classes),
        crops=str(cfg.data.crops),
        extractor=OmegaConf.to_container(cfg.extractor, resolve=True),
        preprocess=preprocess or str(cfg.preprocess.method),
        size=int(cfg.preprocess.size),
        px_per_cm=float(cfg.data.px_per_cm),
        negatives=bool(cfg.data.get("negatives", False)),
        exhaustive=OmegaConf.to_container(cfg.data.exhaustive, resolve=True)
        if isinstance(cfg.data.get("exhaustive"), DictConfig)
        else str(cfg.data.get("exhaustive", "all")),
    )


def load_train_data(cfg: DictConfig, preprocess: str | None = None) -> TrainData:
    """Crops for training; a dataset that cannot train a classifier is a user error."""
    try:
        spec = crop_spec(cfg, preprocess)
        cs = load(spec, cfg.cache_dir, log=sys.stderr)
    except (ValueError, FileNotFoundError) as e:
        raise UserError(str(e)) from None
    name = cfg.data.name
    if len(cs.y) == 0:
        raise UserError(
            f"data={name}: no training crops in {spec.root} split {spec.split} ({cs.stats})"
        )
    present = np.unique(cs.y[cs.y >= 0])
    if len(present) == 0:
        raise UserError(f"data={name}: no training crops of the classes {cs.classes} in "
                        f"{spec.root} split {spec.split} ({cs.stats})")
    if len(present) < 2:
        only = cs.classes[int(present[0])]
        raise UserError(f"data={name}: every crop is {only}; a classifier needs two classes")
    if cfg.data.group_by == "run":
        runs = capture_runs(cs.files, float(cfg.data.run_gap_s))
    elif cfg.data.group_by == "none":
        runs = np.arange(len(cs.files))
    else:
        raise UserError(f"data.group_by={cfg.data.group_by!r}: choose none or run")
    held = holdout_images(cs.files, runs, float(cfg.data.get("holdout", 0.0)), int(cfg.seed))
    # Frames the dataset's own README says are mislabelled are dropped from training and holdout.
    bad = {i for i, f in enumerate(cs.files) if Path(f).stem in set(cfg.data.get("exclude") or [])}
    held -= bad
    keep = np.array([i not in held and i not in bad for i in cs.image], bool)
    cs = cs.subset(keep, holdout_images=len(held), excluded_images=len(bad),
                   holdout_crops=int(np.isin(cs.image, list(held)).sum()))
    # Folds keep groups whole: capture runs, or at least an image's crops (crops=both gives two).
    if cfg.data.group_by == "run":
        groups = runs[cs.image]
    elif spec.crops == "both":
        groups = cs.image.copy()
    else:
        groups = None
    x = torch.from_numpy(cs.x).unsqueeze(1)
    return TrainData(x, torch.from_numpy(cs.y), torch.from_numpy(cs.t), cs.classes, groups, cs,
                     Path(spec.root), spec, sorted(cs.files[i] for i in held))
