"""look=tray: byte-determinism (in process and through the worker pool), exact boxes and cm
centres under camera tilt, config errors, the simulated camera's re-render, and training crops.

Frames are small (320 x 180 at 12-15 px/cm) so that the whole file runs in seconds.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.data.synth import build, generate, write
from pickplace.data.synth.camera import apply, local_scale
from pickplace.data.synth.generate import render_scene, root_streams, scene_seeds
from pickplace.data.synth.parts import render_local
from pickplace.data.synth.settings import config_from
from pickplace.data.synth.tray import TrayFrame, _body, lead_polylines
from tests.conftest import compose_cfg, run_module

SMALL = ["look=tray", "look.image_px=[320,180]", "look.scale_px_per_cm=[12,15]",
         "look.tray_cm=[18,22]", "n_train=3", "n_scenes=2", "n_scene_objects=10",
         "look.train_objects=[3,5]"]
TILTED = [*SMALL, "n_train=6", "look.tilt_deg=30", "seed=4"]  # 8 frames, all above 5 degrees


def _cfg(*extra: str):
    return config_from(compose_cfg("synth", [*SMALL, *extra]))


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _jobs(cfg) -> list[tuple]:
    """Each frame's (cfg, seed, n_parts, n_other, stem) as generate._build_tray makes them."""
    s_train, _, _, s_other = root_streams(cfg.seed)
    counts, seeds = scene_seeds(cfg)
    d = cfg.distractors_per_scene
    return ([(cfg, ss, None, d, f"train_{i:04d}")
             for i, ss in enumerate(s_train.spawn(cfg.n_train))]
            + [(cfg, ss, 0, max(d, 1) * 3, f"train_other_{i:04d}")
               for i, ss in enumerate(s_other.spawn(cfg.n_train_other))]
            + [(cfg, ss, n, d, f"scene_{i:03d}")
               for i, (n, ss) in enumerate(zip(counts, seeds, strict=True))])


def _frame(job: tuple) -> TrayFrame:
    """The frame's geometry rebuilt from its seed, drawing the stream as tray.tray_frame does."""
    cfg, seed, n_parts, n_other, _ = job
    look = cfg.look
    rng = np.random.default_rng(seed)
    if n_parts is None:
        n_parts = int(rng.integers(look.train_objects[0], look.train_objects[1] + 1))
    cap_share = rng.uniform(0.2, 0.8)
    labels = ["CAP" if rng.random() < cap_share else "RES" for _ in range(n_parts)]
    return TrayFrame(rng, look, labels + ["OTHER"] * n_other, cfg.touch_share, cfg.gap_cm)


def _box(mask: np.ndarray, x0: int = 0, y0: int = 0) -> list[int]:
    ys, xs = np.nonzero(mask)
    return [int(x0 + xs.min()), int(y0 + ys.min()), int(np.ptp(xs) + 1), int(np.ptp(ys) + 1)]


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    """(cfg, jobs, splits, root): 6 train frames and 2 scenes at up to 30 degrees of tilt."""
    cfg = config_from(compose_cfg("synth", TILTED))
    splits = build(cfg)
    root = write(cfg, splits, tmp_path_factory.mktemp("tray") / "ds")
    return cfg, _jobs(cfg), splits, root


# -- 1. determinism ------------------------------------------------------------------------------


def test_same_seed_gives_identical_bytes_and_another_seed_does_not(tmp_path):
    a, b, c = (write(cfg, build(cfg), tmp_path / k) for k, cfg in
               (("a", _cfg("seed=7")), ("b", _cfg("seed=7")), ("c", _cfg("seed=8"))))
    fa, fb, fc = _files(a), _files(b), _files(c)
    assert len(fa) == 1 + 2 * (3 + 2) + 2 and fa == fb  # data.yaml, 5 images and labels, 2 metas
    for pattern in ("images/", "labels/", "meta/"):
        ka = {k for k in fa if k.startswith(pattern)}
        assert ka and ka == {k for k in fc if k.startswith(pattern)}
        assert all(fa[k] != fc[k] for k in ka if not k.startswith("meta/")), pattern
    assert fa["meta/train.json"] != fc["meta/train.json"]


