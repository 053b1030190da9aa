"""Assemble the synthetic dataset: splits, labels, meta, and an atomic write to disk."""

from __future__ import annotations

import json
import multiprocessing
import os
from collections.abc import Collection
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from pickplace.atomic import build_dir
from pickplace.data.synth.camera import apply
from pickplace.data.synth.defaults import synth
from pickplace.data.synth.markers import QUIET_CM, Markers
from pickplace.data.synth.parts import Part
from pickplace.data.synth.scene import (
    Look,
    as_classes,
    as_kinds,
    check_kinds,
    class_names,
    compose,
    keepout_area,
    kind_classes,
    place_scene,
    place_single,
    sample_part,
)
from pickplace.data.synth.sheet import SheetFrame
from pickplace.data.synth.tray import TrayLook, markers_misfit, tray_frame
from pickplace.data.yolo import data_yaml_text, format_label, meta_path
from pickplace.errors import UserError

# The settings that count things: each a whole number >= 0.
COUNTS = ("n_train", "n_train_other", "n_scenes", "n_scene_objects", "distractors_per_scene")


@dataclass(frozen=True)
class SynthConfig:
    """What to make; each default is configs/synth.yaml's, which says what every field means."""

    seed: int = synth("seed")
    n_train: int = synth("n_train")
    n_scenes: int = synth("n_scenes")
    n_scene_objects: int = synth("n_scene_objects")
    touch_share: float = synth("touch_share")
    distractors_per_scene: int = synth("distractors_per_scene")
    n_train_other: int = synth("n_train_other")
    workspace_cm: tuple[float, float] = synth("workspace_cm")
    train_size_cm: tuple[float, float] = synth("train_size_cm")
    gap_cm: float = synth("gap_cm")
    look: Look | TrayLook = Look(px_per_cm=synth("px_per_cm"))
    markers: bool = synth("markers")  # scenes: the four calibration markers at the corners
    marker_cm: float = synth("marker_cm")  # their side, black border included

    @property
    def tray(self) -> bool:
        """look=tray: phone frames of a tray on a desk instead of the paper's white sheet."""
        return isinstance(self.look, TrayLook)

    @property
    def framed(self) -> bool:
        """look=paper scenes seen by a camera on a desk (sheet.py), not the bare workspace."""
        return not self.tray and (self.markers or self.look.tilt_deg > 0)

    @property
    def marker_spec(self) -> Markers | None:
        """The scenes' markers, or None without them."""
        return Markers(self.workspace_cm, self.marker_cm) if self.markers else None

    def validate(self) -> None:
        """Raise ValueError naming the first setting that cannot make a dataset."""
        for name in COUNTS:
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ValueError(f"{name}={v!r}: must be a whole number >= 0")
        if self.n_scenes and self.n_scene_objects < self.n_scenes:
            raise ValueError(
                f"n_scene_objects={self.n_scene_objects}: need at least one per scene "
                f"(n_scenes={self.n_scenes})"
            )
        if not 0 <= self.touch_share <= 1:
            raise ValueError(f"touch_share={self.touch_share}: must lie in [0, 1]")
        for name in ("workspace_cm", "train_size_cm"):
            v = getattr(self, name)
            if len(v) != 2 or min(v) <= 0:
                raise ValueError(f"{name}={list(v)}: needs two sizes > 0 (width, height in cm)")
        if self.look.px_per_cm <= 0:
            raise ValueError(f"px_per_cm={self.look.px_per_cm}: must be > 0")
        lo, hi = self.look.lead_len_cm
        if not 0 <= lo <= hi:
            raise ValueError(f"lead_len_cm={[lo, hi]}: needs 0 <= min <= max")
        if not 0 <= self.look.size_spread < 1:
            raise ValueError(f"size_spread={self.look.size_spread}: must lie in [0, 1)")
        if self.markers and not (0 < self.marker_cm and 2 * self.marker_cm <= min(
                self.workspace_cm)):
            raise ValueError(f"marker_cm={self.marker_cm}: four markers must fit in "
                             f"workspace_cm={list(self.workspace_cm)} (at most half the "
                             "shorter side)")
        if self.tray:
            self.look.validate()
            why = markers_misfit(self.look, self.marker_spec) if self.markers else None
            if why:
                raise ValueError(why)
        else:
            if not 0 <= self.look.tilt_deg <= 30:
                raise ValueError(f"look.tilt_deg={self.look.tilt_deg}: must lie in [0, 30]")
            check_kinds(self.look.classes, self.look.kinds)

    @property
    def names(self) -> list[str]:
        """The dataset's class names in id order (data.yaml's): CAP, RES, OTHER unless
        look.classes names others."""
        return class_names(self.look.classes)


