"""The built-in synthetic workspace: determinism, counts, boxes on bodies, centres in cm."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.data.synth import SynthConfig, build, generate, write
from pickplace.data.synth.__main__ import config_from
from pickplace.data.synth.generate import render_scene, root_streams, scene_layout, scene_seeds
from pickplace.data.synth.parts import Part, local_grid, render_local
from pickplace.data.synth.scene import Look, body_radius, sample_part
from pickplace.data.yolo import parse_labels, read_data_yaml, split_images
from pickplace.errors import UserError
from tests.conftest import compose_cfg, run_module

SMALL = ["n_train=12", "n_scenes=3", "n_scene_objects=30", "distractors_per_scene=2"]


@pytest.fixture(scope="module")
def default_dataset(tmp_path_factory) -> Path:
    """The default dataset, made once through the real entry point."""
    out = tmp_path_factory.mktemp("synth") / "ds"
    r = run_module("pickplace.data.synth", f"out={out}")
    assert r.returncode == 0, r.stderr
    return out


def _files(root: Path, pattern: str) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.glob(pattern))}


def test_same_seed_gives_identical_labels_and_meta(tmp_path):
    cfg = config_from(compose_cfg("synth", SMALL + ["seed=7"]))
    a = write(cfg, build(cfg), tmp_path / "a")
    b = write(cfg, build(cfg), tmp_path / "b")
    for pattern in ("labels/*/*.txt", "meta/*.json", "data.yaml"):
        fa, fb = _files(a, pattern), _files(b, pattern)
        assert fa and fa == fb, pattern
    other = config_from(compose_cfg("synth", SMALL + ["seed=8"]))
    c = write(other, build(other), tmp_path / "c")
    assert _files(a, "meta/*.json") != _files(c, "meta/*.json")


def test_default_counts_and_class_balance(default_dataset):
    meta = read_data_yaml(default_dataset)
    assert meta["names"] == ["CAP", "RES", "OTHER"]
    train = json.loads((default_dataset / "meta" / "train.json").read_text())
    scenes = json.loads((default_dataset / "meta" / "scenes.json").read_text())
    labels = [r["objects"][0]["label"] for r in train["images"]]
    # 312 CAP/RES photos as in the paper, then 104 OTHER ones ("neither") after them.
    assert labels[:312].count("CAP") == 156 and labels[:312].count("RES") == 156
    assert labels[312:] == ["OTHER"] * 104
    assert all(len(r["objects"]) == 1 for r in train["images"])
    assert len(scenes["images"]) == 32
    # Every scene: one or more CAP/RES and 3 distractors (OTHER), 448 CAP/RES in all.
    n_other = [sum(o["label"] == "OTHER" for o in r["objects"]) for r in scenes["images"]]
    assert n_other == [3] * 32
    assert all(len(r["objects"]) >= 1 + 3 for r in scenes["images"])
    objs = [o for r in scenes["images"] for o in r["objects"] if o["label"] != "OTHER"]
    assert len(objs) == 448
    share = sum(o["label"] == "CAP" for o in objs) / len(objs)
    assert 0.25 < share < 0.75  # mixed classes
    assert 0.05 < np.mean([o["touching"] for o in objs]) < 0.4
    positions = {r["position"] for r in train["images"]}
    assert positions == {"centre", "top-left", "top-right", "bottom-left", "bottom-right"}
    for split, n in (("train", 312 + 104), ("scenes", 32)):
        assert len(list((default_dataset / "images" / split).glob("*.jpg"))) == n
        assert len(list((default_dataset / "labels" / split).glob("*.txt"))) == n


def test_labels_match_meta_and_boxes_lie_inside(default_dataset):
    for split in ("train", "scenes"):
        meta = json.loads((default_dataset / "meta" / f"{split}.json").read_text())
        for rec in meta["images"]:
            w, h = rec["width"], rec["height"]
            stem = Path(rec["file"]).stem
            text = (default_dataset / "labels" / split / f"{stem}.txt").read_text()
            boxes = parse_labels(text, w, h)
            assert [b.cls for b in boxes] == [o["class_id"] for o in rec["objects"]]
            for b, o in zip(boxes, rec["objects"], strict=True):
                x, y, bw, bh = o["bbox"]
                assert 0 <= x and 0 <= y and x + bw <= w and y + bh <= h and bw > 0 and bh > 0
                assert np.allclose(b.bbox, o["bbox"], atol=1e-3 * max(w, h))


def test_centres_in_cm_match_pixels_at_the_scale(default_dataset):
    meta = json.loads((default_dataset / "meta" / "scenes.json").read_text())
    s = meta["px_per_cm"]
    assert s == pytest.approx(96 / 2.54)
    errs = []
    for rec in meta["images"]:
        for o in rec["objects"]:
            x, y, w, h = o["bbox"]
            assert np.allclose(np.array(o["center_cm"]) * s, o["center_px"], atol=1e-3)
            errs.append(np.subtract(o["center_px"], (x + w / 2, y + h / 2)))
    errs = np.abs(np.array(errs))
    assert errs.max() <= 1.0  # eq. 10-11 box centre vs exact centre: within a pixel
    assert np.median(errs) <= 0.5
    w_cm, h_cm = meta["workspace_cm"]
    assert (meta["images"][0]["width"], meta["images"][0]["height"]) == (
        round(w_cm * s),
        round(h_cm * s),
    )


def _analytic_extent(p: Part) -> tuple[float, float, float, float]:
    """The body's extent from its shape at 8x the pixel density: an independent box."""
    r = int(np.ceil(np.hypot(p.length, p.width))) + 2
    f = 8
    y, x = (np.mgrid[-r * f : r * f, -r * f : r * f].astype(np.float32) + 0.5) / f
    ca, sa = np.cos(p.angle), np.sin(p.angle)
    sd, _, _ = render_local(p, x * ca + y * sa, -x * sa + y * ca)
    ys, xs = np.nonzero(sd < 0)
    return (x[0, xs.min()], y[ys.min(), 0], x[0, xs.max()], y[ys.max(), 0])


