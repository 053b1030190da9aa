"""evaluate's montages: each miss and each false pick lands in the block that says why."""

from __future__ import annotations

import cv2
import numpy as np

from pickplace.detections import detection
from pickplace.evaluation.load import evaluate_split
from pickplace.evaluation.montage import COLS, blocks, write_montages


def test_each_miss_and_false_pick_is_cropped_into_its_block(tmp_path):
    (tmp_path / "images" / "s").mkdir(parents=True)
    (tmp_path / "labels" / "s").mkdir(parents=True)
    (tmp_path / "data.yaml").write_text("s: images/s\nnames: [CAP, RES]\n")
    img = np.full((100, 100, 3), 200, np.uint8)
    cv2.imwrite(str(tmp_path / "images" / "s" / "a.jpg"), img)
    # three CAP boxes: (15,15) found, (55,55) two centres in it, (85,85) none; one RES box
    (tmp_path / "labels" / "s" / "a.txt").write_text(
        "0 0.15 0.15 0.1 0.1\n0 0.55 0.55 0.1 0.1\n0 0.85 0.85 0.1 0.1\n1 0.15 0.85 0.1 0.1\n")
    dets = [detection([c[0] - 2, c[1] - 2, 4, 4], c, (0, 0), lab, 0.9) for c, lab in [
        ((15, 15), "CAP"), ((54, 54), "CAP"), ((56, 56), "CAP"), ((85, 15), "CAP"),
        ((15, 85), "CAP")]]
    ev = evaluate_split([{"image": "a.jpg", "width": 100, "height": 100, "detections": dets}],
                        tmp_path, "s", ["CAP", "RES"], "none")
    miss, false = blocks(ev.frames, ev.paths, ["CAP", "RES"])
    # the RES box holds one centre (a CAP detection): found, so not a miss, but a false CAP pick
    assert {k: len(v) for k, v in miss.items()} == {
        ("CAP", "2 centres"): 1, ("CAP", "no centre"): 1}
    assert {k: len(v) for k, v in false.items()} == {
        ("CAP", "shared"): 2, ("CAP", "no box"): 1, ("CAP", "RES"): 1}
    assert all(c.shape == (100, 100, 3) for v in false.values() for c in v)
    out = write_montages(tmp_path / "eval", ev.frames, ev.paths, ["CAP", "RES"])
    m = cv2.imread(str(out["false_picks"]))
    assert out["misses"].name == "misses.png" and m is not None
    assert m.shape[1] == 150 + COLS * 104 + 4  # gap.montage's label column and cells