def test_worker_pool_gives_the_bytes_of_frames_made_one_by_one(monkeypatch):
    cfg = _cfg("n_train=16", "seed=11", "look.tilt_deg=15")
    pools = []
    real = generate.ProcessPoolExecutor

    class Spy(real):
        def __init__(self, workers, **kw):
            pools.append(workers)
            super().__init__(workers, **kw)

    monkeypatch.setattr(generate, "ProcessPoolExecutor", Spy)
    monkeypatch.setattr(generate.os, "cpu_count", lambda: 4)  # the pool even on a 1-core box
    pooled = build(cfg)
    assert pools == [2]  # 18 frames: 18 // 8 = 2 workers
    jobs = _jobs(cfg)
    assert [j[4] for j in jobs] == [s for v in pooled.values() for s, *_ in v]
    alone = [generate._encoded(j) for j in jobs]
    assert [s for v in pooled.values() for s in v] == alone  # stems, JPEG bytes, records, quality
    # ... and an encoded frame is the in-process tray_frame image, encoded at its quality.
    _, img, rec, q = generate._tray_frame(*jobs[-1])
    assert cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])[1].tobytes() == alone[-1][1]
    assert rec == alone[-1][2] and q == alone[-1][3]


# -- 2. exact geometry under tilt ------------------------------------------------------------------


def _tilted_frames(tilted):
    """(job, record, frame) of every frame drawn more than 5 degrees off straight down."""
    _, jobs, splits, _ = tilted
    recs = [r for v in splits.values() for _, _, r, _ in v]
    assert len(recs) == len(jobs) == 8
    out = [(j, r, _frame(j)) for j, r in zip(jobs, recs, strict=True) if r["tilt_deg"] > 5]
    assert len(out) == 8, [r["tilt_deg"] for r in recs]
    return out


def test_tilt_is_a_true_perspective_and_the_record_holds_it(tilted):
    for _, rec, f in _tilted_frames(tilted):
        h = np.array(rec["cm_to_px"])
        assert rec["tilt_deg"] == pytest.approx(f.tilt, abs=1e-3) and rec["tilt_deg"] <= 30
        assert rec["px_per_cm"] == pytest.approx(f.scale, abs=1e-4)
        want = f.m @ np.diag([f.scale, f.scale, 1.0])
        assert np.allclose(h, want / want[2, 2], rtol=1e-7, atol=1e-9)
        # Not affine: the last row is not [0, 0, 1], so a cm covers different px across the frame.
        assert h[2, 2] == 1 and np.abs(h[2, :2]).max() > 1e-5
        w, hh = rec["width"], rec["height"]
        corners = [apply(f.m_inv, np.array([x]), np.array([y])) for x, y in
                   ((0, 0), (w, 0), (w, hh), (0, hh))]
        scales = [local_scale(f.m, float(x[0]), float(y[0])) for x, y in corners]
        assert max(scales) / min(scales) > 1.02, scales
        # The frame's centre still sees the plane's centre (the homography is re-centred).
        cx, cy = apply(f.m, *apply(f.m_inv, np.array([w / 2]), np.array([hh / 2])))
        assert (cx[0], cy[0]) == pytest.approx((w / 2, hh / 2), abs=1e-6)


def test_centres_map_by_the_recorded_homography_both_ways(tilted):
    n = 0
    for _, rec, f in _tilted_frames(tilted):
        h = np.array(rec["cm_to_px"])
        assert [o["kind"] for o in rec["objects"]] == [p.kind for p in f.parts]
        for o, p in zip(rec["objects"], f.parts, strict=True):
            (u,), (v,) = apply(h, *(np.array([c]) for c in o["center_cm"]))
            assert (u, v) == pytest.approx(o["center_px"], abs=1e-3)
            (x,), (y,) = apply(np.linalg.inv(h), *(np.array([c]) for c in o["center_px"]))
            assert (x, y) == pytest.approx(o["center_cm"], abs=1e-4)
            assert o["center_cm"] == pytest.approx([p.cx / f.scale, p.cy / f.scale], abs=1e-5)
            bx, by, bw, bh = o["bbox"]
            assert bx <= u <= bx + bw and by <= v <= by + bh
            assert bx >= 0 and by >= 0 and bx + bw <= rec["width"] and by + bh <= rec["height"]
            n += 1
    assert n >= 25


