"""`python -m pickplace.extract source=IMAGE|FOLDER|YOLO_ROOT [split=] extractor=paper|robust
out=FILE.jsonl [save_images=true] [debug=true]`: find every object; detections JSONL, labels null.

`debug=true` also saves the stage pictures of the paper's Figs. 3-8 (gray, binary, edges, dilated,
filled, boxes; the robust extractor's own stages) for one image (`debug_image=` index).
"""

from __future__ import annotations

import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pickplace.cli import hydra_main
from pickplace.data.sources import keep_only, list_source, read_each, read_names
from pickplace.detections import detection, draw, write_jsonl
from pickplace.errors import UserError
from pickplace.runtime.predictor import workspace_from
from pickplace.schema.given import notes, say, split_note
from pickplace.vision.extractors import make_extractor
from pickplace.vision.image import write_image, write_stages
from pickplace.vision.locate import WorkspaceSpec, locate


def workspace_spec(cfg: DictConfig) -> WorkspaceSpec:
    """The workspace settings of a composed config, validated (runtime's one reader of them)."""
    try:
        return workspace_from(OmegaConf.to_container(cfg, resolve=True))
    except (TypeError, ValueError) as e:
        raise UserError(str(e)) from None


def extractor_from(cfg: DictConfig, px_per_cm: float):
    try:
        return make_extractor(OmegaConf.to_container(cfg, resolve=True), px_per_cm)
    except (TypeError, ValueError) as e:
        raise UserError(f"extractor: {e}") from None


def debug_file(files: list[Path], index: int, what: str = "the source has") -> Path:
    """The image `debug_image=index` names; an index past the source's images is the user's
    error, said before any image is read (`what`: who holds the images, for the message)."""
    if not 0 <= index < len(files):
        raise UserError(f"debug_image={index}: {what} {len(files)} image"
                        f"{'s' if len(files) != 1 else ''} (0..{len(files) - 1})")
    return files[index]


def run(cfg: DictConfig) -> None:
    if cfg.source is None:
        raise UserError("source=IMAGE|FOLDER|YOLO_ROOT is required")
    ws = workspace_spec(cfg.workspace)
    ex = extractor_from(cfg.extractor, ws.px_per_cm)
    files, root, split = list_source(cfg.source, cfg.split)
    files = keep_only(files, read_names(cfg.only) if cfg.only else None, f"only={cfg.only}")
    held = f"only={cfg.only} leaves" if cfg.only else "the source has"
    debug_path = debug_file(files, int(cfg.debug_image), held) if cfg.debug else None
    say("extract", notes("extract", cfg) + split_note(cfg.split, cfg.source, root))
    out = Path(cfg.out)
    img_dir = out.with_name(out.stem + "_images")
    records, skipped, t_run = [], [], 0.0
    for path, bgr in read_each(files, "extract", skipped):
        t0 = time.perf_counter()
        found = locate(bgr, ex, ws)
        t_run += time.perf_counter() - t0
        dets = [detection(o.blob.bbox, o.center_px, o.center_cm, angle_deg=o.angle_deg)
                for o in found]
        h, w = bgr.shape[:2]
        records.append({"image": str(path), "width": w, "height": h, "detections": dets})
        if cfg.save_images:
            img_dir.mkdir(parents=True, exist_ok=True)
            write_image(img_dir / f"{Path(path).stem}.jpg", draw(bgr, dets))
        if path == debug_path:
            _, stages = ex.debug(bgr)
            dbg = out.with_name(out.stem + "_debug")
            write_stages(stages, dbg)
            print(f"extract: stage pictures of {path} in {dbg}/")
    if not records:
        raise UserError(f"source={cfg.source}: no image could be read")
    if debug_path is not None and str(debug_path) in skipped:
        say("extract", [f"debug_image={cfg.debug_image}: {debug_path} could not be read: no "
                        "stage pictures"])
    write_jsonl(out, records)
    n = sum(len(r["detections"]) for r in records)
    where = f" (split {split})" if split else ""
    print(
        f"extract: {len(records)} images{where}, {n} objects, extractor {ex.name}, "
        f"{1000 * t_run / len(records):.1f} ms/image -> {out}"
        + (f"; skipped {len(skipped)} unreadable file(s)" if skipped else "")
    )


def main() -> None:
    hydra_main("extract", run, "extract")


if __name__ == "__main__":
    main()
