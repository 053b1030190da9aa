"""`python -m pickplace.deploy weights=DIR source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|DETECTIONS.jsonl
arm=sim|grbl|acl|uarm [arm.port=...] [dry_run=true] [resume=true] [yes=true] [record=true]`

Frame -> detections (the torch-free Predictor) -> plan (transform, bins, heights, speed cap) ->
limits check of every target -> the arm through pyserial. `arm=sim` starts the simulated
controller behind a pty and drives it through the same serial code as a real port; at the end
it says how many objects went to which bin and checks that against the simulator's final state.
`record=true` also writes record.png and record.mp4 into `out`: every look's frame annotated
and the bins at the end (`pickplace/arm/record.py`); a dry run records nothing.
This file turns the config into objects; the cell (`pickplace/arm/cell.py`) does the rest.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pickplace.arm.cell import Cell, Faulted, Options, settings_for
from pickplace.arm.limits import LimitError, Limits, check_point
from pickplace.arm.planner import FitError, Heights, Transform, fit
from pickplace.arm.protocols import NAMES, make_protocol
from pickplace.arm.source import is_stream, jobs
from pickplace.cli import hydra_main
from pickplace.errors import UserError


def transform_from(t: dict) -> Transform:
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
    try:
        make_protocol(arm["protocol"], settings_for(arm))
    except (TypeError, ValueError) as e:
        raise UserError(f"arm.settings.{arm['protocol']}: {e}") from None
    return arm


def run(cfg: DictConfig) -> None:
    if cfg.source is None:
        raise UserError("source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|FILE.jsonl is required")
    passes = cfg.passes
    if isinstance(passes, bool) or not isinstance(passes, int) or passes < 1:
        raise UserError(f"passes={passes!r}: a whole number of looks >= 1")
    arm = arm_from(cfg)
    transform, limits = transform_from(arm["transform"]), limits_from(arm)
    heights = Heights(**{k: float(v) for k, v in arm["heights"].items()})
    try:
        check_point(limits, "arm.home", arm["home"])
        for lab, b in arm["bins"].items():
            check_point(limits, f"arm.bins.{lab}", b)
        home_yaw = float(arm.get("home_yaw", 0.0))
        if limits.a is not None and not (limits.a[0] <= home_yaw <= limits.a[1]):
            # every place turns the wrist back to it: out of range, no job could run
            raise LimitError(f"arm.home_yaw={home_yaw} outside arm.limits.a={list(limits.a)}")
    except LimitError as e:
        raise UserError(str(e)) from None
    predictor = None
    if not str(cfg.source).endswith(".jsonl") and cfg.weights is not None:
        from pickplace.runtime.load import predictor_from

        predictor = predictor_from(cfg)
        # a first inference is slow (allocations): not on a live frame
        predictor.warm()
    record = bool(cfg.record) and not cfg.dry_run  # frames are kept only to be drawn
    todo = jobs(cfg.source, predictor, int(cfg.frames), cfg.split, keep_frames=record)
    opts = Options(Path(cfg.out), passes, float(cfg.min_score), bool(cfg.dry_run),
                   bool(cfg.resume), bool(cfg["yes"]), cfg.scene, record)
    try:
        Cell(arm, transform, limits, heights, opts, predictor).run(todo, is_stream(cfg.source))
    except Faulted:  # the cell has said what stopped and how to resume
        raise SystemExit(3) from None


def main() -> None:
    hydra_main("deploy", run, "deploy")


if __name__ == "__main__":
    main()
