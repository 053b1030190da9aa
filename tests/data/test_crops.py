"""Classifier crops from a YOLO dataset: labels and extractor modes, the cache and its key."""

import cv2
import numpy as np
import pytest

from pickplace.data.crops import CropDataset, CropSpec, collect, load
from pickplace.data.synth import SynthConfig, build, write


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=8, n_scenes=2, n_scene_objects=10, distractors_per_scene=1)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("crops") / "ds")


def test_label_crops_balance_shape_and_range(tiny):
    cs = collect(CropSpec(str(tiny), "train", crops="labels", preprocess="resize"))
    assert cs.x.shape == (8, 20, 20) and cs.x.dtype == np.float32
    assert cs.y.tolist() == [0, 1] * 4  # CAP, RES alternate in the synthetic train split
    assert 0 <= cs.x.min() and cs.x.max() <= 1 and cs.x.mean() > 0.3
    assert cs.image.tolist() == list(range(8)) and cs.stats["objects"] == 8
    ds = CropDataset(cs)
    x, y = ds[3]
    assert x.shape == (1, 20, 20) and int(y) == 1 and len(ds) == 8


def test_both_gives_the_label_box_and_the_blob_of_each_object(tiny):
    lab = collect(CropSpec(str(tiny), "train", crops="labels"))
    ext = collect(CropSpec(str(tiny), "train", crops="extractor"))
    both = collect(CropSpec(str(tiny), "train", crops="both"))
    assert len(both.y) == len(lab.y) + len(ext.y) == 16
    # Per object: its label-box crop first, then its blob's crop, same image, same class.
    assert np.array_equal(both.x[0::2], lab.x) and np.array_equal(both.x[1::2], ext.x)
    assert both.image.tolist() == [i for i in range(8) for _ in (0, 1)]
    assert np.array_equal(both.y[0::2], both.y[1::2])
    with pytest.raises(ValueError, match="crops='boxes'"):
        collect(CropSpec(str(tiny), "train", crops="boxes"))


def test_scene_crops_skip_the_other_class(tiny):
    cs = collect(CropSpec(str(tiny), "scenes", crops="labels"))
    assert len(cs.y) == 10  # the two OTHER distractors are not classifier classes
    assert cs.stats["objects"] == 10


def test_center_model2_pads_short_sides_with_white(tiny):
    cs = collect(CropSpec(str(tiny), "train", crops="labels", preprocess="center"))
    padded = 0
    for x, (_, _, w, h) in zip(cs.x, cs.box, strict=True):
        if h < 20:  # rows above and below the content are the white background
            assert (x[0] == 1.0).all() and (x[-1] == 1.0).all()
            padded += 1
        if w < 20:
            assert (x[:, 0] == 1.0).all() and (x[:, -1] == 1.0).all()
            padded += 1
        if w >= 20 and h >= 20:
            assert x[0].min() < 1.0  # fills the frame: no white margin
    assert padded > 0


def test_cache_hits_and_its_key_follows_every_setting(tiny, tmp_path):
    spec = CropSpec(str(tiny), "train", crops="labels")
    a = load(spec, tmp_path)
    assert len(list(tmp_path.glob("crops-*.npz"))) == 1
    b = load(spec, tmp_path)
    assert np.array_equal(a.x, b.x) and a.files == b.files and b.stats == a.stats
    load(CropSpec(str(tiny), "train", crops="labels", preprocess="center"), tmp_path)
    load(CropSpec(str(tiny), "train", crops="labels", size=16), tmp_path)
    assert len(list(tmp_path.glob("crops-*.npz"))) == 3
    files = sorted((tiny / "images" / "train").iterdir())
    k1 = spec.key(files)
    assert k1 != CropSpec(str(tiny), "train", crops="extractor").key(files)
    assert k1 != CropSpec(str(tiny), "train", crops="labels", classes=("RES", "CAP")).key(files)
    # The extractor's settings only matter when crops come from the extractor.
    assert k1 == CropSpec(str(tiny), "train", crops="labels", extractor={"name": "robust"}).key(
        files
    )


def test_unknown_classes_are_an_error(tiny):
    with pytest.raises(ValueError, match="none of the classes"):
        collect(CropSpec(str(tiny), "train", classes=("LED",), crops="labels"))


def _centres(box):
    return box[:, :2] + box[:, 2:] / 2


