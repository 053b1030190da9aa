"""The studio's parts from its config (configs/studio.yaml): the dataset served, with what
proposes boxes on it, and the Cell page's console."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from omegaconf import DictConfig, OmegaConf

from pickplace.errors import UserError

if TYPE_CHECKING:  # the arm's code loads only for page=cell
    from pickplace.arm.console import Console


def proposer_from(cfg: DictConfig):
    """weights= as predict loads it, else the extractor's blobs."""
    from pickplace.studio.proposals import export_proposals, extractor_proposals

    if cfg.weights is not None:
        from pickplace.runtime.load import predictor_from

        pred = predictor_from(OmegaConf.create({"weights": cfg.weights, "threads": cfg.threads,
                                                "detector": "auto"}), "studio")
        return export_proposals(pred)
    from pickplace.vision.extractors import make_extractor

    return extractor_proposals(make_extractor(OmegaConf.to_container(cfg.extractor, resolve=True),
                                              float(cfg.data.px_per_cm)))


def data_from(cfg: DictConfig):
    """The dataset served, its audit checked now; None for page=cell with no dataset there."""
    from pickplace.data.sources import MADE, REPO, resolve_root
    from pickplace.studio.dataset import ReviewRule, StudioData
    from pickplace.studio.proposals import read_proposals

    s = cfg.studio
    if "root" not in cfg.data:  # data=mix: several roots
        raise UserError(f"data={cfg.data.name}: the studio serves one dataset; choose one of its "
                        "sets' data configs")
    given = Path(str(cfg.data.root)).expanduser()
    there = any((Path(b) / given / "data.yaml").is_file() for b in (Path.cwd(), REPO))
    if cfg.page in ("cell", "calibrate") and not there:
        return None  # the Cell page alone: no dataset is made for it
    if cfg.page == "capture" and cfg.data.name not in (*MADE, "partscounter") and not there:
        new_dataset(given, list(cfg.data.classes))
    root = resolve_root(cfg.data.root, cfg.data.name)
    try:
        fixed = read_proposals(s.proposals) if s.proposals is not None else None
        data = StudioData(root, Path(s.audit), cfg.data.exhaustive,
                          None if fixed is not None else proposer_from(cfg),
                          ReviewRule(float(s.review.confidence), float(s.review.support),
                                     float(s.review.iou)), fixed)
        data.audit()  # a malformed audit file is said now, not on the first request
    except ValueError as e:
        raise UserError(str(e)) from None
    return data


def new_dataset(root: Path, classes: list[str]) -> None:
    """page=capture on a folder with no dataset yet (absent or empty): a dataset of `classes`
    and OTHER to fill, so teaching a new part starts from an empty folder."""
    from pickplace.atomic import write_file
    from pickplace.data.yolo import data_yaml_text
    from pickplace.detections import OTHER

    if root.is_dir() and any(root.iterdir()):
        raise UserError(f"data.root={root}: not a dataset (no data.yaml) and not empty")
    names = [*classes, *([] if OTHER in classes else [OTHER])]
    try:
        root.mkdir(parents=True, exist_ok=True)
        write_file(root / "data.yaml", data_yaml_text(
            names, ["train"], "frames captured in pickplace's studio").encode())
    except OSError as e:
        raise UserError(f"data.root={root}: cannot make a dataset there ({e.strerror})") from None
    print(f"studio: a new dataset at {root} (classes {', '.join(names)})", flush=True)


def console_from(cfg: DictConfig) -> Console:
    """The Cell page's console from the studio's config: the arm's layout checked, the model
    loaded as deploy loads it (the export's own extractor: the studio's `extractor` proposes
    boxes, it is not the cell's), the source opened. UserError for the user's mistakes."""
    from pickplace.arm.console import Console
    from pickplace.arm.layout import layout_from, options_from
    from pickplace.arm.sim.process import truth_from

    if cfg.source is None:
        raise UserError(f"page={cfg.page} needs source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|"
                        "FILE.jsonl (the camera the cell watches)")
    truth = truth_from(cfg)  # a bad scene= is said before anything opens
    lay = layout_from(cfg)
    predictor = None
    if not str(cfg.source).endswith(".jsonl") and cfg.weights is not None:
        # no weights: the pages calibrate and jog, and Start says it has no model
        from pickplace.runtime.load import predictor_from

        keys = ("weights", "threads", "classifier", "reject", "workspace", "arm")
        predictor = predictor_from(OmegaConf.create({k: cfg[k] for k in keys}), "studio")
        predictor.warm()
    opts = options_from(cfg, truth, dry_run=False, record=False)
    return Console(lay, predictor, str(cfg.source), opts, cfg.split, int(cfg.frames),
                   int(cfg.studio.cell.tail))
