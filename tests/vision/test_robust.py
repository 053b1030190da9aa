"""The robust extractor on frames drawn here: leads, touching bodies, sizes, a tray with a hand."""

import dataclasses

import cv2
import numpy as np
import pytest
from omegaconf import ListConfig

from pickplace.data.synth import SynthConfig, build
from pickplace.evaluation.match import match_frame
from pickplace.vision.robust import (
    PARTSCOUNTER_PX_PER_CM,
    ROBUST_PARTSCOUNTER,
    RobustConfig,
    extract_robust,
)
from pickplace.vision.robust import split as sp
from pickplace.vision.robust import stages as st
from tests.conftest import compose_cfg

PPC = 96 / 2.54  # the default scale: 37.8 px/cm
WHITE, DARK, LEAD = (240, 240, 240), (40, 40, 45), (150, 150, 155)


def sheet(h=240, w=320) -> np.ndarray:
    return np.full((h, w, 3), WHITE, np.uint8)


def centres(blobs) -> np.ndarray:
    return np.array([b.center for b in blobs], np.float64).reshape(-1, 2)


def edges(bbox) -> np.ndarray:
    """[x0, y0, x1, y1] of an [x, y, w, h] box: each edge is what a 'within n px' test means."""
    x, y, w, h = bbox
    return np.array([x, y, x + w, y + h], np.float64)


def test_leads_are_removed_so_the_box_is_the_body():
    img = sheet()
    cv2.rectangle(img, (140, 110), (179, 129), DARK, -1)  # body: 40 x 20 px at (140, 110)
    cv2.line(img, (40, 120), (140, 120), LEAD, 2)  # axial leads, 2 px (0.05 cm) wide
    cv2.line(img, (179, 120), (300, 60), LEAD, 2)
    (blob,) = extract_robust(img)
    assert np.abs(edges(blob.bbox) - edges((140, 110, 40, 20))).max() <= 2
    assert blob.mask.shape == (blob.bbox[3], blob.bbox[2]) and blob.area > 0.8 * 40 * 20


def test_two_touching_bodies_are_split_with_centres_near_truth():
    img = sheet()
    truth = [(120.0, 120.0), (159.0, 120.0)]  # two 1 cm cans standing, touching
    for c in truth:
        cv2.circle(img, (int(c[0]), int(c[1])), 20, DARK, -1, cv2.LINE_AA)
    blobs = extract_robust(img)
    assert len(blobs) == 2
    got = sorted(b.center for b in blobs)
    assert np.allclose(got, truth, atol=3)


def test_two_cans_touching_in_a_v_are_split():
    img = sheet()
    body = np.array([[-20, -10], [20, -10], [20, 10], [-20, 10]], np.float64)
    truth = [(130.0, 120.0, 30), (162.0, 120.0, -30)]  # centre x, y, angle: a V, tips touching
    for cx, cy, ang in truth:
        a = np.radians(ang)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        cv2.fillPoly(img, [np.rint(body @ rot.T + (cx, cy)).astype(np.int32)], DARK)
    blobs = extract_robust(img)
    assert len(blobs) == 2
    assert np.allclose(sorted(b.center for b in blobs), [t[:2] for t in truth], atol=3)


def test_size_filter_in_cm_drops_a_speck_and_a_huge_blob():
    img = sheet(400, 600)
    cv2.rectangle(img, (50, 50), (89, 69), DARK, -1)  # a part: 1.1 x 0.5 cm
    cv2.rectangle(img, (300, 300), (302, 302), DARK, -1)  # speck: 3 x 3 px, 0.006 cm^2
    cv2.rectangle(img, (250, 40), (560, 260), DARK, -1)  # 8 x 6 cm: no part is that big
    (blob,) = extract_robust(img)
    assert np.abs(edges(blob.bbox) - edges((50, 50, 40, 20))).max() <= 2
    # Read at four times the px/cm (a camera four times closer) the part is too small to be one.
    assert extract_robust(img, px_per_cm=PPC * 4) == []


def test_size_limits_follow_the_config():
    img = sheet()
    cv2.rectangle(img, (100, 100), (139, 119), DARK, -1)  # 0.56 cm^2
    assert len(extract_robust(img)) == 1
    assert extract_robust(img, RobustConfig(max_area_cm2=0.4)) == []
    assert extract_robust(img, RobustConfig(min_area_cm2=0.7, max_area_cm2=3)) == []


