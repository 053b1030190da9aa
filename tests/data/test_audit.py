"""The audit file (pickplace/data/audit.py) and `data.audit`: its frames' boxes and exhaustive
classes replace the label files' and the rule's in every reader of label boxes."""

import json
import multiprocessing
import threading

import numpy as np
import pytest

from pickplace.data.audit import (
    AuditBox,
    FrameAudit,
    frame_key,
    frame_to_json,
    parse_frame,
    read_audit,
    save_frame,
)
from pickplace.data.crops import CropSpec, collect
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.yolo import read_labels, split_images
from pickplace.errors import UserError
from pickplace.training.data import crop_spec, load_train_data
from tests.conftest import compose_cfg

GOOD = {"width": 100, "height": 50,
        "boxes": [{"label": "CAP", "bbox": [10, 5, 20, 10], "from": "label", "score": None,
                   "checked": False},
                  {"label": "OTHER", "bbox": [60.5, 20, 40, 30], "from": "proposal",
                   "score": 0.93, "checked": True}],
        "exhaustive": ["CAP"], "rejected": [[1.0, 2.0, 3.0, 4.0]], "who": "ann",
        "when": "2026-12-19T00:40:00Z"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=8, n_scenes=2, n_scene_objects=10, distractors_per_scene=1)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("audit") / "ds")


def test_a_frame_reads_back_as_it_was_written():
    f = parse_frame(GOOD)
    assert f.boxes[1] == AuditBox("OTHER", (60.5, 20.0, 40.0, 30.0), "proposal", 0.93, True)
    assert f.rejected == ((1.0, 2.0, 3.0, 4.0),)
    old = parse_frame({k: v for k, v in GOOD.items() if k != "rejected"})  # both keys optional
    assert old.rejected == () and not parse_frame({**GOOD, "boxes": [
        {k: v for k, v in GOOD["boxes"][0].items() if k != "checked"}]}).boxes[0].checked
    assert f.exhaustive == ("CAP",) and (f.width, f.height, f.who) == (100, 50, "ann")
    assert frame_to_json(f) == {**GOOD, "boxes": [{**b, "bbox": [float(v) for v in b["bbox"]]}
                                                  for b in GOOD["boxes"]]}
    assert parse_frame(frame_to_json(f)) == f
    assert frame_key("train", "a.jpg") == "train/a.jpg"


def _box(**kw):
    return {**GOOD, "boxes": [{**GOOD["boxes"][0], **kw}]}


@pytest.mark.parametrize("bad, msg", [
    ({k: v for k, v in GOOD.items() if k != "exhaustive"}, "missing key 'exhaustive'"),
    ({**GOOD, "width": 0}, "width=0: expected a whole number of pixels > 0"),
    (_box(bbox=[1, 2, 3]), "boxes[0].bbox=[1, 2, 3]: expected 4 finite numbers"),
    (_box(bbox=[1, 2, float("nan"), 3]), "boxes[0].bbox=[1, 2, nan, 3]: expected 4 finite"),
    (_box(bbox=[1, 2, 0, 3]), "boxes[0].bbox=[1, 2, 0, 3]: width and height must be > 0"),
    (_box(bbox=[90, 5, 12, 10]), "boxes[0].bbox=[90, 5, 12, 10]: outside the 100x50 image"),
    (_box(label=""), "boxes[0].label='': expected a non-empty string"),
    (_box(label=3), "boxes[0].label=3: expected a non-empty string"),
    (_box(**{"from": "guess"}), "boxes[0].from='guess': choose one of label, proposal, drawn"),
    ({**GOOD, "exhaustive": "CAP"}, "exhaustive='CAP': expected a list of class names"),
    ({**GOOD, "exhaustive": [1]}, "exhaustive=[1]: expected a list of class names"),
    (_box(checked="yes"), "boxes[0].checked='yes': expected true or false"),
    ({**GOOD, "rejected": [[1, 2, 3]]}, "rejected[0]=[1, 2, 3]: expected 4 finite numbers"),
    ({**GOOD, "rejected": [[95, 2, 30, 3]]}, "rejected[0]=[95, 2, 30, 3]: outside the 100x50"),
    ({**GOOD, "rejected": "none"}, "rejected='none': expected a list"),
])
def test_a_malformed_frame_says_what_is_wrong(bad, msg):
    with pytest.raises(ValueError) as e:
        parse_frame(bad)
    assert str(e.value).startswith(msg)


