"""The sim-to-real gap pictures: crops picked per class, the montage's layout, sizes as labelled."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from pickplace.data.gap import (
    CELL,
    GREY,
    HEADER,
    LABEL_W,
    PAD,
    contrast,
    contrast_line,
    crop,
    cut_crops,
    montage,
    pick,
    read_bodies,
    sides,
    summary,
)
from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import PARTSCOUNTER, compose_cfg, run_module

CLASSES = ["CAP", "RES"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    cfg = SynthConfig(n_train=6, n_train_other=2, n_scenes=2, n_scene_objects=8,
                      distractors_per_scene=1)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("gap") / "synth")


def _label_sides(root: Path, name: str) -> np.ndarray:
    """Long and short side of every `name` box, straight from the label files."""
    cls = {"CAP": 0, "RES": 1, "OTHER": 2}[name]
    out = []
    for split in ("train", "scenes"):
        for img in sorted((root / "images" / split).glob("*.jpg")):
            h, w = cv2.imread(str(img)).shape[:2]
            for line in (root / "labels" / split / f"{img.stem}.txt").read_text().splitlines():
                c, _, _, bw, bh = line.split()
                if int(c) == cls:
                    out.append(sorted([float(bw) * w, float(bh) * h], reverse=True))
    return np.array(out)


def test_the_picker_gives_crops_of_the_class_min_of_n_and_available(tiny):
    bodies = read_bodies(tiny)
    for name in CLASSES + ["OTHER"]:
        have = sum(b.name == name for b in bodies)
        assert have > 0
        for n in (1, 3, have + 5):
            got = pick(bodies, name, n, np.random.default_rng(0))
            assert len(got) == min(n, have) and {b.name for b in got} == {name}
            assert len(set(got)) == len(got)  # without replacement
        crops = cut_crops(pick(bodies, name, 3, np.random.default_rng(1)), cell=40)
        assert [c.shape for c in crops] == [(40, 40, 3)] * min(3, have)
    again = [pick(bodies, "CAP", 3, np.random.default_rng(7)) for _ in range(2)]
    assert again[0] == again[1]  # seeded
    assert pick(bodies, "DIODE", 4, np.random.default_rng(0)) == []


def test_a_crop_is_the_box_and_its_margin_scaled_to_the_cell():
    img = np.zeros((100, 100, 3), np.uint8)
    img[40:50, 40:60] = 255  # the box: 20 x 10 at (40, 40)
    c = crop(img, (40, 40, 20, 10), margin=0.3, cell=64)  # 32 px around the centre (50, 45)
    assert c.shape == (64, 64, 3)
    assert c[32, 32].tolist() == [255] * 3 and c[2, 2].tolist() == [0] * 3
    # 20 / 32 of the cell is box across, 10 / 32 down
    row, col = c[32, :, 0] > 127, c[:, 32, 0] > 127
    assert abs(row.sum() - 40) <= 2 and abs(col.sum() - 20) <= 2
    edge = crop(img, (0, 0, 10, 10), margin=0.5, cell=20)  # half of it lies off the image
    assert edge[0, 0].tolist() == [GREY] * 3 and edge[15, 15].tolist() == [0] * 3


def _lstar(v: float) -> float:
    """CIE L* of an sRGB grey level (D65): the sRGB curve, then L* = 116 f(Y) - 16."""
    c = v / 255
    y = c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
    return 116 * y ** (1 / 3) - 16 if y > 0.008856 else 903.3 * y


def test_contrast_is_the_lab_distance_of_the_body_core_to_its_surround():
    img = np.full((120, 120, 3), 230, np.uint8)
    img[50:60, 30:90] = 200  # a grey body 60 x 10 on a lighter tray
    got = contrast(img, (30, 50, 60, 10))
    assert got == pytest.approx(_lstar(230) - _lstar(200), abs=0.6)  # greys: L* alone
    img[50:60, 30:90] = (140, 188, 215)  # the paper look's beige resistor (BGR)
    beige = contrast(img, (30, 50, 60, 10))
    img[50:60, 30:90] = (35, 35, 35)  # a black can's sleeve
    assert got < beige < contrast(img, (30, 50, 60, 10))
    # a body along the box's diagonal: the core is body, the ring (outside the box) is tray
    diag = np.full((120, 120, 3), 230, np.uint8)
    cv2.line(diag, (30, 30), (90, 90), (200, 200, 200), 12)
    assert contrast(diag, (30, 30, 60, 60)) == pytest.approx(got, abs=0.6)
    assert np.isnan(contrast(img, (200, 200, 10, 10)))  # nothing of it in the image
    line = contrast_line("RES", np.array([5.0, 10.0, 20.0, 30.0]), np.array([40.0, 50.0]))
    assert "real 6 / 15 / 27, 50 % under 15; synthetic 41 / 45 / 49, 0 % under 15" in line


def test_the_montage_has_a_row_block_per_class_and_side():
    tile = np.full((30, 30, 3), 200, np.uint8)
    blocks = [((f"{c} {s}", "n boxes"), [tile] * k)
              for c in CLASSES for s, k in (("real", 5), ("synthetic", 2))]
    img = montage(blocks, n=5, cols=3, cell=30, title="t")
    step = 30 + PAD
    assert img.shape == (HEADER + 4 * 2 * step + PAD, LABEL_W + 3 * step + PAD, 3)
    top, left = HEADER + PAD, LABEL_W + PAD
    assert (img[top : top + 30, left : left + 30] == 200).all()  # block 0, first cell
    y2 = top + 2 * step  # block 1 (synthetic, 2 crops): its 3rd cell stays empty
    assert (img[y2 : y2 + 30, left + step : left + step + 30] == 200).all()
    assert (img[y2 : y2 + 30, left + 2 * step : left + 2 * step + 30] == GREY).all()


def test_the_sizes_are_the_label_files_medians(tiny):
    bodies = read_bodies(tiny)
    for name in CLASSES:
        want = _label_sides(tiny, name)
        got = sides(bodies, name)
        assert len(got) == len(want)
        np.testing.assert_allclose(np.median(got, axis=0), np.median(want, axis=0), atol=1e-3)
        long, short = np.median(want, axis=0)
        assert f"synthetic {long:.1f} / {short:.1f} px ({len(want)} boxes)" in summary(
            name, None, got)
    assert sides(bodies, "DIODE").shape == (0, 2)
    assert "real 0.0" not in summary("CAP", sides(bodies, "CAP"), sides(bodies, "CAP"))


def test_without_the_real_set_the_command_shows_the_synthetic_side(tiny, tmp_path):
    out = tmp_path / "out"
    r = run_module("pickplace.data.gap", f"synth={tiny}", f"real={tmp_path}/absent",
                   f"out={out}", "n=4", "cols=4", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines() == [
        f"gap: no real set at {tmp_path}/absent; showing the synthetic side only"]
    img = cv2.imread(str(out / "gap_crops.jpg"))
    assert img.shape == (HEADER + 2 * (CELL + PAD) + PAD, LABEL_W + 4 * (CELL + PAD) + PAD, 3)
    sizes = cv2.imread(str(out / "gap_sizes.png"))
    assert sizes is not None and sizes.shape[1] == 1000
    lines = r.stdout.splitlines()
    for name in CLASSES:
        long, short = np.median(_label_sides(tiny, name), axis=0)
        assert any(ln.startswith(f"gap {name}: ") and f"synthetic {long:.1f} / {short:.1f} px"
                   in ln and ln.endswith("no real set") for ln in lines), r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing else written


@pytest.mark.skipif(not PARTSCOUNTER.is_dir(), reason="../shared/data/partscounter absent")
def test_real_photos_beside_synthetic(tiny, tmp_path):
    out = tmp_path / "out"
    r = run_module("pickplace.data.gap", f"synth={tiny}", f"real={PARTSCOUNTER}", f"out={out}",
                   cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    img = cv2.imread(str(out / "gap_crops.jpg"))
    assert img.shape[0] == HEADER + 4 * (CELL + PAD) + PAD  # CAP / RES x real / synthetic
    real = read_bodies(PARTSCOUNTER, exclude=compose_cfg("gap").real_exclude)
    for name in CLASSES:
        n = len(sides(real, name))
        line = next(ln for ln in r.stdout.splitlines() if ln.startswith(f"gap {name}: "))
        assert n > 100 and " real " in line and f"px ({n} boxes), synthetic" in line, line
        faint = next(ln for ln in r.stdout.splitlines() if ln.startswith(f"gap {name}: contrast"))
        assert " real " in faint and " synthetic " in faint, faint