def test_each_box_is_the_box_of_its_body_pixels(tilted):
    """Against the body re-rendered alone, by tray._body and by every pixel of the frame mapped
    back onto the plane (no window: a window that clipped the body would show here)."""
    for _, rec, f in _tilted_frames(tilted):
        w, h = f.size
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
        px, py = apply(f.m_inv, xx + 0.5, yy + 0.5)
        px, py = px.astype(np.float32), py.astype(np.float32)  # as camera.plane_grid hands them
        for o, p in zip(rec["objects"], f.parts, strict=True):
            win, alpha, _ = _body(f.m, f.m_inv, p, f.size)
            assert o["bbox"] == _box(alpha >= 0.5, win[1].start, win[0].start)
            dx, dy = px - p.cx, py - p.cy
            ca, sa = np.cos(p.angle), np.sin(p.angle)
            sd, _, _ = render_local(p, dx * ca + dy * sa, -dx * sa + dy * ca)
            assert o["bbox"] == _box(sd <= 0), (rec["file"], o["kind"])


def test_long_bodies_box_their_projected_rectangle(tilted):
    """Renderer-free: the corners of a resistor's or lying can's length x width rectangle, mapped
    by the record's cm_to_px, bound the box to 1.5 px (the bodies round their corners)."""
    n = 0
    for _, rec, f in _tilted_frames(tilted):
        hmg = np.array(rec["cm_to_px"])
        for o, p in zip(rec["objects"], f.parts, strict=True):
            if o["kind"] not in ("resistor", "electrolytic_lying"):
                continue
            a = np.radians(o["angle_deg"])
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            local = np.array([(u, v) for u in (-1, 1) for v in (-1, 1)]) * (p.length, p.width) / 2
            cm = np.array(o["center_cm"]) + local @ rot.T / rec["px_per_cm"]
            u, v = apply(hmg, cm[:, 0], cm[:, 1])
            x, y, bw, bh = o["bbox"]
            tol = 1.5
            assert (u.min() - tol <= x and x + bw <= u.max() + tol
                    and v.min() - tol <= y and y + bh <= v.max() + tol), (o, u, v)
            assert (x <= u.min() + tol and x + bw >= u.max() - tol
                    and y <= v.min() + tol and y + bh >= v.max() - tol), (o, u, v)
            n += 1
    assert n >= 8


def test_resistor_saturation_pales_the_beige_bodies_only():
    from pickplace.data.synth.tray import TrayLook, sample_tray_part

    def parts(look):
        rng = np.random.default_rng(3)
        return [sample_tray_part(rng, "RES", look, 20.0) for _ in range(40)]

    def sat(c):  # how far a colour lies from its own grey
        return float(np.abs(c - c.mean()).max())

    base, same = parts(TrayLook()), parts(TrayLook(resistor_saturation=(1.0, 1.0)))
    # (1, 1) draws nothing: the same parts, byte for byte
    assert all(np.array_equal(a.colours, b.colours) for a, b in zip(base, same, strict=True))
    pale = parts(TrayLook(resistor_saturation=(0.2, 0.2)))
    beige = [(a, b) for a, b in zip(base, pale, strict=True) if a.colours[0][0] < a.colours[0][2]]
    assert 10 < len(beige) < 40  # both kinds drawn
    first = beige[0]  # the streams agree up to the first beige body's extra draw
    assert sat(first[1].colours[0]) == pytest.approx(0.2 * sat(first[0].colours[0]), rel=1e-5)
    assert np.allclose(first[1].colours[0].mean(), first[0].colours[0].mean())  # same grey
    assert np.median([sat(b.colours[0]) for _, b in beige]) < \
        0.4 * np.median([sat(a.colours[0]) for a, _ in beige])
    blue = next(b for b in pale if b.colours[0][0] > b.colours[0][2])
    assert sat(blue.colours[0]) > 50  # a blue body keeps its colour


