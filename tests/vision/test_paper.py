import cv2
import numpy as np
import pytest

from pickplace.vision.paper import STAGES, PaperConfig, extract_paper


def scene(noise: float = 2.0):
    """Five dark or coloured parts on a white sheet; truth centres in pixel-edge coordinates
    (a box of pixels x0..x1 has centre (x0 + x1 + 1) / 2, as eq. 10-11 give for [x0, w])."""
    img = np.full((360, 480, 3), 245, np.uint8)
    truth = []
    for (x0, y0, x1, y1), colour in [((40, 40, 99, 69), (30, 30, 30)),
                                     ((300, 60, 329, 129), (160, 40, 20)),  # blue
                                     ((60, 250, 139, 279), (20, 20, 170))]:  # red
        cv2.rectangle(img, (x0, y0), (x1, y1), colour, -1)
        truth.append(((x0 + x1 + 1) / 2, (y0 + y1 + 1) / 2))
    for (cx, cy), axes, colour in [((220, 200), (40, 22), (40, 110, 40)),
                                   ((400, 280), (25, 25), (90, 60, 60))]:
        cv2.ellipse(img, (cx, cy), axes, 0, 0, 360, colour, -1)
        truth.append((cx + 0.5, cy + 0.5))
    rng = np.random.default_rng(7)
    img = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
    return img, np.array(truth)


@pytest.mark.parametrize("cfg", [PaperConfig(), PaperConfig(canny="fast")])
def test_finds_the_five_parts(cfg):
    img, truth = scene()
    blobs = extract_paper(img, cfg)
    assert len(blobs) == 5
    centres = np.array([b.center for b in blobs])
    for t in truth:
        assert np.min(np.hypot(*(centres - t).T)) <= 1.5


def test_debug_stages_for_the_figures():
    img, _ = scene()
    blobs, stages = extract_paper(img, debug=True)
    assert tuple(stages) == STAGES
    h, w = img.shape[:2]
    assert stages["gray"].shape == (h, w) and stages["gray"].dtype == np.uint8
    for k in ("binary", "edges", "dilated", "filled"):
        assert stages[k].shape == (h, w) and stages[k].dtype == bool
    assert stages["boxes"].shape == (h, w, 3) and stages["boxes"].dtype == np.uint8
    # The sheet is white in the Otsu image and the parts are not (Fig. 4).
    assert stages["binary"][5, 5] and not stages["binary"][55, 70]
    assert (stages["dilated"] >= stages["edges"]).all()
    assert (stages["filled"] >= stages["dilated"]).all()
    x, y, bw, bh = blobs[0].bbox
    assert stages["boxes"][y, x].tolist() == [0, 0, 255]  # a red box corner
    assert extract_paper(img) == blobs  # debug does not change the answer


def test_speck_and_frame_filters():
    img, _ = scene(noise=0)
    # The sheet's edge along the top and left of the frame: its box spans the whole image.
    # (A closed frame would be filled whole by imfill and swallow the parts: MATLAB would too.)
    cv2.line(img, (5, 5), (474, 5), (0, 0, 0), 2)
    cv2.line(img, (5, 5), (5, 354), (0, 0, 0), 2)
    cv2.rectangle(img, (200, 20), (203, 23), (0, 0, 0), -1)  # a 4x4 speck
    assert len(extract_paper(img)) == 5
    with pytest.raises(ValueError, match="canny_input"):
        PaperConfig(canny_input="edges")