def tray_frame() -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """A bright tray on a dark desk, a skin-coloured hand reaching in from the left, one part."""
    img = np.full((360, 480, 3), (45, 40, 38), np.uint8)  # desk
    cv2.rectangle(img, (80, 60), (420, 320), (215, 222, 220), -1)  # tray
    cv2.ellipse(img, (40, 200), (110, 45), 0, 0, 360, (120, 150, 200), -1)  # hand
    cv2.rectangle(img, (250, 150), (289, 169), DARK, -1)  # part: 40 x 20
    cv2.line(img, (200, 160), (250, 160), LEAD, 2)
    return img, (250, 150, 40, 20)


def test_workspace_mask_keeps_the_tray_and_drops_the_desk():
    img, _ = tray_frame()
    gray = st.shrink_to(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), 4)
    ws = st.workspace_mask(gray, rel=0.75, close=5, margin=0, full_share=0.9)
    assert ws.shape == gray.shape
    assert ws[60 // 4 + 5, 400 // 4] and ws[160 // 4, 270 // 4]  # tray, and the part on it
    assert not ws[5, 5] and not ws[-3, -3] and not ws[200 // 4, 5]  # desk, and the hand
    white = np.full((90, 120), 240, np.uint8)
    cv2.rectangle(white, (10, 10), (30, 20), 60, -1)  # a part on a sheet that fills the frame
    assert st.workspace_mask(white, 0.75, 5, 1, 0.9).all()


def test_tray_frame_finds_the_part_and_nothing_on_the_desk():
    img, box = tray_frame()
    blobs, stages = extract_robust(img, debug=True)
    hits = [b for b in blobs if np.abs(edges(b.bbox) - edges(box)).max() <= 2]
    assert len(hits) == 1
    for b in blobs:  # the rest, if any, lie on the hand's outline, not on the desk
        if b is hits[0]:
            continue
        cx, cy = b.center
        assert 80 <= cx <= 420 and 60 <= cy <= 320
        assert ((cx - 40) / 110) ** 2 + ((cy - 200) / 45) ** 2 < 1.5
    ws = stages["workspace"]
    assert ws[10, 10].max() < 20 and ws[95, 150].min() > 100  # desk dimmed, tray not
    # Edge rejection drops what the hand's outline cuts, and keeps the part.
    (blob,) = extract_robust(img, RobustConfig(reject_edge=True))
    assert np.abs(edges(blob.bbox) - edges(box)).max() <= 2


def test_debug_stages_are_pictures_of_every_stage():
    img = sheet(200, 300)
    cv2.rectangle(img, (100, 80), (139, 99), DARK, -1)
    blobs, stages = extract_robust(img, debug=True)
    assert list(stages) == ["workspace", "foreground", "leads_removed", "split", "final"]
    for name, pic in stages.items():
        assert pic.dtype == np.uint8 and pic.ndim == 3 and pic.shape[2] == 3, name
    assert stages["final"].shape == img.shape
    assert stages["foreground"].shape == (100, 150, 3)  # work scale 0.5
    assert len(blobs) == 1 and stages["final"][80, 120].tolist() == [0, 200, 0]  # box drawn


def test_boxes_are_in_full_resolution_pixels_at_any_work_scale():
    img = sheet()
    cv2.rectangle(img, (141, 111), (180, 130), DARK, -1)
    for scale in (1.0, 0.5, 0.25):
        (blob,) = extract_robust(img, RobustConfig(work_scale=scale))
        assert np.allclose(blob.bbox, (141, 111, 40, 20), atol=1 / scale + 1), scale


@pytest.mark.parametrize("change", [
    {"foreground": "edges"}, {"foreground": "both"}, {"split": "necks"}, {"split": "none"},
    {"workspace": "full", "reject_edge": True}, {"workspace": "none"}, {"core_dark_rel": 0.0},
    {"chroma_above": 0.0},
])
def test_every_method_choice_finds_a_lone_part(change):
    img = sheet()
    cv2.rectangle(img, (140, 110), (179, 129), DARK, -1)
    cv2.line(img, (40, 120), (140, 120), LEAD, 2)
    (blob,) = extract_robust(img, RobustConfig(**change))
    assert np.allclose(blob.center, (160, 120), atol=3)


def test_necks_split_two_discs_as_the_dents_do():
    mask = np.zeros((40, 70), np.uint8)
    cv2.circle(mask, (20, 20), 12, 1, -1)
    cv2.circle(mask, (44, 20), 11, 1, -1)
    for pieces in (sp.split_necks(mask.view(bool), 0.7, 1.5),
                   sp.cut_at_dents(mask.view(bool), 3, 50, 0.6)):
        assert len(pieces) == 2 and sum(int(p.sum()) for p in pieces) == int(mask.sum())


def test_one_long_body_is_not_cut():
    mask = np.zeros((30, 80), np.uint8)
    cv2.rectangle(mask, (5, 8), (74, 20), 1, -1)
    assert len(sp.cut_at_dents(mask.view(bool), 3, 50, 0.6)) == 1
    assert len(sp.split_necks(mask.view(bool), 0.7, 1.5)) == 1


def test_edge_rejection_drops_a_part_cut_by_the_frame():
    img = sheet()
    cv2.rectangle(img, (0, 100), (25, 119), DARK, -1)  # sticks out of the frame on the left
    cv2.rectangle(img, (150, 100), (189, 119), DARK, -1)
    assert len(extract_robust(img)) == 2
    (blob,) = extract_robust(img, RobustConfig(workspace="full", reject_edge=True))
    assert blob.bbox[0] == 150


def test_bad_frames_and_settings_are_errors_and_tiny_frames_are_empty():
    with pytest.raises(ValueError, match="BGR"):
        extract_robust(np.zeros((20, 20), np.uint8))
    with pytest.raises(ValueError, match="workspace"):
        RobustConfig(workspace="tray")
    with pytest.raises(ValueError, match="split"):
        RobustConfig(split="watershed")
    with pytest.raises(ValueError, match="work_scale"):
        RobustConfig(work_scale=0)
    assert extract_robust(sheet(5, 5)) == []
    assert extract_robust(sheet(1, 1)) == []


def test_partscounter_preset_is_what_the_command_line_composes():
    """A library caller's preset and scale are `extractor=robust workspace=partscounter`'s."""
    cfg = compose_cfg("extract", ["extractor=robust", "workspace=partscounter", "source=x"])
    assert PARTSCOUNTER_PX_PER_CM == cfg.workspace.px_per_cm
    composed = {k: tuple(v) if isinstance(v, ListConfig) else v
                for k, v in cfg.extractor.items() if k != "name"}
    assert dataclasses.asdict(ROBUST_PARTSCOUNTER) == composed


def test_a_small_synthetic_scene_is_found():
    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=2, n_scene_objects=16,
                      distractors_per_scene=0)
    scenes = build(cfg)["scenes"]
    found = objects = 0
    for _, img, rec, _ in scenes:
        boxes = np.array([o["bbox"] for o in rec["objects"]], np.float64)
        m = match_frame(boxes, centres(extract_robust(img, px_per_cm=PPC)))
        found += m.found
        objects += len(boxes)
    assert objects == 16 and found / objects >= 0.9


def test_a_notched_disc_is_one_body_but_a_v_of_two_bodies_is_cut():
    # A standing can's light top leaves a notch in the outline: one lone dent, a convex blob.
    disc = np.zeros((40, 40), np.uint8)
    cv2.circle(disc, (20, 20), 12, 1, -1)
    cv2.rectangle(disc, (24, 22), (33, 26), 0, -1)
    disc = disc.view(bool)
    assert sp.solidity(disc) > 0.88 and sp.dents_of(disc, 3)
    assert len(sp.cut_at_dents(disc, 3, 50, 0.6)) == 2  # the notch alone would cut it ...
    assert len(sp.cut_at_dents(disc, 3, 50, 0.6, max_solidity=0.88,
                               one_body=int(disc.sum()))) == 1  # ... not when one body's size
    # Two bars in a V: a lone dent too, but the blob is far from convex, so it is still cut.
    v = np.zeros((60, 60), np.uint8)
    cv2.line(v, (8, 8), (30, 50), 1, 9)
    cv2.line(v, (30, 50), (52, 8), 1, 9)
    v = v.view(bool)
    assert sp.solidity(v) < 0.88
    assert len(sp.cut_at_dents(v, 3, 50, 0.6, max_solidity=0.88, one_body=int(v.sum()))) == 2
