"""One label box (yolo.pixel_box): the crop a model is served for a label box is the one it was
trained on, and a whole-pixel body read back from its 6-decimal label line is the body again."""

from pathlib import Path

import numpy as np
import pytest

from pickplace.data.crops import CropSpec, collect
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.yolo import (
    class_pixel_boxes,
    format_label,
    parse_labels,
    pixel_box,
    read_data_yaml,
    split_images,
)
from pickplace.paper import PX_PER_CM_96DPI
from pickplace.runtime.bundle import Bundle
from pickplace.runtime.predictor import Predictor
from pickplace.vision.image import read_image

CLASSES = ["CAP", "RES"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=8, n_scenes=2, n_scene_objects=10, distractors_per_scene=1)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("labelbox") / "ds")


def served(method: str) -> Predictor:
    """The deployed predictor's crop path; no model is needed to compare its inputs."""
    meta = {
        "classes": CLASSES,
        "preprocess": {"method": method, "size": 20},
        "extractor": {"name": "robust"},
        "workspace": {"px_per_cm": PX_PER_CM_96DPI},
    }
    return Predictor(Bundle(Path("."), meta, session=None))


@pytest.mark.parametrize("method", ["resize", "center"])
@pytest.mark.parametrize("split", ["train", "scenes"])
def test_a_label_box_is_served_the_crop_it_was_trained_on(tiny, split, method):
    trained = collect(CropSpec(str(tiny), split, crops="labels", preprocess=method))
    pred, names = served(method), read_data_yaml(tiny)["names"]
    n = 0
    for i, path in enumerate(split_images(tiny, split)):
        bgr = read_image(path)
        h, w = bgr.shape[:2]
        boxes = class_pixel_boxes(tiny, split, path, w, h, CLASSES, names)  # detector=labels
        mine = trained.image == i
        assert boxes == [tuple(b) for b in trained.box[mine].tolist()]  # the same pixels
        assert np.array_equal(pred.crops(bgr, boxes), trained.x[mine])  # the same 20x20 input
        n += len(boxes)
    assert n == len(trained.y) > 0


def test_a_whole_pixel_body_reads_back_as_itself():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        width, height = (int(v) for v in rng.integers(20, 4000, 2))
        x, y = int(rng.integers(0, width - 1)), int(rng.integers(0, height - 1))
        w, h = int(rng.integers(1, width - x + 1)), int(rng.integers(1, height - y + 1))
        (box,) = parse_labels(format_label(0, (x, y, w, h), width, height), width, height)
        assert pixel_box(box.bbox, width, height) == (x, y, w, h)


def test_a_cut_pixel_is_taken_in_whole_inside_the_image():
    assert pixel_box((10.2, 5.5, 3.1, 2.0), 100, 100) == (10, 5, 4, 3)  # floor / ceil
    assert pixel_box((-3.0, -2.0, 10.0, 10.0), 5, 5) == (0, 0, 5, 5)  # clipped
    assert pixel_box((99.5, 49.9, 0.0, 0.0), 100, 50) == (99, 49, 1, 1)  # at least 1 px
    assert pixel_box((100.0, 50.0, 0.0, 0.0), 100, 50) == (99, 49, 1, 1)  # on the far edge
