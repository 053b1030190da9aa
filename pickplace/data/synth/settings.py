"""The generator's typed settings from its Hydra config (configs/synth.yaml + configs/look/)."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from omegaconf import DictConfig, ListConfig

from pickplace import CONFIG_DIR
from pickplace.data.synth.generate import SynthConfig
from pickplace.data.synth.scene import Look, as_classes, as_kinds
from pickplace.data.synth.tray import TrayLook
from pickplace.errors import UserError

CONFIGS = Path(CONFIG_DIR)


def config_from(cfg: DictConfig) -> SynthConfig:
    """The typed settings from the composed Hydra config."""
    try:
        look = _tray_look(cfg) if cfg.look.get("name") == "tray" else Look(
            px_per_cm=float(cfg.px_per_cm),
            size_spread=float(cfg.look.size_spread),
            lead_len_cm=tuple(cfg.look.lead_len_cm),
            lead_w_cm=float(cfg.look.lead_w_cm),
            blue_resistor_share=float(cfg.look.blue_resistor_share),
            shadow=float(cfg.look.shadow),
            lighting=float(cfg.look.lighting),
            noise=tuple(cfg.look.noise),
            blur=tuple(cfg.look.blur),
            jpeg_quality=tuple(int(q) for q in cfg.look.jpeg_quality),
            tilt_deg=float(cfg.look.tilt_deg),
            classes=_classes(cfg.look.get("classes")),
            kinds=_kinds(cfg.look.get("kinds")),
        )
        s = SynthConfig(
            seed=int(cfg.seed),
            n_train=cfg.n_train,
            n_scenes=cfg.n_scenes,
            n_scene_objects=cfg.n_scene_objects,
            touch_share=float(cfg.touch_share),
            distractors_per_scene=cfg.distractors_per_scene,
            n_train_other=cfg.n_train_other,
            workspace_cm=tuple(float(v) for v in cfg.workspace_cm),
            train_size_cm=tuple(float(v) for v in cfg.train_size_cm),
            gap_cm=float(cfg.gap_cm),
            look=look,
            markers=bool(cfg.markers),
            marker_cm=float(cfg.marker_cm),
        )
        s.validate()
    except (TypeError, ValueError) as e:
        raise UserError(str(e)) from None
    return s


def _tray_look(cfg: DictConfig) -> TrayLook:
    """look=tray's settings: every key of configs/look/tray.yaml, lists as tuples."""
    keys = {k: tuple(v) if isinstance(v, ListConfig) else v for k, v in cfg.look.items()}
    keys["classes"] = _classes(keys.get("classes"))
    keys["kinds"] = _kinds(keys.get("kinds"))
    unknown = sorted(set(keys) - {f.name for f in fields(TrayLook)})
    if unknown:
        raise ValueError(f"look.{unknown[0]}: not a setting of look=tray (configs/look/tray.yaml)")
    return TrayLook(px_per_cm=float(cfg.px_per_cm), **keys)


def _classes(v):
    """look.classes: null, or a mapping {class: [kind, ...]}."""
    if v is not None and not isinstance(v, DictConfig):
        raise ValueError(f"look.classes={v!r}: give null or a mapping {{class: [kind, ...]}}, "
                         "e.g. {CAP: [ceramic], DIODE: [diode]}")
    return as_classes(v)


def _kinds(v):
    """look.kinds: null, or a mapping {kind: share}."""
    if v is not None and not (isinstance(v, DictConfig) and all(
            isinstance(w, int | float) and not isinstance(w, bool) for w in v.values())):
        raise ValueError(f"look.kinds={v!r}: give null or a mapping {{kind: share}}, "
                         "e.g. {diode: 1}")
    return as_kinds(v)


def look_config(look: str, overrides: list[str] | None = None) -> SynthConfig:
    """The settings `python -m pickplace.data.synth look=<look>` would use (Hydra's Compose API),
    for making a named dataset on first use."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    ov = [f"look={look}", *(overrides or [])]
    if GlobalHydra.instance().is_initialized():  # inside a running command: its search path
        return config_from(compose("synth", overrides=ov))  # is the same configs/ folder
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return config_from(compose("synth", overrides=ov))