def size_px(size_cm, px_per_cm: float) -> tuple[int, int]:
    """Eq. 1-2: the workspace in pixels (width, height)."""
    w, h = (max(int(round(px_per_cm * s)), 1) for s in size_cm)
    return w, h


def _record(cfg: SynthConfig, name: str, img: np.ndarray, parts, boxes, touching,
            px_per_cm: float, extra=None, to_frame: np.ndarray | None = None):
    """The image's truth; `to_frame`: the plane px -> frame px homography of a framed scene."""
    objs, label, names = [], kind_classes(cfg.look.classes), cfg.names
    for i, (p, box) in enumerate(zip(parts, boxes, strict=True)):
        centre = [round(p.cx, 4), round(p.cy, 4)]
        if to_frame is not None:
            x, y = apply(to_frame, np.array([p.cx]), np.array([p.cy]))
            centre = [round(float(x[0]), 4), round(float(y[0]), 4)]
        objs.append(
            {
                "label": label[p.kind],
                "class_id": names.index(label[p.kind]),
                "kind": p.kind,
                "bbox": box,
                "center_px": centre,
                "center_cm": [round(p.cx / px_per_cm, 5), round(p.cy / px_per_cm, 5)],
                "angle_deg": round(float(np.degrees(p.angle)) % 180, 3),
                "touching": bool(touching[i]) if touching else False,
            }
        )
    h, w = img.shape[:2]
    return {"file": name, "width": w, "height": h, "objects": objs, **(extra or {})}


def make_train(cfg: SynthConfig, rng_seeds) -> list[tuple[str, np.ndarray, dict, int]]:
    """Single parts on white, half capacitors and half resistors (the paper's 312 photos)."""
    labels = ["CAP" if i % 2 == 0 else "RES" for i in range(cfg.n_train)]
    return [
        _photo(cfg, label, ss, f"train_{i:04d}")
        for i, (label, ss) in enumerate(zip(labels, rng_seeds, strict=True))
    ]


def make_train_other(cfg: SynthConfig, rng_seeds) -> list[tuple[str, np.ndarray, dict, int]]:
    """Single OTHER parts on white: what "neither class" looks like, to be learnt as class 2.

    Named train_other_NNNN: digits sort before letters, so they follow every train_NNNN photo.
    """
    return [_photo(cfg, "OTHER", ss, f"train_other_{i:04d}") for i, ss in enumerate(rng_seeds)]


def _photo(cfg: SynthConfig, label: str, seed, stem: str) -> tuple[str, np.ndarray, dict, int]:
    """One part of class `label` on white from its own seed -> (stem, image, record, quality)."""
    look = cfg.look
    w, h = size_px(cfg.train_size_cm, look.px_per_cm)
    rng = np.random.default_rng(seed)
    p = sample_part(rng, label, look)
    if 2 * 0.5 * np.hypot(p.length, p.width) + 4 > min(w, h):
        raise ValueError(f"train_size_cm={list(cfg.train_size_cm)}: too small to hold one part")
    spot = place_single(rng, p, h, w)
    img, boxes = compose(rng, [p], h, w, look)
    q = int(rng.integers(look.jpeg_quality[0], look.jpeg_quality[1] + 1))
    rec = _record(cfg, f"{stem}.jpg", img, [p], boxes, None, look.px_per_cm, {"position": spot})
    return stem, img, rec, q


# Discs scattered at random jam near 55 % of the plane (random sequential adsorption); the walls
# and 400 draws per part stop this placer earlier: on the default workspace 30 % of layouts fit
# when the parts' discs cover 45 % of it, none of 20 at 50 %. Past this share a request is
# refused at once instead of retried.
FILL_LIMIT = 0.5
LAYOUTS = 50  # fresh layouts drawn before giving up on a scene that should fit


class Layout(NamedTuple):
    """A scene's parts where they lie, before drawing."""

    parts: list[Part]
    touching: list[bool]  # per part: touches or overlaps another body
    rng: np.random.Generator  # the scene's stream after placement: light and noise draw on
    attempt: int  # which layout of the scene's stream: 1 unless a part found no spot in the first


