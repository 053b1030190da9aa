"""locate (pickplace/vision/locate.py): each object's long axis in pixels of the frame as given."""

import numpy as np
import pytest

from pickplace.vision.blobs import find_blobs
from pickplace.vision.locate import WorkspaceSpec, locate
from tests.vision.test_geometry import _bar, _diff


def _dark(bgr: np.ndarray):
    """A stand-in extractor: the dark pixels' blobs, with their masks."""
    return find_blobs(bgr[..., 0] < 128)


def _frame(angle: float) -> np.ndarray:
    img = np.full((200, 400, 3), 255, np.uint8)
    img[_bar(angle, size=(400, 200), long=200, short=50)] = 0
    return img


@pytest.mark.parametrize("angle", [0, 30, 90, 150])
def test_the_angle_is_in_frame_pixels_when_the_frame_is_resized_to_the_workspace(angle):
    # size_cm 20 x 20 at 10 px/cm: the 400 x 200 frame is squeezed to 200 x 200 to extract.
    fitted = locate(_frame(angle), _dark, WorkspaceSpec(px_per_cm=10.0, size_cm=(20.0, 20.0)))
    as_is = locate(_frame(angle), _dark, WorkspaceSpec(px_per_cm=10.0))
    assert len(fitted) == len(as_is) == 1
    assert fitted[0].blob.mask is None  # _scaled drops it: the angle came from the fitted one
    assert _diff(fitted[0].angle_deg, angle) <= 3 and _diff(as_is[0].angle_deg, angle) <= 3