@pytest.mark.parametrize("label", ["CAP", "RES", "OTHER"])
def test_box_covers_the_body_not_the_leads(label):
    from pickplace.data.synth.scene import compose

    look = Look(px_per_cm=96 / 2.54, lead_len_cm=(1.0, 1.0))
    rng = np.random.default_rng(3)
    for _ in range(12):
        p = sample_part(rng, label, look)
        p.cx, p.cy = 60.3 + rng.random(), 61.7 + rng.random()
        img, (box,) = compose(rng, [p], 124, 124, look)
        x0, y0, x1, y1 = _analytic_extent(p)
        x, y, w, h = box
        # The pixel box holds the body's true extent to within a pixel on every side ...
        assert abs(x - (p.cx + x0)) <= 1.01 and abs(x + w - (p.cx + x1)) <= 1.01
        assert abs(y - (p.cy + y0)) <= 1.01 and abs(y + h - (p.cy + y1)) <= 1.01
        # ... is much smaller than body + leads, and in the picture it sits on the body.
        assert max(w, h) < np.hypot(p.length, p.width) + 2
        inside = img[y : y + h, x : x + w].astype(float)
        sheet = np.median(img.reshape(-1, 3), axis=0)
        dev = np.abs(inside - sheet).max(axis=2)
        assert np.mean(dev > 25) > 0.3  # a thin body at 45 degrees fills a third of its box
        assert (
            dev[h // 2 - 1 : h // 2 + 2, w // 2 - 1 : w // 2 + 2].mean() > 25
        )  # body at the centre


def test_distractors_are_a_class_of_their_own(tmp_path):
    cfg = config_from(compose_cfg("synth", SMALL))
    splits = build(cfg)
    objs = [o for _, _, r, _ in splits["scenes"] for o in r["objects"]]
    others = [o for o in objs if o["label"] == "OTHER"]
    assert len(others) == 2 * 3 and {o["class_id"] for o in others} == {2}
    assert len(objs) - len(others) == 30


def test_local_grid_puts_pixel_centres_at_half_integers():
    p = Part("standing", 10.0, 20.0, 0.0, 4, 4, 0, 1, np.zeros((3, 3), np.float32))
    u, v = local_grid(p, slice(20, 21), slice(10, 11))
    assert (u[0, 0], v[0, 0]) == (0.5, 0.5)


@pytest.mark.parametrize(
    "override, culprit",
    [
        ("n_train=-1", "n_train"),
        ("n_train_other=-1", "n_train_other"),
        ("workspace_cm=[0,20]", "workspace_cm"),
        ("px_per_cm=0", "px_per_cm"),
        ("no_such_option=1", "no_such_option"),
        # 5000 CAP/RES and the 3 default distractors
        ("n_scene_objects=5000", "cannot place 5003 parts in one scene: their bodies cover"),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, override, culprit):
    out = tmp_path / "ds"
    r = run_module("pickplace.data.synth", f"out={out}", "n_train=4", "n_scenes=1", override)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and culprit in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_unwritable_out_is_reported(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    r = run_module(
        "pickplace.data.synth", f"out={blocker}/ds", "n_train=2", "n_scenes=1", "n_scene_objects=1"
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "out=" in r.stderr and blocker.read_text() == "not a folder"


def test_failed_write_keeps_the_old_dataset(tmp_path, monkeypatch):
    cfg = config_from(compose_cfg("synth", SMALL))
    out = write(cfg, build(cfg), tmp_path / "ds")
    before = _files(out, "meta/*.json")
    calls = {"n": 0}
    real = cv2.imencode

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError("disk full")
        return real(*a, **k)

    monkeypatch.setattr(cv2, "imencode", flaky)
    other = config_from(compose_cfg("synth", SMALL + ["seed=99"]))
    with pytest.raises(OSError):
        write(other, build(other), out)
    assert _files(out, "meta/*.json") == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_default_scenes_place_for_50_seeds():
    """Seed 7 once failed ("could not place 18 parts"): every seed lays out, nothing rendered.

    The default scenes hold their 3 distractors too, so those must find room as well.
    """
    touches = parts = 0
    for seed in range(50):
        cfg = SynthConfig(seed=seed)
        w, h = generate.size_px(cfg.workspace_cm, cfg.look.px_per_cm)
        gap = cfg.gap_cm * cfg.look.px_per_cm
        counts, seeds = scene_seeds(cfg)
        assert sum(counts) == 448
        for n, ss in zip(counts, seeds, strict=True):
            lay = scene_layout(cfg, n, ss)
            # every requested part placed, the distractors included
            assert len(lay.parts) == len(lay.touching) == n + cfg.distractors_per_scene
            xy = np.array([(p.cx, p.cy) for p in lay.parts])
            r = np.array([body_radius(p) for p in lay.parts])
            assert (xy - r[:, None] >= 1).all() and (xy + r[:, None] <= (w - 1, h - 1)).all()
            d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
            close = np.triu(d <= r[:, None] + r[None] + gap, 1)
            # Bodies nearer than the gap only where one was placed against the other, both
            # marked touching, one such pair per part placed touching.
            i, j = np.nonzero(close)
            t = np.array(lay.touching)
            assert t[i].all() and t[j].all() and len(i) <= t.sum()
            touches, parts = touches + len(i), parts + len(lay.parts)
    assert 0.05 < touches / parts < 0.15  # touch_share 0.1 of the parts, less the first of each


# 8 parts in 4 x 4 cm: seed 0's first three layouts leave a part no room; the fourth fits.
CRAMPED = SynthConfig(
    n_train=0,
    n_train_other=0,
    n_scenes=1,
    n_scene_objects=8,
    distractors_per_scene=0,
    workspace_cm=(4.0, 4.0),
)


def test_a_fresh_layout_is_drawn_when_a_part_finds_no_spot_and_rerenders_alike():
    (n,), (ss,) = scene_seeds(CRAMPED)
    assert scene_layout(CRAMPED, n, ss).attempt == 4
    _, img, rec, q = build(CRAMPED)["scenes"][0]
    assert len(rec["objects"]) == 8
    # The sim camera re-renders a scene from its seed: a retried layout comes out the same.
    _, again, rec2, q2 = render_scene(CRAMPED, 0, n, ss, keep=range(8))
    assert np.array_equal(img, again) and rec == rec2 and q == q2


def test_a_scene_that_cannot_fit_fails_at_once_with_the_areas(monkeypatch):
    def no_drawing(*a, **k):
        raise AssertionError("drew an image before finding that the scenes cannot fit")

    monkeypatch.setattr(generate, "compose", no_drawing)
    cfg = SynthConfig(n_scenes=2, n_scene_objects=10000)
    with pytest.raises(
        UserError,
        match=r"^cannot place \d{4} parts in one scene: their bodies cover \d+ cm\^2 .*"
        r"of the workspace's 600 cm\^2; scattering fills at most 50%\): use fewer objects",
    ):
        build(cfg)
    monkeypatch.setattr(generate, "LAYOUTS", 3)  # one short of what CRAMPED needs
    with pytest.raises(UserError, match=r"^could not place, in 3 layouts, 8 parts in one scene"):
        build(CRAMPED)


# Small, with scenes and distractors, so every split has something to compare.
TINY = SynthConfig(
    seed=5, n_train=6, n_train_other=0, n_scenes=2, n_scene_objects=8, distractors_per_scene=1
)


def test_adding_a_stream_keeps_the_first_three():
    """spawn(4) hands out the same first three children as spawn(3) did before it."""
    old = np.random.SeedSequence(5).spawn(3)
    new = root_streams(5)
    assert len(new) == 4
    for a, b in zip(old, new[:3], strict=True):
        assert a.spawn_key == b.spawn_key
        assert np.array_equal(a.generate_state(8), b.generate_state(8))


@pytest.fixture(scope="module")
def with_and_without_other(tmp_path_factory) -> tuple[Path, Path]:
    """TINY written with no OTHER photos and with 5."""
    tmp = tmp_path_factory.mktemp("other")
    a = write(TINY, build(TINY), tmp / "a")
    more = replace(TINY, n_train_other=5)
    return a, write(more, build(more), tmp / "b")


def test_other_photos_leave_the_rest_byte_identical(with_and_without_other):
    a, b = with_and_without_other
    for pattern in ("images/train/*", "labels/train/*", "images/scenes/*", "labels/scenes/*"):
        fa = _files(a, pattern)
        fb = {k: v for k, v in _files(b, pattern).items() if "train_other_" not in k}
        assert len(fa) == (6 if "train" in pattern else 2) and fa == fb, pattern
    for split in ("train", "scenes"):
        ma = json.loads((a / "meta" / f"{split}.json").read_text())["images"]
        mb = json.loads((b / "meta" / f"{split}.json").read_text())["images"]
        assert ma == mb[: len(ma)]  # the same records, in the same order, first
    # The OTHER photos sort after the CAP/RES ones, in the order meta lists them.
    names = [p.name for p in split_images(b, "train")]
    assert names == [f"train_{i:04d}.jpg" for i in range(6)] + [
        f"train_other_{i:04d}.jpg" for i in range(5)
    ]


def test_other_photos_hold_one_class_2_box_each(with_and_without_other):
    _, b = with_and_without_other
    meta = json.loads((b / "meta" / "train.json").read_text())
    others = [r for r in meta["images"] if r["file"].startswith("train_other_")]
    assert [r["file"] for r in others] == [f"train_other_{i:04d}.jpg" for i in range(5)]
    assert meta["config"]["n_train_other"] == 5
    for rec in others:
        (o,) = rec["objects"]
        assert (o["label"], o["class_id"]) == ("OTHER", 2)
        assert o["kind"] in ("transistor", "diode")
        text = (b / "labels" / "train" / rec["file"].replace(".jpg", ".txt")).read_text()
        (box,) = parse_labels(text, rec["width"], rec["height"])
        assert box.cls == 2
        assert np.allclose(box.bbox, o["bbox"], atol=1e-3 * rec["width"])
    # The CAP/RES photos still carry only their own classes.
    rest = [r["objects"][0]["class_id"] for r in meta["images"] if r not in others]
    assert rest == [0, 1, 0, 1, 0, 1]


def test_defaults_teach_other_in_train_and_scenes():
    cfg = SynthConfig()
    assert (cfg.n_train, cfg.n_train_other) == (312, 104)
    assert (cfg.n_scene_objects, cfg.distractors_per_scene) == (448, 3)
    assert config_from(compose_cfg("synth")) == cfg  # the yaml says the same


# sha256 over the default dataset (look=paper, seed 0): one line "<sha256 of the file>  <path>\n"
# per file, paths relative to the root in sorted order, joined and hashed (see _tree_digest). It
# pins look=paper's bytes to those of before look=tray existed (checked file by file then): a
# change here means the default dataset, Table 1's data, moved. If that is meant, recompute it:
#   python -m pickplace.data.synth out=/tmp/ds && cd /tmp/ds && find . -type f | cut -c3- \
#     | LC_ALL=C sort | while read f; do echo "$(sha256sum "$f" | cut -c1-64)  $f"; done | sha256sum
DEFAULT_DATASET_SHA256 = "be36b66333fb24bab6f2a4a5bb8fe28aa7b9e050b760eef0a79de20576ddd582"


def _tree_digest(root: Path) -> str:
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    lines = "".join(f"{hashlib.sha256((root / f).read_bytes()).hexdigest()}  {f}\n" for f in files)
    return hashlib.sha256(lines.encode()).hexdigest()


def test_the_default_dataset_keeps_its_bytes(default_dataset):
    assert len([p for p in default_dataset.rglob("*") if p.is_file()]) == 1 + 2 * (416 + 32) + 2
    assert _tree_digest(default_dataset) == DEFAULT_DATASET_SHA256


def test_each_look_yaml_composes_to_its_dataclass_defaults():
    """One source: SynthConfig, Look and TrayLook hold exactly the keys of configs/synth.yaml
    and configs/look/*.yaml, with their values (taken from there, none of their own); paper
    composes to exactly SynthConfig(), tray to TrayLook() with the counts its yaml sets."""
    from dataclasses import asdict, fields

    from omegaconf import OmegaConf

    from pickplace.data.synth.settings import CONFIGS, look_config
    from pickplace.data.synth.tray import TrayLook
    from pickplace.paper import PX_PER_CM_96DPI

    def plain(d):
        return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}

    synth = OmegaConf.to_container(OmegaConf.load(CONFIGS / "synth.yaml"))
    top = {k: v for k, v in plain(synth).items() if k not in ("defaults", "hydra", "out")}
    assert top.pop("px_per_cm") == SynthConfig().look.px_per_cm == PX_PER_CM_96DPI
    assert {f.name for f in fields(SynthConfig)} - {"look"} == set(top)
    assert {k: getattr(SynthConfig(), k) for k in top} == top
    paper = plain(OmegaConf.to_container(OmegaConf.load(CONFIGS / "look" / "paper.yaml"))["look"])
    assert paper.pop("name") == "paper"
    assert plain(asdict(SynthConfig().look)) == {**paper, "px_per_cm": PX_PER_CM_96DPI}
    assert look_config("paper") == SynthConfig()
    yaml = OmegaConf.to_container(OmegaConf.load(CONFIGS / "look" / "tray.yaml"))
    assert plain(asdict(TrayLook())) == {**plain(yaml["look"]), "px_per_cm": yaml["px_per_cm"]}
    tray = look_config("tray")
    assert tray.look == TrayLook() and tray.tray and not SynthConfig().tray
    counts = {k: v for k, v in plain(yaml).items() if k not in ("look", "out", "px_per_cm")}
    assert counts and tray == replace(SynthConfig(), **counts, look=TrayLook())
