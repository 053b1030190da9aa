"""python -m pickplace.extract: the JSONL contract, stage pictures, bad files skipped."""

import json

import cv2
import numpy as np
import pytest

from pickplace.data.synth import SynthConfig, build, write
from pickplace.detections import read_jsonl
from pickplace.evaluation.match import match_frame
from pickplace.paper import PX_PER_CM_96DPI
from tests.conftest import compose_cfg, run_module


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=2, n_scene_objects=12,
                      touch_share=0.0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("ex") / "ds")


@pytest.mark.parametrize("extractor", ["paper", "robust"])
def test_yolo_root_gives_contract_lines_that_find_the_parts(scenes, tmp_path, extractor):
    out = tmp_path / "d.jsonl"
    r = run_module("pickplace.extract", f"source={scenes}", f"extractor={extractor}", f"out={out}",
                   "save_images=true")
    assert r.returncode == 0, r.stderr
    recs = read_jsonl(out)
    meta = json.loads((scenes / "meta" / "scenes.json").read_text())
    assert [rec["image"].split("/")[-1] for rec in recs] == [m["file"] for m in meta["images"]]
    found = objects = 0
    axis_err = []
    s = meta["px_per_cm"]
    for rec, m in zip(recs, meta["images"], strict=True):
        assert (rec["width"], rec["height"]) == (m["width"], m["height"])
        for d in rec["detections"]:
            assert d["label"] is None and d["score"] is None
            x, y, w, h = d["bbox"]
            assert d["center_px"] == [x + w / 2, y + h / 2]  # eq. 10-11
            assert np.allclose(d["center_cm"], np.array(d["center_px"]) / s, atol=1e-4)  # eq. 12
        fm = match_frame(np.array([o["bbox"] for o in m["objects"]]),
                         np.array([d["center_px"] for d in rec["detections"]]).reshape(-1, 2))
        found += fm.found
        objects += len(m["objects"])
        for d, i in zip(rec["detections"], fm.owner, strict=True):
            assert 0 <= d["angle_deg"] < 180
            if i >= 0 and m["objects"][i]["kind"] in ("resistor", "electrolytic_lying"):
                # an elongated body's long axis, in the generator's own convention
                axis_err.append(abs((d["angle_deg"] - m["objects"][i]["angle_deg"] + 90) % 180
                                    - 90))
    assert found / objects >= (0.9 if extractor == "robust" else 0.7)
    assert len(axis_err) >= 6 and np.median(axis_err) <= 2 and max(axis_err) <= 15, axis_err
    assert len(list((tmp_path / "d_images").glob("*.jpg"))) == 2


def test_debug_saves_the_paper_stage_pictures(scenes, tmp_path):
    out = tmp_path / "d.jsonl"
    r = run_module("pickplace.extract", f"source={scenes}/images/scenes/scene_001.jpg",
                   f"out={out}", "debug=true")
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (tmp_path / "d_debug").iterdir())
    assert names == ["01_gray.png", "02_binary.png", "03_edges.png", "04_dilated.png",
                     "05_filled.png", "06_boxes.png"]
    binary = cv2.imread(str(tmp_path / "d_debug" / "02_binary.png"), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(binary)) <= {0, 255}


