"""`make demo`'s summary (evaluation/flow.py) from the files its stages write, here small ones in
those files' formats: each line says what its file holds, beside the paper's figure."""

import json
from pathlib import Path

from pickplace.evaluation.flow import flow_summary
from pickplace.paper import TABLE1_CHOICE_ACCURACY, TEXT


def _write(path: Path, obj: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def test_each_line_reads_its_stage_s_file(tmp_path):
    at = {k: tmp_path / k for k in ("data", "run", "export", "eval", "labels_eval", "sort")}
    at["pred"] = tmp_path / "demo" / "scenes.jsonl"
    at["scene"] = at["data"] / "images" / "scenes" / "scene_000.jpg"
    one = lambda label: {"objects": [{"label": label}]}  # noqa: E731
    _write(at["data"] / "meta" / "train.json",
           {"images": [one("CAP"), one("RES"), one("RES"), one("OTHER")]})
    _write(at["data"] / "meta" / "scenes.json",
           {"images": [{"objects": [{"label": "CAP"}, {"label": "OTHER"}, {"label": "OTHER"}]}]})
    _write(at["run"] / "metrics.json", {"cv_accuracy_mean": 0.989, "cv_accuracy_std": 0.008,
                                        "reject": {"thresholds": {"CAP": 0.261, "RES": 0.629},
                                                   "precision_target": 0.95}})
    _write(at["eval"] / "metrics.json", {
        "objects": 1, "fe_accuracy": 0.96, "classifier_accuracy": 0.921,
        "whole_system_accuracy": 0.884, "center_error_cm_median": 0.0341,
        "sorting": {"sorted_right": 396, "sorted_wrong": 29, "left": 108, "left_junk": 81},
        "per_class": {"CAP": {"precision": 0.961, "recall": 0.881},
                      "RES": {"precision": 0.911, "recall": 0.886}}})
    _write(at["labels_eval"] / "metrics.json", {"classifier_accuracy": 0.95, "objects": 448})
    _write(at["sort"] / "summary.json", {"sim_right_share": 1.0, "sim_others_left_share": None})
    t = {"data": 6.6, "train": 104.6, "export": 5.5, "labels": 1.4, "sort": 2.2}
    lines = flow_summary(at, t, 127.9)
    got = {ln.split()[0]: ln for ln in lines[1:]}
    assert lines[0] == "== summary" and len(lines) == 11
    assert ("3 training photos + 1 of neither class (OTHER), 1 scenes, 1 objects + 2 OTHER "
            "distractors (6.6 s)") in got["dataset"]
    assert (f"5-fold CV 98.9 % (± 0.8 %; paper {TABLE1_CHOICE_ACCURACY:.2f} %) -> "
            f"{at['run']}/ (104.6 s)") in got["classifier"]
    assert "OTHER below CAP 0.261, RES 0.629" in got["reject"] and "95.0 %" in got["reject"]
    assert (f"FE accuracy 96.0 % (paper {100 * TEXT['fe_accuracy']:.1f} %), classifier 92.1 %, "
            f"whole system 88.4 % (paper {100 * TEXT['whole_system_accuracy']:.1f} %), "
            "centre error 0.034 cm") in got["scenes"]
    assert got["sorting"].endswith("CAP P 96.1 % R 88.1 %, RES P 91.1 % R 88.6 %; 396 sorted "
                                   "right, 29 wrong bin, 108 left on the table (81 not a part "
                                   "of a class)")
    assert "classifier 95.0 % on the scenes' 448 label boxes" in lines[7]
    # no distractor on the arm's scene: its share is null, shown as none left
    assert "100.0 % in the right bin, 0.0 % of its distractors" in got["arm"]
    assert got["total"].endswith("127.9 s")
