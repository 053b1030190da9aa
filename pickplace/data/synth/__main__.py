"""`python -m pickplace.data.synth [out=DIR] [seed=N] [n_train=N] ...` (configs/synth.yaml)."""

from __future__ import annotations

import time
from collections import Counter

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.data.synth.generate import build, write
from pickplace.data.synth.settings import config_from
from pickplace.errors import UserError

__all__ = ["config_from", "main"]


def run(cfg: DictConfig) -> None:
    s = config_from(cfg)
    t0 = time.perf_counter()
    try:
        splits = build(s)
    except ValueError as e:
        raise UserError(str(e)) from None
    out = write(s, splits, cfg.out)
    n_obj = Counter(o["label"] for _, _, r, _ in splits["scenes"] for o in r["objects"])
    n_tr = Counter(o["label"] for _, _, r, _ in splits["train"] for o in r["objects"])
    print(
        f"synth: wrote {out} in {time.perf_counter() - t0:.1f} s: "
        f"train {len(splits['train'])} images with {sum(n_tr.values())} objects ({dict(n_tr)}), "
        f"scenes {len(splits['scenes'])} with {sum(n_obj.values())} objects ({dict(n_obj)})"
    )


def main() -> None:
    hydra_main("synth", run, "synth")


if __name__ == "__main__":
    main()
