"""The FE accuracy rule on hand-made frames."""

import numpy as np

from pickplace.evaluation.match import match_frame, nearest_one, score

BOXES = np.array([[10, 10, 20, 10], [50, 50, 10, 30], [100, 0, 5, 5]])


def test_found_means_exactly_one_centre_inside():
    # box 0: one detection (found); box 1: two (merged/split -> not found); box 2: none (missed);
    # plus one false detection far away.
    dets = np.array([[20, 15], [55, 60], [55, 70], [300, 300]])
    m = match_frame(BOXES, dets)
    assert m.hits.tolist() == [1, 2, 0]
    assert m.found == 1
    assert m.owner.tolist() == [0, -1, -1, -1]
    assert np.allclose(m.center_err, [0.0])
    s = score([m], [len(dets)])
    assert (s.objects, s.detections, s.found) == (3, 4, 1)
    assert s.recall == 1 / 3 and s.precision == 1 / 4


def test_edges_count_as_inside_and_errors_scale():
    m = match_frame(BOXES[:1], np.array([[30, 20]]))  # the box's far corner
    assert m.found == 1 and np.isclose(m.center_err[0], np.hypot(10, 5))
    s = score([m, m], [1, 1], scale=[2.0, 4.0])
    assert s.recall == 1.0 and np.allclose(s.center_err, [np.hypot(10, 5) / 2, np.hypot(10, 5) / 4])


def test_empty_frames():
    m = match_frame(np.zeros((0, 4)), np.zeros((0, 2)))
    assert m.found == 0 and len(m.owner) == 0
    s = score([m], [0])
    assert np.isnan(s.recall) and np.isnan(s.precision)


def test_the_nearest_rule_gives_each_centre_to_its_own_part_where_boxes_overlap():
    # Two tilted parts side by side: each axis-aligned box holds both true centres.
    boxes = np.array([[0, 0, 40, 40], [20, 10, 40, 40]])
    centres = np.array([[20, 20], [40, 30]])
    assert match_frame(boxes, centres).found == 0  # the strict rule: two centres in each box
    assert nearest_one(boxes, centres).tolist() == [0, 1]
    # a second centre on part 0 (nearer its centre than part 1's) unfinds part 0 only
    assert nearest_one(boxes, np.array([[20, 20], [40, 30], [15, 18]])).tolist() == [-1, 1]
    # a centre outside every box counts for none; a box with no centre is not found
    assert nearest_one(boxes, np.array([[20, 20], [200, 200]])).tolist() == [0, -1]


def test_the_nearest_rule_measures_pixels_and_agrees_where_boxes_do_not_overlap():
    # a thin resistor's box across a large can's: a centre 2.5 px off the resistor's centre line
    # and 18.5 px from the can's centre goes to the resistor, the nearer in pixels
    boxes = np.array([[0, 0, 40, 6], [0, 4, 40, 40]])  # centres (20, 3) and (20, 24)
    assert nearest_one(boxes, np.array([[20, 5.5]])).tolist() == [0, -1]
    assert nearest_one(boxes, np.array([[20, 5.5], [20, 24]])).tolist() == [0, 1]
    dets = np.array([[20, 15], [55, 60], [55, 70], [300, 300]])
    assert nearest_one(BOXES, dets).tolist() == [0, -1, -1]
    assert nearest_one(np.zeros((0, 4)), np.zeros((0, 2))).tolist() == []
    assert nearest_one(BOXES, np.zeros((0, 2))).tolist() == [-1, -1, -1]
