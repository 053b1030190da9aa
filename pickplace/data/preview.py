"""`python -m pickplace.data.preview root=DIR out=DIR`: dataset pictures for a person to look at.

A montage of training images and one scene with its body boxes, labels and centres in cm.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.data.pictures import annotate, montage, stage_montage
from pickplace.data.yolo import meta_path
from pickplace.errors import UserError
from pickplace.vision.image import write_image


def run(cfg: DictConfig) -> None:
    root, out = Path(cfg.root), Path(cfg.out)
    try:
        train = json.loads(meta_path(root, "train").read_text())
        scenes = json.loads(meta_path(root, "scenes").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise UserError(f"{root}: cannot read its meta ({e})") from None
    out.mkdir(parents=True, exist_ok=True)
    tiles = [cv2.imread(str(root / "images" / "train" / r["file"])) for r in train["images"][:32]]
    if tiles:
        # Cells at most 320 px wide: a look=tray frame is 1280 px, 8 of them a 10k px picture.
        f = min(320 / tiles[0].shape[1], 1.0)
        cell = (round(tiles[0].shape[1] * f), round(tiles[0].shape[0] * f))
        write_image(out / "train_montage.png", montage(tiles, 8 if f == 1 else 4, cell))
    if scenes["images"]:
        rec = scenes["images"][int(cfg.scene) % len(scenes["images"])]
        img = cv2.imread(str(root / "images" / "scenes" / rec["file"]))
        write_image(out / "scene_annotated.png", annotate(img, rec["objects"]))
        for name in cfg.stages:
            write_image(out / f"stages_{name}.png", stage_montage(img, name, scenes))
    print(
        f"preview: wrote {out}/train_montage.png, scene_annotated.png and the stage pictures "
        f"of {', '.join(cfg.stages) or 'no extractor'}"
    )


def main() -> None:
    hydra_main("preview", run, "preview")


if __name__ == "__main__":
    main()
