"""`python -m pickplace.data.synth [out=DIR] [seed=N] [n_train=N] ...` (configs/synth.yaml)."""

from __future__ import annotations

import time
from collections import Counter

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.data.synth.generate import SynthConfig, build, write
from pickplace.data.synth.scene import Look
from pickplace.errors import UserError


def config_from(cfg: DictConfig) -> SynthConfig:
    """The typed settings from the composed Hydra config."""
    try:
        look = Look(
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
        )
        s.validate()
    except (TypeError, ValueError) as e:
        raise UserError(str(e)) from None
    return s


def run(cfg: DictConfig) -> None:
    s = config_from(cfg)
    t0 = time.perf_counter()
    try:
        splits = build(s)
    except ValueError as e:
        raise UserError(str(e)) from None
    out = write(s, splits, cfg.out)
    n_obj = Counter(o["label"] for _, _, r, _ in splits["scenes"] for o in r["objects"])
    n_tr = Counter(r["objects"][0]["label"] for _, _, r, _ in splits["train"])
    print(
        f"synth: wrote {out} in {time.perf_counter() - t0:.1f} s: "
        f"train {len(splits['train'])} images ({dict(n_tr)}), "
        f"scenes {len(splits['scenes'])} with {sum(n_obj.values())} objects ({dict(n_obj)})"
    )


def main() -> None:
    hydra_main("synth", run, "synth")


if __name__ == "__main__":
    main()
