"""model.pt, the one checkpoint format of every task: a plain dict, as torchvision's references
write it, saved and read only here.

Keys every task writes: `version`, `task` (classify | detect), `arch` (what `models.build`
makes), `state_dict`, `classes`, `thresholds`, `config` (the resolved run config), `metrics`.
A classifier adds `model`, `hidden`, `input_size`, `preprocess`; heatnet adds `channels` and
`px_per_cm`. Version 1 (no `version`, no `arch`, and no `task` for a classifier) was written
before this module; it still loads, its `arch` read from the keys it has.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torch import nn

from pickplace.atomic import write_file
from pickplace.errors import UserError
from pickplace.models import build

VERSION = 2


def save(path: Path, ck: dict[str, Any]) -> Path:
    """Write `ck` to `path` atomically, stamped with this format's version."""
    missing = {"task", "arch", "state_dict", "classes", "config", "metrics"} - set(ck)
    if missing:  # a writer's bug, not the user's
        raise ValueError(f"a checkpoint without {sorted(missing)}")
    return write_file(Path(path), lambda f: torch.save({**ck, "version": VERSION}, f))


def path_of(where: str | Path) -> Path:
    """The model.pt a run folder (or a model.pt path) names."""
    p = Path(where)
    return p / "model.pt" if p.is_dir() or not p.suffix else p  # the file's one name


def load(where: str | Path, what: str = "run",
         hint: str = "train with final_model=true") -> dict[str, Any]:
    """The checkpoint of a run folder (its model.pt) or of a model.pt file. A missing, unreadable,
    foreign or newer file is a UserError naming `what=where`."""
    path = path_of(where)
    if not path.is_file():
        raise UserError(f"{what}={where}: no model.pt there ({hint})")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a truncated or foreign file: say which, not how pickle failed
        raise UserError(f"{what}={path}: not a pickplace checkpoint ({type(e).__name__})") from None
    if not isinstance(ck, dict) or "state_dict" not in ck or "classes" not in ck:
        raise UserError(f"{what}={path}: not a pickplace checkpoint (no state_dict/classes)")
    if int(ck.get("version", 1)) > VERSION:
        raise UserError(f"{what}={path}: checkpoint version {ck['version']}, newer than this "
                        f"pickplace reads ({VERSION}): update pickplace")
    ck.setdefault("task", "detect" if ck.get("model") == "heatnet" else "classify")
    return ck


def arch_of(ck: dict[str, Any]) -> dict[str, Any]:
    """The network a checkpoint holds: its `arch`, or a version-1 one's from the keys it has."""
    if "arch" in ck:
        return ck["arch"]
    model = (ck.get("config") or {}).get("model") or {}
    if ck["task"] == "detect":
        return {"name": "heatnet", "n_out": len(ck.get("channels", ck["classes"])),
                "channels": list(model["channels"]), "blocks": int(model["blocks"])}
    size, k = int(ck["input_size"]), len(ck["classes"])
    if ck.get("model") == "cnn":
        return {"name": "cnn", "n_out": k, "channels": list(model["channels"]), "size": size}
    if ck.get("model") == "mlp":
        return {"name": "mlp", "n_in": size * size, "hidden": int(ck["hidden"]), "n_out": k}
    raise UserError(f"checkpoint model {ck.get('model')!r} is unknown")


def network(ck: dict[str, Any]) -> nn.Module:
    """The trained network of a loaded checkpoint, in float32 evaluation mode."""
    net = build(arch_of(ck))
    net.load_state_dict(ck["state_dict"])
    return net.eval().float()


def finished(run_dir: Path, cfg: DictConfig) -> bool:
    """A previous run of exactly this config completed in `run_dir` (either task: its
    metrics.json is written last, after model.pt), so train skips it."""
    p = run_dir / "metrics.json"
    if not p.is_file() or (cfg.final_model and not path_of(run_dir).is_file()):
        return False
    try:
        old = json.loads(p.read_text())["config"]
    except (ValueError, KeyError):
        return False
    new = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in old.items() if k != "progress"} == {
        k: v for k, v in new.items() if k != "progress"
    }