def test_a_box_may_touch_the_border_within_a_pixel():
    assert parse_frame(_box(bbox=[-0.5, 0, 100.9, 50.5])).boxes[0].bbox == (-0.5, 0, 100.9, 50.5)


def test_read_audit_missing_is_empty_and_malformed_names_the_file(tmp_path):
    p = tmp_path / "a.json"
    assert read_audit(p) == {}
    p.write_text("{oops")
    with pytest.raises(ValueError, match=f"{p}: not a valid audit file"):
        read_audit(p)
    p.write_text(json.dumps({"version": 2, "frames": {}}))
    with pytest.raises(ValueError, match=f"{p}: not an audit file of version 1 \\(version 2\\)"):
        read_audit(p)
    p.write_text(json.dumps({"version": 1, "frames": {"train/x.jpg": {**GOOD, "height": -1}}}))
    with pytest.raises(ValueError, match=f"{p}: frame train/x.jpg: height=-1"):
        read_audit(p)


def test_saves_keep_every_other_frame_and_write_stable_json(tmp_path):
    p = tmp_path / "audit.json"
    f = parse_frame(GOOD)
    save_frame(p, "train", "b.jpg", f)
    save_frame(p, "train", "a.jpg", f)
    save_frame(p, "train", "b.jpg", FrameAudit(100, 50, (), ("RES",)))
    got = read_audit(p)
    assert got == {"train/a.jpg": f, "train/b.jpg": FrameAudit(100, 50, (), ("RES",))}
    text = p.read_text()
    doc = json.loads(text)
    assert text == json.dumps(doc, sort_keys=True, indent=1) + "\n" and doc["version"] == 1
    assert list(doc["frames"]) == ["train/a.jpg", "train/b.jpg"]


def _saver(p, t: int) -> None:
    for i in range(25):
        save_frame(p, "train", f"{t}_{i}.jpg", parse_frame(GOOD))


def test_saves_at_once_never_lose_a_frame(tmp_path):
    """Four processes (as two studio servers on one file would be) and two threads save 25
    frames each at once: every frame is there, and no save met a torn file (each reads it)."""
    p = tmp_path / "audit.json"
    procs = [multiprocessing.get_context("fork").Process(target=_saver, args=(p, t))
             for t in range(4)]
    errors: list[BaseException] = []

    def guarded(t: int) -> None:
        try:
            _saver(p, t)
        except BaseException as e:  # a thread's exception is otherwise only printed
            errors.append(e)

    threads = [threading.Thread(target=guarded, args=(t,)) for t in (4, 5)]
    for w in [*procs, *threads]:
        w.start()
    for w in procs:
        w.join()
        assert w.exitcode == 0
    for w in threads:
        w.join()
    assert errors == [] and len(read_audit(p)) == 150
    assert [q.name for q in tmp_path.iterdir()] in (["audit.json", "audit.json.lock"],
                                                     ["audit.json.lock", "audit.json"])


# scene_000 of the tiny set boxes CAP, CAP, OTHER (id 2), CAP; its last CAP is dropped below.
def _scene0(root, split="scenes"):
    p = split_images(root, split)[0]
    assert p.name == "scene_000.jpg"
    return read_labels(root, split, p, 1134, 756)


def _audit(tmp_path, root, exhaustive, name="audit.json"):
    boxes = _scene0(root)
    assert [b.cls for b in boxes] == [0, 0, 2, 0]
    kept = [AuditBox("CAP", b.bbox, "label") for b in boxes[:2]]
    kept += [AuditBox("OTHER", boxes[2].bbox, "label"), AuditBox("SCREW", (500, 500, 30, 20))]
    p = tmp_path / name
    save_frame(p, "scenes", "scene_000.jpg", FrameAudit(1134, 756, tuple(kept), exhaustive))
    return p


def test_read_labels_takes_an_audited_frame_s_boxes_by_name(tmp_path, tiny):
    p = _audit(tmp_path, tiny, ("CAP", "RES"))
    img = split_images(tiny, "scenes")[0]
    got = read_labels(tiny, "scenes", img, 567, 378, read_audit(p), ["CAP", "RES", "OTHER"])
    assert [(b.cls, b.name) for b in got] == [(0, "CAP"), (0, "CAP"), (2, "OTHER"), (-1, "SCREW")]
    assert got[3].bbox == (250.0, 250.0, 15.0, 10.0)  # scaled to the size asked for
    other = split_images(tiny, "scenes")[1]  # not audited: its label file
    assert len(read_labels(tiny, "scenes", other, 1134, 756, read_audit(p), ["CAP"])) == 8