def scene_layout(cfg: SynthConfig, n: int, seed) -> Layout:
    """Scene of `n` objects from its seed: the parts drawn and placed, nothing rendered.

    The first layout uses the stream exactly as it always did, so a scene that placed before
    keeps its bytes; only when a part finds no spot is a fresh layout drawn from the same stream
    (a pure function of the seed still, so the sim camera re-renders it alike).
    """
    look = cfg.look
    w, h = size_px(cfg.workspace_cm, look.px_per_cm)
    rng = np.random.default_rng(seed)
    cap_share = rng.uniform(0.2, 0.8)
    labels = ["CAP" if rng.random() < cap_share else "RES" for _ in range(n)]
    labels += ["OTHER"] * cfg.distractors_per_scene
    parts = [sample_part(rng, lab, look) for lab in labels]
    order = rng.permutation(len(parts))  # distractors mixed into the drawing order
    parts = [parts[k] for k in order]
    gap_px = cfg.gap_cm * look.px_per_cm
    keep_off = _marker_keepout(cfg)
    need = keepout_area(parts, gap_px)
    room = w * h - sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in keep_off)
    if need > FILL_LIMIT * room:
        raise UserError(f"cannot place {_no_room(cfg, parts, need, room)}")
    for k in range(1, LAYOUTS + 1):
        touching = place_scene(rng, parts, h, w, cfg.touch_share, gap_px, keepout=keep_off)
        if touching is not None:
            return Layout(parts, touching, rng, k)
    raise UserError(f"could not place, in {LAYOUTS} layouts, {_no_room(cfg, parts, need, room)}")


def _marker_keepout(cfg: SynthConfig) -> list[tuple[float, float, float, float]]:
    """The markers' squares with their white ring, plane px: where no part may lie."""
    spec, s = cfg.marker_spec, cfg.look.px_per_cm
    return [] if spec is None else [tuple(v * s for v in sq) for sq in spec.squares_cm(QUIET_CM)]


def _no_room(cfg: SynthConfig, parts: list[Part], need: float, room: float) -> str:
    """The numbers behind a scene that does not fit, and what to change."""
    cm2 = cfg.look.px_per_cm**2
    bodies = sum(p.length * p.width for p in parts) / cm2
    return (
        f"{len(parts)} parts in one scene: their bodies cover {bodies:.0f} cm^2 and need "
        f"{need / cm2:.0f} cm^2 to lie gap_cm apart at any angle ({need / room:.0%} of the "
        f"workspace's {room / cm2:.0f} cm^2; scattering fills at most {FILL_LIMIT:.0%}): use "
        "fewer objects per scene (n_scene_objects / n_scenes) or a larger workspace_cm"
    )


def make_scenes(cfg: SynthConfig, layouts: list[Layout]) -> list[tuple[str, np.ndarray, dict, int]]:
    """Cluttered scenes with mixed classes, some parts touching, optional distractors."""
    return [draw_scene(cfg, i, lay) for i, lay in enumerate(layouts)]


def render_scene(cfg: SynthConfig, i: int, n: int, seed, keep: Collection[int] | None = None):
    """Scene `i` of `n` objects from its seed -> (name, image, record, jpeg quality).

    `keep` draws only those of its parts (indices into the full record's objects): the same
    scene after the others were taken away, lit, shadowed and degraded exactly as before, since
    what the random stream draws does not depend on which parts are drawn. The record then lists
    the parts drawn.
    """
    if cfg.tray:
        return _tray_frame(cfg, seed, n, cfg.distractors_per_scene, f"scene_{i:03d}", keep, True)
    return draw_scene(cfg, i, scene_layout(cfg, n, seed), keep)


def draw_scene(cfg: SynthConfig, i: int, layout: Layout, keep: Collection[int] | None = None):
    """Render scene `i` from its layout (whose stream it uses up) -> as `render_scene`."""
    look = cfg.look
    w, h = size_px(cfg.workspace_cm, look.px_per_cm)
    parts, touching, rng, _ = layout
    if keep is not None:
        idx = sorted(set(keep))
        parts = [parts[k] for k in idx]
        touching = [touching[k] for k in idx] if touching else touching
    name = f"scene_{i:03d}"
    if cfg.framed:
        frame = SheetFrame(rng, look, (w, h))
        img, boxes = frame.render(rng, parts, cfg.marker_spec)
        q = int(rng.integers(look.jpeg_quality[0], look.jpeg_quality[1] + 1))
        rec = _record(cfg, f"{name}.jpg", img, parts, boxes, touching, look.px_per_cm,
                      frame.record_extra(), frame.m)
        return name, img, rec, q
    img, boxes = compose(rng, parts, h, w, look)
    q = int(rng.integers(look.jpeg_quality[0], look.jpeg_quality[1] + 1))
    return name, img, _record(cfg, f"{name}.jpg", img, parts, boxes, touching, look.px_per_cm), q


