"""python -m pickplace.evaluate end to end on a tiny synthetic dataset, and its one-line errors."""

import copy
import json
import shutil

import pytest

from pickplace.data.synth import SynthConfig, build, write
from pickplace.detections import detection, write_jsonl
from tests.conftest import compose_cfg, run_module

KEYS = {
    "fe_accuracy",
    "whole_system_accuracy",
    "classifier_accuracy",
    "objects",
    "found",
    "detections",
    "false_detections",
    "per_class",
    "center_error_cm_median",
    "scenes",
}
SCENE_KEYS = {
    "scene",
    "image",
    "capacitors",
    "non_capacitors",
    "fe_accuracy",
    "tp",
    "tn",
    "overall_accuracy",
    "detections",
    "false_detections",
    "center_error_cm_median",
}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    # No touching parts, so every true centre lies inside its own body box only.
    cfg = SynthConfig(n_train=0, n_scenes=2, n_scene_objects=10, touch_share=0.0)
    root = write(cfg, build(cfg), tmp_path_factory.mktemp("ev") / "ds")
    return root, json.loads((root / "meta" / "scenes.json").read_text())


def parts(meta, k=None):
    """The scored objects (CAP, RES) of every image, or of image k: distractors are OTHER."""
    ims = meta["images"] if k is None else meta["images"][k : k + 1]
    return [o for im in ims for o in im["objects"] if o["label"] != "OTHER"]


def perfect_records(meta):
    """The detections a flawless system would report, straight from the generator's truth: each
    distractor (if the generator adds any) found and rejected as OTHER."""
    return [
        {
            "image": f"images/scenes/{im['file']}",
            "width": im["width"],
            "height": im["height"],
            "detections": [
                detection(o["bbox"], o["center_px"], o["center_cm"], o["label"], 1.0)
                for o in im["objects"]
            ],
        }
        for im in meta["images"]
    ]


def evaluate(tmp_path, records, *args):
    pred = write_jsonl(tmp_path / "pred.jsonl", records)
    return run_module("pickplace.evaluate", f"predictions={pred}", *args)