def _by_frame(cs, i):
    on = cs.image == i
    return {"CAP": int((cs.y[on] == 0).sum()), "RES": int((cs.y[on] == 1).sum()),
            "none": int((cs.y[on] == -1).sum())}


def test_an_audit_changes_the_crops_and_which_blobs_are_negatives(tmp_path, tiny):
    spec = CropSpec(str(tiny), "scenes", crops="labels", negatives=True)
    base = collect(spec)
    assert _by_frame(base, 0) == {"CAP": 3, "RES": 0, "none": 1}  # the OTHER box
    assert base.stats["negatives"] == 0  # every blob lies in a box

    full = collect(CropSpec(**{**spec.__dict__,
                               "audit": str(_audit(tmp_path, tiny, ("CAP", "RES")))}))
    # One CAP fewer; SCREW (no class of the dataset) is a box of no class; the dropped CAP's
    # blob lies on no box now: a negative of both classes the frame boxes in full.
    assert _by_frame(full, 0) == {"CAP": 2, "RES": 0, "none": 3}
    assert full.stats["other_boxes"] == base.stats["other_boxes"] + 1
    assert full.stats["negatives"] == 1
    assert _by_frame(full, 1) == _by_frame(base, 1)  # the frame it does not list: as shipped
    neg = full.t[(full.image == 0) & (full.y == -1)]
    assert sorted(map(tuple, neg.tolist())) == [(0.0, 0.0)] * 3

    only_res = collect(CropSpec(**{**spec.__dict__,
                                   "audit": str(_audit(tmp_path, tiny, ("RES",), "r.json"))}))
    assert only_res.stats["negatives"] == 1  # 0 for RES, unknown for CAP
    t = only_res.t[(only_res.image == 0) & (only_res.y == -1)]
    unknown = t[np.isnan(t[:, 0])]
    assert unknown.shape == (1, 2) and unknown[0, 1] == 0.0

    none = collect(CropSpec(**{**spec.__dict__,
                               "audit": str(_audit(tmp_path, tiny, (), "n.json"))}))
    assert none.stats["negatives"] == 0  # it boxes nothing in full: no blob is known junk


def test_an_audit_is_part_of_the_cache_key(tmp_path, tiny):
    files = split_images(tiny, "scenes")
    plain = CropSpec(str(tiny), "scenes")
    a = _audit(tmp_path, tiny, ("CAP",))
    k1 = CropSpec(str(tiny), "scenes", audit=str(a)).key(files)
    assert k1 != plain.key(files)
    _audit(tmp_path, tiny, ("RES",))  # the same file, other content
    assert CropSpec(str(tiny), "scenes", audit=str(a)).key(files) != k1


def test_data_audit_reaches_the_training_crops(tmp_path, tiny):
    a = _audit(tmp_path, tiny, ("CAP", "RES"))
    cfg = compose_cfg("train", [f"data.root={tiny}", f"data.audit={a}", "data.split=scenes",
                                f"cache_dir={tmp_path}/c"])
    assert crop_spec(cfg).audit == str(a.resolve())
    assert compose_cfg("train", [f"data.root={tiny}"]).data.audit is None
    cfg = compose_cfg("train", [f"data.root={tiny}", f"data.audit={tmp_path}/typo.json"])
    with pytest.raises(UserError, match=f"data.audit={tmp_path}/typo.json: no such audit file"):
        load_train_data(cfg)


def test_data_audit_reaches_the_detector_s_frames(tmp_path, tiny):
    from pickplace.training.detect_data import load_frames

    a = _audit(tmp_path, tiny, ("RES",))
    cfg = compose_cfg("train", ["task=detect", "data=synthetic", f"data.root={tiny}",
                                "data.split=scenes", f"data.audit={a}"])
    frames, _ = load_frames(cfg, log=None)
    f0, f1 = sorted(frames, key=lambda f: f.name)
    # CAP, RES and (heatnet's default, model.other=true) OTHER; SCREW is none of them
    assert f0.cls.tolist() == [0, 0, 2, -1]
    # the audit's RES, not data.exhaustive=all; OTHER is background only where every part is boxed
    assert f0.labelled.tolist() == [False, True, False]
    assert np.isnan(f0.angles).all()  # the generator's angles describe other boxes now
    assert f1.cls.tolist() == [0, 0, 1, 1, 1, 1, 2, 1]
    assert f1.labelled.tolist() == [True, True, True]  # a synthetic frame boxes every part
    np.testing.assert_allclose(f0.boxes[3] / f0.scale, [500, 500, 30, 20], rtol=0, atol=0.5)