def root_streams(seed: int) -> list[np.random.SeedSequence]:
    """The seed's child streams: [train, scenes, scene counts, OTHER training photos].

    A new stream is only ever appended: spawn(n) hands out children 0..n-1 whatever n is, so
    the older streams, and all they made, stay byte-identical when one is added.
    """
    return np.random.SeedSequence(seed).spawn(4)


def scene_seeds(cfg: SynthConfig) -> tuple[list[int], list]:
    """(objects per scene, seed per scene) exactly as `build` draws them."""
    _, s_scenes, s_counts, _ = root_streams(cfg.seed)
    counts = scene_counts(np.random.default_rng(s_counts), cfg.n_scenes, cfg.n_scene_objects)
    return counts, s_scenes.spawn(cfg.n_scenes)


# Settings added after datasets were pinned: left out of meta while off, so that a dataset made
# without them keeps its bytes (config_from_dict restores their defaults).
LATER = ("markers", "marker_cm")  # left out without markers (the size means nothing then)
LATER_PAPER = {"tilt_deg": 0.0}  # look=paper's, left out at this value
LATER_LOOK = ("classes", "kinds")  # either look's, left out while null (meta keeps them as maps)


def config_dict(cfg: SynthConfig) -> dict:
    """The config as JSON-ready data (meta/<split>.json keeps it, so scenes can be re-rendered)."""
    d = json.loads(json.dumps(asdict(cfg)))
    if not cfg.markers:
        for k in LATER:
            d.pop(k)
    if not cfg.tray:
        for k, v in LATER_PAPER.items():
            if d["look"][k] == v:
                d["look"].pop(k)
    for k in LATER_LOOK:
        v = getattr(cfg.look, k)
        if v is None:
            d["look"].pop(k)
        else:
            d["look"][k] = {a: list(b) if isinstance(b, tuple) else b for a, b in v}
    return d


def config_from_dict(d: dict) -> SynthConfig:
    """Inverse of `config_dict` (lists back to the tuples the dataclasses hold)."""
    tup = lambda v: tuple(v) if isinstance(v, list) else v  # noqa: E731
    kind = TrayLook if d["look"].get("name") == "tray" else Look
    fix = {"classes": as_classes, "kinds": as_kinds}
    look = kind(**{k: fix[k](v) if k in fix else tup(v) for k, v in d["look"].items()})
    return SynthConfig(**{k: tup(v) for k, v in d.items() if k != "look"}, look=look)


def scene_counts(rng: np.random.Generator, n_scenes: int, n_objects: int) -> list[int]:
    """Objects per scene: every scene holds one or more, sizes uneven as in the paper's Table 2."""
    if n_scenes == 0:
        return []
    weights = rng.dirichlet(np.full(n_scenes, 2.0))
    return list(1 + rng.multinomial(n_objects - n_scenes, weights))


def build(cfg: SynthConfig) -> dict[str, list]:
    """Render every split in memory: {split: [(stem, image, record, jpeg_quality)]}.

    With look=tray the image is already JPEG bytes (frames are made in worker processes, and a
    1280x720 frame is 30x smaller encoded than raw).
    """
    cfg.validate()
    if cfg.tray:
        return _build_tray(cfg)
    s_train, _, _, s_other = root_streams(cfg.seed)
    counts, seeds = scene_seeds(cfg)
    # Every scene is laid out before anything is drawn, so a request that cannot fit fails fast.
    layouts = [scene_layout(cfg, n, ss) for n, ss in zip(counts, seeds, strict=True)]
    return {
        # The OTHER photos come after the CAP/RES ones, each from its own stream's children.
        "train": make_train(cfg, s_train.spawn(cfg.n_train))
        + make_train_other(cfg, s_other.spawn(cfg.n_train_other)),
        "scenes": make_scenes(cfg, layouts),
    }


