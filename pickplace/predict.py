"""`python -m pickplace.predict weights=DIR source=IMAGE|FOLDER|YOLO_ROOT [split=NAME]
[detector=auto|pipeline|labels|learned] [classifier=DIR]
[extractor=...] out=FILE.jsonl [save_images=true]`

Classified detections in the JSONL contract, with onnxruntime, numpy and OpenCV only: this module
and everything it imports stay clear of torch, so it runs on a small robot PC.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.data.sources import keep_only, list_source, read_each, read_names
from pickplace.data.yolo import class_pixel_boxes
from pickplace.detections import OTHER, draw, write_jsonl
from pickplace.errors import UserError
from pickplace.runtime.load import decides, predictor_from
from pickplace.schema.given import say, setting, split_note
from pickplace.vision.image import write_image


def _labels_note(cfg: DictConfig) -> list[str]:
    """detector=labels classifies the label boxes: an extractor given then finds nothing, and
    an audit (which only changes label boxes) does nothing for the other detectors."""
    if cfg.detector != "labels":
        return [f"audit={cfg.audit} has no effect without detector=labels"] if cfg.get(
            "audit") else []
    if not cfg.get("extractor"):
        return []
    return [f"{setting('extractor', cfg.extractor.name)} has no effect with detector=labels "
            "(the label boxes are classified)"]


def run(cfg: DictConfig) -> None:
    if cfg.source is None:
        raise UserError("source=IMAGE|FOLDER|YOLO_ROOT is required")
    t_start = time.perf_counter()
    pred = predictor_from(cfg, "predict")
    files, root, split = list_source(cfg.source, cfg.split)
    files = keep_only(files, read_names(cfg.only) if cfg.only else None, f"only={cfg.only}")
    say("predict", split_note(cfg.split, cfg.source, root) + _labels_note(cfg))
    names, audit = None, None
    if cfg.detector == "labels":
        if root is None:
            raise UserError("detector=labels needs source= to be a YOLO dataset root")
        from pickplace.data.audit import read_audit, resolve_audit
        from pickplace.data.yolo import read_data_yaml

        names = read_data_yaml(root)["names"]
        try:
            a = resolve_audit(cfg.get("audit"), "audit")
            audit = read_audit(a) if a else None
        except (ValueError, FileNotFoundError) as e:
            raise UserError(str(e)) from None
    out = Path(cfg.out)
    img_dir = out.with_name(out.stem + "_images")
    records, per_frame, first = [], [], None
    skipped: list[str] = []
    for path, bgr in read_each(files, "predict", skipped):
        h, w = bgr.shape[:2]
        t0 = time.perf_counter()
        if names is None:
            dets = pred.frame(bgr)
        else:
            try:
                boxes = class_pixel_boxes(root, split, path, w, h, pred.bundle.classes, names,
                                          audit)
            except ValueError as e:  # a malformed label file: reported, that image skipped
                if len(files) == 1:
                    raise UserError(str(e)) from None
                print(f"predict: skipped {e}", file=sys.stderr)
                skipped.append(str(path))
                continue
            dets = pred.boxes(bgr, boxes)
        per_frame.append(time.perf_counter() - t0)
        first = first or time.perf_counter() - t_start
        records.append({"image": str(path), "width": w, "height": h, "detections": dets})
        if cfg.save_images:
            img_dir.mkdir(parents=True, exist_ok=True)
            write_image(img_dir / f"{Path(path).stem}.jpg", draw(bgr, dets))
    if not records:
        raise UserError(f"source={cfg.source}: no image could be read")
    write_jsonl(out, records)
    n = sum(len(r["detections"]) for r in records)
    n_other = sum(d["label"] == OTHER for r in records for d in r["detections"])
    per_frame.sort()
    med = 1000 * per_frame[len(per_frame) // 2]
    print(
        f"predict: {len(records)} images, {n} detections "
        f"{decides(pred, cfg.detector, cfg.classifier, n_other)}, first result "
        f"{first:.2f} s after start, median {med:.1f} ms/frame -> {out}"
        + (f"; skipped {len(skipped)} unreadable file(s)" if skipped else "")
    )


def main() -> None:
    hydra_main("predict", run, "predict")


if __name__ == "__main__":
    main()