def test_a_bad_file_in_a_folder_is_reported_and_skipped(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    img = np.full((60, 80, 3), 245, np.uint8)
    cv2.rectangle(img, (20, 20), (45, 35), (30, 30, 30), -1)
    cv2.imwrite(str(d / "a.png"), img)
    cv2.imwrite(str(d / "gray.png"), img[..., 0])
    cv2.imwrite(str(d / "deep.png"), img.astype(np.uint16) * 257)
    cv2.imwrite(str(d / "rgba.png"), np.dstack([img, np.full((60, 80), 255, np.uint8)]))
    cv2.imwrite(str(d / "tiny.png"), img[:5, :5])
    (d / "empty.jpg").write_bytes(b"")
    (d / "junk.jpg").write_bytes(b"not a jpeg at all")
    out = tmp_path / "d.jsonl"
    r = run_module("pickplace.extract", f"source={d}", f"out={out}")
    assert r.returncode == 0, r.stderr
    assert "skipped" in r.stderr and "empty.jpg" in r.stderr and "junk.jpg" in r.stderr
    recs = {rec["image"].split("/")[-1]: rec for rec in read_jsonl(out)}
    assert sorted(recs) == ["a.png", "deep.png", "gray.png", "rgba.png", "tiny.png"]
    for name in ("a.png", "deep.png", "gray.png", "rgba.png"):  # the same part, however stored
        (det,) = recs[name]["detections"]
        x, y, w, h = det["bbox"]
        assert abs(x + w / 2 - 33) <= 1.5 and abs(y + h / 2 - 28) <= 1.5
    assert recs["tiny.png"]["detections"] == []


@pytest.mark.parametrize("args, culprit", [
    (["source=/no/such/file.jpg"], "source="),
    (["source=.", "extractor=nope"], "extractor"),
    (["source=.", "workspace.px_per_cm=0"], "px_per_cm"),
    ([], "source="),
])
def test_bad_options_are_one_line(tmp_path, args, culprit):
    r = run_module("pickplace.extract", f"out={tmp_path}/x.jsonl", *args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and culprit in r.stderr, r.stderr
    assert not (tmp_path / "x.jsonl").exists()


def test_config_composes_with_each_extractor():
    """Either extractor keeps the default workspace (its scale: 96 DPI, the paper's)."""
    for name in ("paper", "robust"):
        cfg = compose_cfg("extract", [f"extractor={name}", "source=x"])
        assert cfg.extractor.name == name and cfg.workspace.px_per_cm == PX_PER_CM_96DPI


@pytest.fixture
def folder(tmp_path):
    """32 small images, one part each; the 3rd (index 2) is not an image."""
    d = tmp_path / "in"
    d.mkdir()
    img = np.full((60, 80, 3), 245, np.uint8)
    cv2.rectangle(img, (20, 20), (45, 35), (30, 30, 30), -1)
    for i in range(32):
        cv2.imwrite(str(d / f"{i:02d}.png"), img)
    (d / "02.png").write_bytes(b"not a png")
    return d


def test_a_debug_image_past_the_source_is_one_line_before_any_write(folder, tmp_path):
    out = tmp_path / "o" / "d.jsonl"
    r = run_module("pickplace.extract", f"source={folder}", "debug=true", "debug_image=100",
                   f"out={out}")
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "extract: error: debug_image=100: the source has 32 images (0..31)"]
    assert not (tmp_path / "o").exists() and r.stdout == ""  # nothing read, nothing written


def test_debug_image_counts_the_source_s_files_and_says_an_unreadable_one(folder, tmp_path):
    out = tmp_path / "d.jsonl"
    r = run_module("pickplace.extract", f"source={folder}", "debug=true", "debug_image=3",
                   f"out={out}")
    assert r.returncode == 0, r.stderr
    assert f"stage pictures of {folder / '03.png'} in" in r.stdout  # the 4th file, not the 4th read
    r = run_module("pickplace.extract", f"source={folder}", "debug=true", "debug_image=2",
                   f"out={out}")
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines()[-1] == (f"extract: note: debug_image=2: {folder / '02.png'} "
                                         "could not be read: no stage pictures")


def test_options_without_effect_are_said(folder, tmp_path):
    r = run_module("pickplace.extract", f"source={folder}/00.png", "debug_image=5", "split=val",
                   f"out={tmp_path}/d.jsonl")
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == [
        "extract: note: debug_image=5 has no effect without debug=true (no stage pictures are "
        "saved)",
        f"extract: note: split=val has no effect: source={folder}/00.png is no YOLO dataset "
        "root (no data.yaml)"]