def test_negatives_targets_follow_the_frames_exhaustive_classes(tiny, tmp_path):
    import shutil

    from pickplace.data.yolo import pixel_box, read_labels
    from pickplace.vision.geometry import centres_in_boxes

    # The scenes with two parts' labels taken away: their blobs now lie on no label box.
    root = tmp_path / "ds"
    shutil.copytree(tiny, root)
    for name in ("scene_000", "scene_001"):
        lab = root / "labels" / "scenes" / f"{name}.txt"
        lab.write_text("".join(lab.read_text().splitlines(keepends=True)[1:]))
    full = collect(CropSpec(str(root), "scenes", crops="labels", negatives=True))
    t, y = full.t, full.y
    # 8 label boxes (one-hot), the 2 OTHER distractor boxes and every blob on no box (0, 0).
    assert full.stats["other_boxes"] == 2 and full.stats["negatives"] >= 2
    assert len(y) == 8 + 2 + full.stats["negatives"]
    assert np.array_equal(t[y >= 0], np.eye(2, dtype=np.float32)[y[y >= 0]])
    assert (t[y < 0] == 0).all() and not np.isnan(t).any()
    # A negative blob's centre lies in no label box of its frame (those count as the box).
    for i, name in enumerate(full.files):
        labels = read_labels(root, "scenes", root / "images" / "scenes" / name, 1134, 756)
        boxes = np.array([pixel_box(b.bbox, 1134, 756) for b in labels], np.int64)
        negs = [b for b in full.box[(full.image == i) & (y < 0)]
                if not (boxes == b).all(1).any()]  # the distractors' own boxes aside
        assert len(negs) >= 1
        assert not centres_in_boxes(boxes, _centres(np.array(negs, float))).any()
    # Partial: scene_000 labels only CAP in full -> its blobs are 0 for CAP, unknown for RES;
    # scene_001 matches no pattern -> it labels nothing in full, so no blob of it is a crop.
    part = collect(CropSpec(str(root), "scenes", crops="labels", negatives=True,
                            exhaustive={"scene_000*": ["CAP"]}))
    blob0 = np.isnan(part.t[:, 1])
    assert blob0.sum() > 0 and (part.image[blob0] == 0).all() and (part.t[blob0, 0] == 0).all()
    assert part.stats["negatives"] == blob0.sum() < full.stats["negatives"]
    with pytest.raises(ValueError, match=r"pattern '3_\*' matches none of the 2 frames"):
        collect(CropSpec(str(root), "scenes", negatives=True, exhaustive={"3_*": ["CAP"]}))
    with pytest.raises(ValueError, match="class 'DIODE' is not one of"):
        collect(CropSpec(str(root), "scenes", negatives=True, exhaustive={"s*": ["DIODE"]}))


def test_label_pad_grows_each_box_inside_its_bounds_and_keeps_the_old_key(tiny):
    plain = collect(CropSpec(str(tiny), "train", crops="labels"))
    spec = CropSpec(str(tiny), "train", crops="labels", label_pad=(0.1, 0.4))
    a, b = collect(spec), collect(spec)
    assert np.array_equal(a.box, b.box) and np.array_equal(a.x, b.x)  # seeded per (image, box)
    width = cv2.imread(str(sorted((tiny / "images" / "train").iterdir())[0])).shape[1]
    for (x, y, w, h), (px, py, pw, ph) in zip(plain.box, a.box, strict=True):
        # Every side moved out by 10-40 % of the box's size (rounded; clipped at the image).
        assert px <= x - 0.1 * w + 0.5 or px == 0
        assert px >= x - 0.4 * w - 0.5 and py >= y - 0.4 * h - 0.5
        assert px + pw >= x + w + 0.1 * w - 0.5 or px + pw == width
        assert pw <= w * 1.8 + 1 and ph <= h * 1.8 + 1
    assert not np.array_equal(plain.x, a.x)
    files = sorted((tiny / "images" / "train").iterdir())
    # No padding: the key of the crops made before the setting existed (caches stay valid).
    assert CropSpec(str(tiny), "train", crops="labels", label_pad=(0.0, 0.0)).key(files) == (
        CropSpec(str(tiny), "train", crops="labels").key(files)
    )
    assert spec.key(files) != CropSpec(str(tiny), "train", crops="labels").key(files)