# -- 4. config errors --------------------------------------------------------------------------


@pytest.mark.parametrize("override, culprit", [
    ("look.tilt_deg=45", "look.tilt_deg=45"),
    ("look.cap_kinds=[0.5,0.5,0.5]", "look.cap_kinds="),
    ("look.resistor_saturation=[0.5,0.2]", "look.resistor_saturation="),
])
def test_bad_tray_settings_are_one_line(tmp_path, override, culprit):
    r = run_module("pickplace.data.synth", f"out={tmp_path}/ds", "look=tray", override)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and culprit in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_look_is_one_line_naming_the_choices(tmp_path):
    r = run_module("pickplace.data.synth", f"out={tmp_path}/ds", "look=nope")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "look/nope" in lines[0] and "paper tray" in lines[0]
    assert list(tmp_path.iterdir()) == []


# -- 5. the simulated camera's re-render -------------------------------------------------------


def test_rerendering_a_scene_gives_the_written_bytes(tilted):
    from pickplace.arm.sim.camera import Camera

    cfg, _, splits, root = tilted
    counts, seeds = scene_seeds(cfg)
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    for i, (n, ss) in enumerate(zip(counts, seeds, strict=True)):
        path = root / "images" / "scenes" / f"scene_{i:03d}.jpg"
        rec = meta["images"][i]
        m = len(rec["objects"])
        assert m == n + cfg.distractors_per_scene
        for keep in (None, range(m)):
            name, img, again, q = render_scene(cfg, i, n, ss, keep)
            assert name == f"scene_{i:03d}" and again == rec
            jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])[1].tobytes()
            assert hashlib.sha256(jpg).digest() == hashlib.sha256(path.read_bytes()).digest()
        cam = Camera.for_image(path)
        assert cam is not None and cam.cfg == cfg
        assert np.array_equal(cam.capture(list(range(m))), cv2.imread(str(path)))


def _reach(f: TrayFrame, k: int) -> tuple[int, int, int, int]:
    """Image box of part k's body and leads, widened by what shadow and blur spread (< 45 px)."""
    p = f.parts[k]
    win, _, _ = _body(f.m, f.m_inv, p, f.size)
    pts = np.vstack([*lead_polylines(f.m, p), [(win[1].start, win[0].start),
                                                (win[1].stop, win[0].stop)]])
    pad = 50  # shadow offset 9 + its blur 4 * 5 + focus 4 * 2.2 + motion 9 / 2, and a margin
    x0, y0 = np.floor(pts.min(0)).astype(int) - pad
    x1, y1 = np.ceil(pts.max(0)).astype(int) + pad
    return max(x0, 0), max(y0, 0), x1, y1


def _drop_one_each(cfg):
    """For every scene part k: the re-render without k against the full one. Yields (label,
    full image, record, frame, k, image without k, its record, their JPEG qualities)."""
    counts, seeds = scene_seeds(cfg)
    for i, (n, ss) in enumerate(zip(counts, seeds, strict=True)):
        _, full, rec, q = render_scene(cfg, i, n, ss)
        f = _frame((cfg, ss, n, cfg.distractors_per_scene, ""))
        m = len(rec["objects"])
        for k in range(m):
            keep = [j for j in range(m) if j != k]
            _, img, sub, q2 = render_scene(cfg, i, n, ss, keep)
            yield f"scene {i} without {k}", full, rec, f, k, img, sub, (q, q2)


