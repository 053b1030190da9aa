"""The cell's layout from deploy's config: the arm's settings checked, the workspace -> arm
transform (given, or fitted from touched point pairs) and the limits, before anything opens."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pickplace.arm.cell import Options, settings_for
from pickplace.arm.limits import LimitError, Limits, check_layout
from pickplace.arm.planner import FitError, Heights, Transform, fit
from pickplace.arm.protocols import NAMES, make_protocol
from pickplace.arm.workspace import given
from pickplace.detections import OTHER
from pickplace.errors import UserError


def transform_from(t: dict) -> Transform:
    """`arm.transform`: its file when one is given (arm/handeye.py), else fitted from its point
    pairs, else its numbers."""
    if t.get("file"):
        from pickplace.arm.handeye import read_transform

        tr = read_transform(t["file"])
        print(f"deploy: transform from {t['file']}")
        return tr
    return numbers(t)


def numbers(t: dict) -> Transform:
    """`arm.transform` without its file: on the sim, where the parts lie (its truth)."""
    if t.get("points_ws_cm") is not None or t.get("points_arm") is not None:
        try:
            tr, rms = fit(t["points_ws_cm"] or [], t["points_arm"] or [])
        except FitError as e:
            raise UserError(f"arm.transform: {e}") from None
        print(f"deploy: transform fitted from {len(t['points_arm'])} pairs, rms {rms:.2f} mm")
        return tr
    return Transform(tuple(t["offset"]), float(t["rotation_deg"]), float(t["scale"]),
                     bool(t["mirror"]))


def limits_from(arm: dict) -> Limits:
    lim = arm["limits"]
    reach = tuple(lim["reach"]) if lim.get("reach") is not None else None
    a = tuple(float(v) for v in lim["a"]) if lim.get("a") is not None else None
    return Limits(tuple(lim["x"]), tuple(lim["y"]), tuple(lim["z"]), reach,
                  float(arm["speed_cap"]), a)


def arm_from(cfg: DictConfig) -> dict[str, Any]:
    """`arm` as a plain dict, its protocol and home and bins checked before anything opens."""
    arm: dict[str, Any] = OmegaConf.to_container(cfg.arm, resolve=True)
    planner = cfg.get("planner") or {}
    if planner.get("orient") is not None:  # planner.orient=false: the name for it
        arm["orient"] = bool(planner["orient"])
    if arm["protocol"] not in NAMES:
        raise UserError(f"arm.protocol={arm['protocol']!r}: choose one of {', '.join(NAMES)}")
    if arm["port"] == "sim" and arm["protocol"] not in ("grbl", "acl"):
        raise UserError(f"arm.protocol={arm['protocol']}: the simulator speaks grbl and acl")
    if arm["port"] == "sim" and arm.get("world") == "physics" and not find_spec("pybullet"):
        raise UserError("arm.world=physics needs pybullet, which the base install leaves out: "
                        "pip install 'pickplace[sim]'")
    try:
        make_protocol(arm["protocol"], settings_for(arm))
    except (TypeError, ValueError) as e:
        raise UserError(f"arm.settings.{arm['protocol']}: {e}") from None
    return arm


@dataclass(frozen=True)
class Layout:
    """Everything the cell needs of the arm, checked: its settings, the workspace -> arm
    transform, the limits and the heights."""

    arm: dict[str, Any]
    transform: Transform
    limits: Limits
    heights: Heights
    world: Transform  # on the sim, where its parts lie: arm.transform without its file

    def bench(self):
        """The one factory of a run's controllers: the simulator behind `arm.port=sim`
        (arm/sim/bench.py), else None, and the cell opens the real arm's port itself."""
        if self.arm["port"] != "sim":
            return None
        from pickplace.arm.sim.bench import SimBench

        return SimBench(self.arm, self.world, self.heights)


def model_classes(predictor) -> list[str]:
    """The labels a loaded model can give (a detector with a classifier: the classifier's)."""
    inner = getattr(predictor, "classifier", None) or predictor
    return list(inner.bundle.meta["classes"])


def check_bins(bins: Mapping[str, Any], classes: Sequence[str]) -> list[str]:
    """A bin for a label the model never gives is a UserError (a typo would sort nothing into
    it, silently); returns a line per class with no bin, whose parts stay on the table."""
    for lab in bins:
        if lab not in classes and lab != OTHER:
            raise UserError(f"arm.bins.{lab}: the model does not know {lab} (its classes: "
                            f"{', '.join(classes)}; OTHER is the rest)")
    return [f"{c} has no bin in arm.bins: its parts are left on the table"
            for c in classes if c not in bins]


def layout_from(cfg: DictConfig) -> Layout:
    """The arm's layout from deploy's (or the Cell page's) config; home and bins inside the
    limits, or a UserError, before anything opens."""
    arm = arm_from(cfg)
    transform, limits = transform_from(arm["transform"]), limits_from(arm)
    heights = Heights(**{k: float(v) for k, v in arm["heights"].items()})
    try:
        check_layout(limits, arm["home"], arm["bins"], float(arm["home_yaw"]))
    except LimitError as e:
        raise UserError(str(e)) from None
    world = numbers(arm["transform"]) if arm["transform"].get("file") else transform
    return Layout(arm, transform, limits, heights, world)


def options_from(cfg: DictConfig, truth: tuple | None, **over: Any) -> Options:
    """A run's Options from its config (configs/cell/default.yaml, each key's one home);
    `truth`: scene='s objects as the caller read them; `over`: what the caller decides itself
    (the Cell page never dry-runs or records). A dry run records nothing."""
    kw = {"out": Path(cfg.out), "passes": int(cfg.passes), "min_score": float(cfg.min_score),
          "dry_run": bool(cfg.dry_run), "resume": bool(cfg.resume), "yes": bool(cfg["yes"]),
          "scene": cfg.scene, "record": bool(cfg.record) and not cfg.dry_run, "truth": truth,
          "workspace_given": given(cfg.workspace)}
    return Options(**{**kw, **over})
