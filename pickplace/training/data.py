"""The training crops a config asks for, as tensors, with the groups folds must keep whole.

`data` is one dataset (configs/data/synthetic.yaml and the like) or a mix of several under
`data.sets` (configs/data/mix.yaml): each set is cut with its own crop settings and kept out by its
own holdout, then the crops are concatenated. In a mix every crop has a group (its capture run
with group_by=run, else its image) and no group spans two sets.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from pickplace.data.audit import resolve_audit
from pickplace.data.crops import CropSet, CropSpec, load
from pickplace.data.folds import capture_runs
from pickplace.data.sources import resolve_root
from pickplace.errors import UserError
from pickplace.schema.rules import show


@dataclass
class SetInfo:
    """One dataset of a mix: where it came from and what it gave."""

    name: str  # its data.name
    root: Path
    spec: CropSpec
    n_crops: int  # crops it gives to training (after its holdout and exclusions)
    stats: dict[str, int]
    holdout: list[str]  # its image names kept out, as `only=` reads them with source=root


@dataclass
class TrainData:
    x: torch.Tensor  # (n, 1, size, size) float32 in [0, 1]
    y: torch.Tensor  # (n,) int64 class index; -1: a crop that is no class (a negative)
    t: torch.Tensor  # (n, K) float32 per-class targets 1/0, NaN where unknown (partial labels)
    classes: list[str]
    groups: np.ndarray | None  # (n,) capture run of each crop, or None
    crops: CropSet
    root: Path  # a mix: its first set's
    spec: CropSpec  # a mix: its first set's
    holdout: list[str] = field(default_factory=list)  # image names kept out (a mix: `set/name`)
    sets: dict[str, SetInfo] = field(default_factory=dict)  # a mix's datasets; {}: one dataset

    def holdout_files(self) -> dict[str, list[str]]:
        """The run folder's lists of held-out frames, for predict/evaluate `only=`: holdout.txt
        for one dataset; for a mix one holdout_<set>.txt per set that holds frames out (names in
        one file must all belong to one dataset root)."""
        if not self.sets:
            return {holdout_file("data"): self.holdout} if self.holdout else {}
        return {holdout_file(k): s.holdout for k, s in self.sets.items() if s.holdout}


def holdout_file(key: str) -> str:
    """The run folder's list of a dataset's held-out frames (predict/evaluate `only=`): one
    dataset's holdout.txt, or holdout_<set>.txt for a set of a mix."""
    return "holdout.txt" if key == "data" else f"holdout_{key}.txt"


def holdout_images(files: list[str], runs: np.ndarray, share: float, seed: int,
                   key: str = "data.holdout") -> set[int]:
    """Whole capture runs (or single images), drawn by seed until `share` of the images."""
    if not 0 <= share < 1:
        raise UserError(f"{key}={share}: must lie in [0, 1)")
    if share == 0:
        return set()
    rng = np.random.default_rng(seed + 7919)  # not the folds' stream: a new seed, new holdout
    out: set[int] = set()
    for r in rng.permutation(np.unique(runs)):
        if len(out) >= share * len(files):
            break
        out |= set(np.nonzero(runs == r)[0].tolist())
    return out


def crop_spec(cfg: DictConfig, preprocess: str | None = None,
              data: DictConfig | None = None) -> CropSpec:
    """The CropSpec of a train config (optionally with another preprocessing, for sweeps), for
    its dataset or for `data`, one set of a mix."""
    d = cfg.data if data is None else data
    root = resolve_root(d.root, d.name)
    return CropSpec(
        root=str(root),
        split=str(d.split),
        classes=tuple(d.classes),
        crops=str(d.crops),
        extractor=OmegaConf.to_container(cfg.extractor, resolve=True),
        preprocess=preprocess or str(cfg.preprocess.method),
        size=int(cfg.preprocess.size),
        px_per_cm=float(d.px_per_cm),
        negatives=bool(d.get("negatives", False)),
        exhaustive=OmegaConf.to_container(d.exhaustive, resolve=True)
        if isinstance(d.get("exhaustive"), DictConfig)
        else str(d.get("exhaustive", "all")),
        label_pad=tuple(float(v) for v in d.get("label_pad", None) or (0.0, 0.0)),
        audit=audit_path(d),
    )


def audit_path(d: DictConfig) -> str | None:
    """A data config's audit file (`data.audit`) as a path, or None (FileNotFoundError when it
    names no file)."""
    p = resolve_audit(d.get("audit"))
    return None if p is None else str(p)


def _crops(cfg: DictConfig, d: DictConfig, key: str, preprocess: str | None
           ) -> tuple[CropSpec, CropSet]:
    """One dataset's crops (from the cache when it has them); none at all is a user error."""
    try:
        spec = crop_spec(cfg, preprocess, d)
        cs = load(spec, cfg.cache_dir, log=sys.stderr)
    except (ValueError, FileNotFoundError) as e:
        # A set of a mix says which one: its messages name the dataset, not the key to fix.
        msg = str(e) if key == "data" else f"{key}: {e}".replace("data.root=", f"{key}.root=") \
            .replace("data.audit=", f"{key}.audit=")
        raise UserError(msg) from None
    if len(cs.y) == 0:
        raise UserError(
            f"{key}={d.name}: no training crops in {spec.root} split {spec.split} ({cs.stats})"
        )
    return spec, cs


