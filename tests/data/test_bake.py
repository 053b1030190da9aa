"""python -m pickplace.data.bake: a dataset with its audit applied, as a plain YOLO copy."""

import pytest

from pickplace.data.audit import AuditBox, FrameAudit, save_frame
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.yolo import parse_labels, read_data_yaml
from tests.conftest import run_module


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=4, n_scenes=2, n_scene_objects=6, distractors_per_scene=1)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("bake") / "ds")


BOXES = (AuditBox("RES", (100.0, 200.0, 40.0, 20.0), "drawn"),
         AuditBox("SCREW", (-0.5, 10.0, 30.0, 20.0), "proposal", 0.8),  # 0.5 px out: clipped
         AuditBox("CAP", (1000.0, 700.0, 50.0, 40.0), "label"))


def _bake(tiny, tmp_path, *args):
    return run_module("pickplace.data.bake", "data=synthetic", f"data.root={tiny}", *args,
                      cwd=tmp_path, timeout=120)


def test_a_baked_copy_has_the_audit_s_boxes_and_every_other_label_as_it_was(tiny, tmp_path):
    audit = tmp_path / "audit.json"
    save_frame(audit, "scenes", "scene_001.jpg", FrameAudit(1134, 756, BOXES, ("RES",)))
    r = _bake(tiny, tmp_path, f"data.audit={audit}", "out=baked")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "baked"
    frames = sorted((tiny / "images").glob("*/*.jpg"))
    # the audit replaced the frame's 5 label boxes by 3 of its own (the CAP "label" box is at no
    # label box's place, so it counts as added)
    assert r.stdout == (f"bake: {len(frames)} frames (1 audited) -> baked\n"
                        "bake: 1 frames audited, 1 changed; boxes added: CAP 1, RES 1, SCREW 1; "
                        "relabelled: none; removed: CAP 1, OTHER 1, RES 3; junk regions 0\n")
    names = read_data_yaml(out)["names"]
    assert names == ["CAP", "RES", "OTHER", "SCREW"]  # the audit's new class after the dataset's
    got = (out / "labels" / "scenes" / "scene_001.txt").read_text()
    assert got == ("1 0.105820 0.277778 0.035273 0.026455\n"
                   "3 0.013007 0.026455 0.026014 0.026455\n"
                   "0 0.903880 0.952381 0.044092 0.052910\n")
    back = parse_labels(got, 1134, 756)
    assert [names[b.cls] for b in back] == ["RES", "SCREW", "CAP"]
    assert back[0].bbox == pytest.approx((100, 200, 40, 20), abs=1e-3)
    assert back[1].bbox == pytest.approx((0, 10, 29.5, 20), abs=1e-3)
    for img in frames:
        split = img.parent.name
        assert (out / "images" / split / img.name).read_bytes() == img.read_bytes()
        if img.name != "scene_001.jpg":
            src = tiny / "labels" / split / f"{img.stem}.txt"
            assert (out / "labels" / split / f"{img.stem}.txt").read_bytes() == src.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["audit.json", "audit.json.lock", "baked"]


def test_without_an_audit_it_is_a_plain_copy(tiny, tmp_path):
    r = _bake(tiny, tmp_path, "out=plain")
    assert r.returncode == 0 and r.stdout.endswith("(0 audited) -> plain\n"), r.stderr
    for src in (tiny / "labels").glob("*/*.txt"):
        rel = src.relative_to(tiny)
        assert (tmp_path / "plain" / rel).read_bytes() == src.read_bytes()


@pytest.mark.parametrize("case, msg", [
    ("missing", "bake: error: data.audit=nope.json: no such audit file"),
    ("stray", "bake: error: data.audit: frame scenes/gone.jpg is not in "),
    ("onto", "bake: error: out="),
    ("malformed", "bake: error: "),
])
def test_a_bad_bake_is_one_line_and_writes_nothing(tiny, tmp_path, case, msg):
    audit = tmp_path / "a.json"
    if case == "stray":
        save_frame(audit, "scenes", "gone.jpg", FrameAudit(10, 10, (), ()))
    if case == "malformed":
        audit.write_text('{"version": 1, "frames": {"scenes/scene_000.jpg": {"width": 1}}}')
    a = {"missing": ["data.audit=nope.json"], "onto": []}.get(case, [f"data.audit={audit}"])
    out = f"out={tiny}" if case == "onto" else "out=baked"
    before = sorted(p.name for p in tmp_path.iterdir())
    r = _bake(tiny, tmp_path, *a, out)
    assert r.returncode == 2 and r.stderr.startswith(msg), r.stderr
    assert len(r.stderr.splitlines()) == 1 and r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no baked/, no temp folder
    if case == "malformed":
        assert f"{audit}: frame scenes/scene_000.jpg: missing key 'height'" in r.stderr


def test_changes_count_relabelled_removed_and_added_boxes(tiny):
    from dataclasses import replace

    from pickplace.data.bake import changes
    from pickplace.data.yolo import read_labels

    p = tiny / "images" / "scenes" / "scene_001.jpg"
    shipped = read_labels(tiny, "scenes", p, 1134, 756, None)
    names = ["CAP", "RES", "OTHER"]
    kept = [AuditBox(b.class_name(names), b.bbox, "label") for b in shipped]
    flip = 0 if kept[0].label != "CAP" else 1  # one box relabelled CAP, the last one dropped
    was = kept[flip].label
    kept[flip] = replace(kept[flip], label="CAP" if was != "CAP" else "RES", checked=True)
    boxes = (*kept[:-1], AuditBox("RES", (5.0, 5.0, 20.0, 10.0), "drawn", None, True))
    c = changes(tiny, {"scenes/scene_001.jpg": FrameAudit(1134, 756, boxes, ("RES",),
                                                          ((1.0, 1.0, 4.0, 4.0),))})
    assert c["frames_audited"] == c["frames_changed"] == 1 and c["rejected"] == 1
    assert c["added"] == {"RES": 1} and c["checked"] == 2
    assert c["relabelled"] == {f"{was}->{kept[flip].label}": 1}
    assert c["removed"] == {kept[-1].label: 1}