def test_perfect_detections_score_one_and_write_every_file(dataset, tmp_path):
    root, meta = dataset
    r = evaluate(tmp_path, perfect_records(meta), f"source={root}")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "pred_eval"  # default: beside the predictions
    files = sorted(p.name for p in out.iterdir())
    assert files == ["metrics.json", "pr.png", "table2.md", "table2.png"]
    m = json.loads((out / "metrics.json").read_text())
    assert KEYS <= set(m) and all(SCENE_KEYS <= set(s) for s in m["scenes"])
    n_other = sum(len(im["objects"]) for im in meta["images"]) - 10
    # A distractor is no scored object: its detection is the extractor's false one, left as OTHER.
    assert (m["objects"], m["found"], m["detections"]) == (10, 10, 10 + n_other)
    assert m["false_detections"] == n_other
    assert m["sorting"] == {
        "detections": 10 + n_other, "picks": 10, "sorted_right": 10, "sorted_wrong": 0,
        "unchecked": 0, "left": n_other, "left_parts": 0, "left_junk": n_other,
        "unclassified": 0, "objects": 10, "objects_left": 0,
    }
    for c in ("CAP", "RES"):  # scores 1.0 and no probs: one point, every threshold calls it
        pr = m["pr"][c]
        assert pr["curve"]["thresholds"] == [1.0] and pr["curve"]["precision"] == [1.0]
        assert [(t["threshold"], t["precision"], t["recall"]) for t in pr["table"]] == [
            (0.5, 1.0, 1.0), (0.9, 1.0, 1.0), (0.99, 1.0, 1.0)]
    assert m["fe_accuracy"] == m["whole_system_accuracy"] == m["classifier_accuracy"] == 1.0
    # detection() keeps 4 decimals of a cm, the meta 5.
    assert m["center_error_cm_median"] == pytest.approx(0, abs=1e-4) and m["partial"] == "none"
    for c in ("CAP", "RES"):
        assert set(m["per_class"][c]) >= {"precision", "recall", "objects", "detections"}
        assert m["per_class"][c]["precision"] == m["per_class"][c]["recall"] == 1.0
    md = (out / "table2.md").read_text()
    assert "| **total** |" in md and "82.7 %" in md and "scene_001.jpg" in md
    assert (out / "table2.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "pr.png").read_bytes()[:4] == b"\x89PNG"
    assert "FE accuracy 100.0 %" in r.stdout
    assert (
        f"sorting: 10 picks, 10 sorted right, 0 wrong bin, 0 unchecked; {n_other} left on the "
        f"table (0 parts, {n_other} junk); 0 of 10 objects not sorted right" in r.stdout
    )


def test_one_flipped_label_costs_one_object(dataset, tmp_path):
    root, meta = dataset
    records = perfect_records(meta)
    flipped = copy.deepcopy(records)
    d = next(d for d in flipped[0]["detections"] if d["label"] != "OTHER")
    was = d["label"]
    d["label"] = "RES" if was == "CAP" else "CAP"
    labels = [o["label"] for o in parts(meta)]
    n_was, n_now = labels.count(was), labels.count(d["label"])
    out = f"out={tmp_path / 'o'}"
    r = evaluate(tmp_path, flipped, f"source={root}", "split=scenes", out, "pr_thresholds=[0.3]")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["fe_accuracy"] == 1.0
    assert m["whole_system_accuracy"] == m["classifier_accuracy"] == pytest.approx(0.9)
    assert m["tp"] + m["tn"] == 9 and m["tp"] == labels.count("CAP") - (was == "CAP")
    pw, pn = m["per_class"][was], m["per_class"][d["label"]]
    assert pw["recall"] == pytest.approx((n_was - 1) / n_was) and pw["precision"] == 1.0
    assert pn["precision"] == pytest.approx(n_now / (n_now + 1)) and pn["recall"] == 1.0
    s0 = m["scenes"][0]
    assert s0["overall_accuracy"] == pytest.approx((s0["found"] - 1) / s0["found"])
    assert (m["sorting"]["sorted_wrong"], m["sorting"]["objects_left"]) == (1, 1)
    assert [t["threshold"] for t in m["pr"][was]["table"]] == [0.3]


def test_missing_and_unknown_images_are_reported(dataset, tmp_path):
    root, meta = dataset
    records = perfect_records(meta)[:1] + [
        {"image": "nowhere.jpg", "width": 10, "height": 10, "detections": []}
    ]
    r = evaluate(tmp_path, records, f"source={root}")
    assert r.returncode == 0, r.stderr
    assert "nowhere.jpg" in r.stderr and "scene_001.jpg" in r.stderr
    m = json.loads((tmp_path / "pred_eval" / "metrics.json").read_text())
    n0 = len(parts(meta, 0))
    assert m["fe_accuracy"] == pytest.approx(n0 / 10) and m["missing_images"] == ["scene_001.jpg"]


def _one_line_error(r, *names):
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("evaluate: error:"), r.stderr
    assert all(n in lines[0] for n in names), lines[0]


def test_bad_inputs_end_in_one_line_naming_the_file(dataset, tmp_path):
    root, meta = dataset
    _one_line_error(
        run_module("pickplace.evaluate", f"predictions={tmp_path}/none.jsonl", f"source={root}"),
        "none.jsonl",
    )
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(perfect_records(meta)[0]) + "\n{not json\n")
    _one_line_error(
        run_module("pickplace.evaluate", f"predictions={bad}", f"source={root}"), "bad.jsonl:2"
    )
    _one_line_error(evaluate(tmp_path, perfect_records(meta), f"source={tmp_path}/nods"), "nods")
    broken = tmp_path / "broken"
    shutil.copytree(root, broken)
    (broken / "labels" / "scenes" / "scene_001.txt").write_text("0 0.5 0.5\n")
    _one_line_error(
        evaluate(tmp_path, perfect_records(meta), f"source={broken}"), "scene_001.txt:1"
    )


def test_config_composes_with_the_partscounter_mapping():
    cfg = compose_cfg("evaluate", ["predictions=p.jsonl", "source=ds"])
    assert list(cfg.classes) == ["CAP", "RES"] and cfg.partial == "auto"
    assert {k: list(v) for k, v in cfg.labelled_classes.items()} == {"3_": ["CAP"], "1_": ["RES"]}
    assert list(cfg.pr_thresholds) == [0.5, 0.9, 0.99]
    assert cfg.out is None and cfg.hydra.run.dir == "."
