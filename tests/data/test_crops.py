"""Classifier crops from a YOLO dataset: labels and extractor modes, the cache and its key."""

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
