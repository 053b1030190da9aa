"""`python -m pickplace.data.bake data=... data.audit=FILE out=DIR` (configs/bake.yaml): the
dataset with its audit applied, as a plain YOLO copy in `out` (pickplace/data/bake/__init__.py)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.data.audit import read_audit, resolve_audit
from pickplace.data.bake import bake, changes, changes_line
from pickplace.data.sources import resolve_root
from pickplace.errors import UserError


def _inside(a: Path, b: Path) -> bool:
    return a == b or b in a.parents


def run(cfg: DictConfig) -> None:
    if "sets" in cfg.data:
        raise UserError(f"data={cfg.data.name}: a mix; bake one dataset (data=partscounter, ...)")
    try:
        root = resolve_root(cfg.data.root, cfg.data.name)
        a = resolve_audit(cfg.data.get("audit"))
        audit = read_audit(a) if a else {}
    except (ValueError, FileNotFoundError) as e:
        raise UserError(str(e)) from None
    out = Path(cfg.out).expanduser().resolve()
    if _inside(out, root.resolve()) or _inside(root.resolve(), out):
        raise UserError(f"out={cfg.out}: the dataset {root} itself (or around it); "
                        "bake into a folder of its own")
    try:
        n, k = bake(root, audit, out)
    except ValueError as e:  # a malformed data.yaml
        raise UserError(str(e)) from None
    print(f"bake: {n} frames ({k} audited) -> {cfg.out}")
    if audit:
        print(f"bake: {changes_line(changes(root, audit))}")


def main() -> None:
    hydra_main("bake", run, "bake")


if __name__ == "__main__":
    main()