def _tray_frame(cfg: SynthConfig, seed, n_parts: int | None, n_other: int, stem: str, keep=None,
                scene: bool = False):
    """One look=tray frame (raw image) with the generator's placement settings; a `scene` has
    the markers when markers=true."""
    spec = cfg.marker_spec if scene else None
    return tray_frame(cfg.look, seed, n_parts, n_other, stem, cfg.touch_share, cfg.gap_cm, keep,
                      spec)


def _encoded(job: tuple) -> tuple[str, bytes, dict, int]:
    """A look=tray frame made and JPEG-encoded (in a worker process)."""
    stem, img, rec, q = _tray_frame(*job)
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
    if not ok:
        raise RuntimeError(f"JPEG encoding failed for {stem}")
    return stem, buf.tobytes(), rec, q


def _build_tray(cfg: SynthConfig) -> dict[str, list]:
    """look=tray: `n_train` frames of `look.train_objects` parts, `n_train_other` frames of
    OTHER parts only, and `n_scenes` frames sharing `n_scene_objects`; each with distractors."""
    s_train, _, _, s_other = root_streams(cfg.seed)
    counts, seeds = scene_seeds(cfg)
    d = cfg.distractors_per_scene
    jobs = {
        "train": [(cfg, ss, None, d, f"train_{i:04d}") for i, ss in
                  enumerate(s_train.spawn(cfg.n_train))]
        + [(cfg, ss, 0, max(d, 1) * 3, f"train_other_{i:04d}") for i, ss in
           enumerate(s_other.spawn(cfg.n_train_other))],
        "scenes": [(cfg, ss, n, d, f"scene_{i:03d}", None, True) for i, (n, ss) in
                   enumerate(zip(counts, seeds, strict=True))],
    }
    flat = [j for js in jobs.values() for j in js]
    workers = min(os.cpu_count() or 1, 8, max(len(flat) // 8, 1))
    if workers == 1:
        made = [_encoded(j) for j in flat]
    else:  # spawn, not fork: a parent that has started torch's threads must not be forked
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            made = list(pool.map(_encoded, flat, chunksize=4))
    n_train = len(jobs["train"])
    return {"train": made[:n_train], "scenes": made[n_train:]}


def write(cfg: SynthConfig, splits: dict[str, list], out: Path) -> Path:
    """Write the dataset under a temporary sibling folder, then swap it into place.

    A failure at any point leaves `out` as it was: either the old dataset or nothing.
    """
    out = Path(out).resolve()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(out.parent, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as e:
        raise PermissionError(f"out={out}: cannot write there ({e.strerror})") from None
    with build_dir(out) as tmp:
        for split, items in splits.items():
            (tmp / "images" / split).mkdir(parents=True)
            (tmp / "labels" / split).mkdir(parents=True)
            for stem, img, rec, q in items:
                if not isinstance(img, bytes):  # look=tray frames come encoded
                    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
                    if not ok:
                        raise RuntimeError(f"JPEG encoding failed for {stem}")
                    img = buf.tobytes()
                (tmp / "images" / split / f"{stem}.jpg").write_bytes(img)
                lines = [
                    format_label(o["class_id"], o["bbox"], rec["width"], rec["height"])
                    for o in rec["objects"]
                ]
                (tmp / "labels" / split / f"{stem}.txt").write_text(
                    "".join(x + "\n" for x in lines)
                )
        (tmp / "meta").mkdir()
        for split, items in splits.items():
            size = cfg.train_size_cm if split == "train" else cfg.workspace_cm
            if cfg.tray:  # the frame at the nominal scale; each record has its own px_per_cm
                size = tuple(round(v / cfg.look.px_per_cm, 4) for v in cfg.look.image_px)
            meta = {
                "split": split,
                "seed": cfg.seed,
                "config": config_dict(cfg),  # every setting, so a scene can be re-rendered
                "px_per_cm": cfg.look.px_per_cm,
                "workspace_cm": list(size),
                "classes": cfg.names,
                "images": [rec for _, _, rec, _ in items],
            }
            meta_path(tmp, split).write_text(json.dumps(meta, indent=1) + "\n")
        (tmp / "data.yaml").write_text(
            data_yaml_text(
                cfg.names,
                list(splits),
                "pickplace synthetic workspace; boxes cover part bodies, not leads",
            )
        )
    return out