def _assert_same_but_near(label, full, rec, f, k, img, sub, qs):
    assert sub["objects"] == [o for j, o in enumerate(rec["objects"]) if j != k], label
    assert {x: sub[x] for x in sub if x != "objects"} == {x: rec[x] for x in rec
                                                          if x != "objects"}
    assert qs[0] == qs[1], (label, qs)
    x0, y0, x1, y1 = _reach(f, k)
    far = np.ones(full.shape[:2], bool)
    far[y0:y1, x0:x1] = False
    assert far.mean() > 0.2
    assert np.array_equal(full[far], img[far]), label  # light, noise and defects as before
    near = ~far
    assert not np.array_equal(full[near], img[near]), label  # the part has gone


def test_rerendering_without_a_part_keeps_the_rest_of_the_frame():
    """Without a hand in the frame (see the next test for one)."""
    cfg = _cfg("look.hand_share=0", "n_scenes=3", "n_scene_objects=18", "seed=4")
    n = 0
    for case in _drop_one_each(cfg):
        _assert_same_but_near(*case)
        n += 1
    assert n >= 25


def test_rerendering_without_a_part_keeps_the_hand_and_the_rest_of_the_frame():
    """With a hand in every frame: the hand, and all the frame's stream draws after it (exposure,
    noise, JPEG quality), must not depend on which parts are drawn. (Before fingers kept clear of
    every part, scene 0 without part 6 gained a fingertip where it lay, and a new JPEG quality.)"""
    cfg = _cfg("look.hand_share=1", "look.fingers=[3,3]", "n_scenes=6", "n_scene_objects=40")
    for case in _drop_one_each(cfg):
        _assert_same_but_near(*case)


# -- 6. a tray dataset trains --------------------------------------------------------------------


def test_tray_frames_give_crops_of_both_classes_and_negatives(tilted, tmp_path):
    from pickplace.training.data import load_train_data

    _, _, splits, root = tilted
    d = load_train_data(compose_cfg("train", ["data=tray", f"data.root={root}",
                                              f"cache_dir={tmp_path}/cache"]))
    assert d.classes == ["CAP", "RES"] and d.x.shape[1:] == (1, 20, 20)
    assert len(d.x) == len(d.y) == len(d.t) and d.crops.stats["images"] == 6
    objs = [o["label"] for _, _, r, _ in splits["train"] for o in r["objects"]]
    y, t = d.y.numpy(), d.t.numpy()
    # crops=both: every CAP/RES label box is a crop, and blobs on the body add more.
    assert (y == 0).sum() >= objs.count("CAP") > 0 and (y == 1).sum() >= objs.count("RES") > 0
    assert np.array_equal(t[y >= 0].argmax(1), y[y >= 0]) and (t[y >= 0].sum(1) == 1).all()
    neg = (t == 0).all(1)  # no class: OTHER parts, and blobs on no box (rim, leads, fingers)
    assert neg.sum() >= objs.count("OTHER") > 0 and np.array_equal(neg, y == -1)
    assert not np.isnan(t).any()  # exhaustive: every (frame, class) pair is known
    assert 0 <= float(d.x.min()) and float(d.x.max()) <= 1 and float(d.x.std()) > 0.05


@pytest.mark.parametrize("length", [2.0, 5.5, 9.0])
def test_a_motion_smear_does_not_move_the_frame(length):
    """The smear's kernel is centred on filter2D's anchor: a dot keeps its place, so boxes and
    centres hold in the motion-blurred frames (they were off by up to 3 px)."""
    from pickplace.data.synth.camera import motion_kernel

    dot = np.zeros((41, 41), np.float32)
    dot[20, 20] = 1
    yy, xx = np.mgrid[0:41, 0:41]
    for angle in np.linspace(0, np.pi, 7):
        out = cv2.filter2D(dot, -1, motion_kernel(length, angle))
        shift = ((out * xx).sum() / out.sum() - 20, (out * yy).sum() / out.sum() - 20)
        assert np.abs(shift).max() < 1e-4, (angle, shift)
        ys, xs = np.nonzero(out > 1e-6)
        assert np.hypot(xs - 20, ys - 20).max() >= length / 2 - 1  # and it still smears