def _two_classes(label: str, cs: CropSet, where: str) -> None:
    present = np.unique(cs.y[cs.y >= 0])
    if len(present) == 0:
        raise UserError(f"{label}: no training crops of the classes {cs.classes}{where}")
    if len(present) < 2:
        only = cs.classes[int(present[0])]
        raise UserError(f"{label}: every crop is {only}; a classifier needs two classes")
    missing = [c for k, c in enumerate(cs.classes) if k not in present]
    if missing:  # a class no dataset has (a typo, or data that does not name it)
        raise UserError(f"data.classes: no training crop of {missing[0]}{where}; the data's "
                        "classes are its data.yaml names")


def kept_out(d: DictConfig, key: str, files: list[str], seed: int,
             share: float | None = None) -> tuple[np.ndarray, set[int], set[int]]:
    """The dataset rules of both tasks, once: (each image's group, the images held out, the
    images excluded). A group is a capture run (group_by=run) or the image itself; whole groups
    are held out until `share` (data.holdout unless given) of the images; `exclude` names
    frames the dataset's own README says are mislabelled, dropped from training and holdout."""
    if d.group_by == "run":
        runs = capture_runs(files, float(d.run_gap_s))
    elif d.group_by == "none":
        runs = np.arange(len(files))
    else:
        raise UserError(f"{key}.group_by={d.group_by!r}: choose none or run")
    share = float(d.get("holdout", 0.0) if share is None else share)
    held = holdout_images(files, runs, share, seed, f"{key}.holdout")
    bad = {i for i, f in enumerate(files) if Path(f).stem in set(d.get("exclude") or [])}
    return runs, held - bad, bad


def _keep_out(cfg: DictConfig, d: DictConfig, key: str, cs: CropSet
              ) -> tuple[CropSet, np.ndarray, list[str]]:
    """The crops left for training after the dataset's holdout and excluded frames, the group of
    each (its image's run), and the names of the frames held out."""
    runs, held, bad = kept_out(d, key, cs.files, int(cfg.seed))
    keep = np.array([i not in held and i not in bad for i in cs.image], bool)
    cs = cs.subset(keep, holdout_images=len(held), excluded_images=len(bad),
                   holdout_crops=int(np.isin(cs.image, list(held)).sum()))
    return cs, runs[cs.image], sorted(cs.files[i] for i in held)


def _tensors(cs: CropSet) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    return torch.from_numpy(cs.x).unsqueeze(1), torch.from_numpy(cs.y), torch.from_numpy(cs.t)


def _load_one(cfg: DictConfig, preprocess: str | None) -> TrainData:
    spec, cs = _crops(cfg, cfg.data, "data", preprocess)
    _two_classes(f"data={cfg.data.name}", cs, f" in {spec.root} split {spec.split} ({cs.stats})")
    cs, runs, held = _keep_out(cfg, cfg.data, "data", cs)
    # Folds keep groups whole: capture runs, or at least an image's crops (crops=both gives two).
    groups = runs if cfg.data.group_by == "run" or spec.crops == "both" else None
    return TrainData(*_tensors(cs), cs.classes, groups, cs, Path(spec.root), spec, held)


def _load_mix(cfg: DictConfig, preprocess: str | None) -> TrainData:
    classes = list(cfg.data.classes)
    if not cfg.data.sets:
        raise UserError("data.sets: a mix needs at least one dataset")
    parts: dict[str, CropSet] = {}
    infos: dict[str, SetInfo] = {}
    groups = []
    for k, d in cfg.data.sets.items():
        key = f"data.sets.{k}"
        if "sets" in d:
            raise UserError(f"{key}: a mix inside a mix; list its datasets under data.sets")
        if list(d.classes) != classes:
            raise UserError(f"{key}.classes={show(list(d.classes))}: must equal data.classes "
                            f"{show(classes)} (one order)")
        spec, cs = _crops(cfg, d, key, preprocess)
        cs, runs, held = _keep_out(cfg, d, key, cs)
        # Group ids are image-local; moved past the images before them they never collide
        # (a run or an image id is below its set's image count).
        groups.append(runs + sum(len(p.files) for p in parts.values()))
        parts[k] = cs
        infos[k] = SetInfo(str(d.name), Path(spec.root), spec, len(cs.y), cs.stats, held)
    cs = CropSet.concat(parts)
    _two_classes(f"data={cfg.data.name}", cs, f" in any of its sets {list(parts)}")
    first = next(iter(infos.values()))
    held = sorted(f"{k}/{n}" for k, s in infos.items() for n in s.holdout)
    return TrainData(*_tensors(cs), cs.classes, np.concatenate(groups), cs, first.root,
                     first.spec, held, infos)


def is_mix(data: DictConfig) -> bool:
    """A data config that combines several datasets under `sets` (configs/data/mix.yaml)."""
    return "sets" in data


def load_train_data(cfg: DictConfig, preprocess: str | None = None) -> TrainData:
    """Crops for training; a dataset that cannot train a classifier is a user error."""
    return _load_mix(cfg, preprocess) if is_mix(cfg.data) else _load_one(cfg, preprocess)
