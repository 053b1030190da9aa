"""The summary `make demo` prints and writes: each stage's headline figure beside the paper's,
read from the files the stages wrote (the demo entry point only runs them)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from pickplace.data.yolo import meta_path
from pickplace.evaluation.lines import per_class_line
from pickplace.evaluation.render import pct
from pickplace.paper import TABLE1_CHOICE_ACCURACY, TEXT


def flow_summary(at: Mapping[str, Path], t: Mapping[str, float], total_s: float) -> list[str]:
    """The summary's lines. `at`: the demo's paths (data, run, export, pred, eval, labels_eval,
    scene, sort); `t`: each stage's seconds; `total_s`: the whole demo's."""
    data, run, sort = at["data"], at["run"], at["sort"]
    scenes, train = (json.loads(meta_path(data, s).read_text())["images"]
                     for s in ("scenes", "train"))
    n_other = sum(o["label"] == "OTHER" for r in train for o in r["objects"])
    n_dis = sum(o["label"] == "OTHER" for r in scenes for o in r["objects"])
    m, e, lab, arm = (json.loads(p.read_text()) for p in (
        run / "metrics.json", at["eval"] / "metrics.json", at["labels_eval"] / "metrics.json",
        sort / "summary.json"))
    lines = ["== summary"]
    say = lines.append
    say(f"  dataset      {data}: {len(train) - n_other} training photos + {n_other} of "
        f"neither class (OTHER), {len(scenes)} scenes, {e['objects']} objects + {n_dis} "
        f"OTHER distractors ({t['data']:.1f} s)")
    say(f"  classifier   MLP 400-25-2, 5-fold CV {pct(m['cv_accuracy_mean'])} "
        f"(± {pct(m['cv_accuracy_std'])}; paper {TABLE1_CHOICE_ACCURACY:.2f} %) -> {run}/ "
        f"({t['train']:.1f} s)")
    rej = m["reject"]
    thr = ", ".join(f"{c} {v:.3f}" for c, v in rej["thresholds"].items())
    say(f"  reject       OTHER below {thr}: the lowest thresholds reaching "
        f"{pct(rej['precision_target'])} precision on the CV outputs")
    say(f"  export       {at['export']}/model.onnx + pickplace.json ({t['export']:.1f} s)")
    say(f"  scenes       FE accuracy {pct(e['fe_accuracy'])} (paper {pct(TEXT['fe_accuracy'])}), "
        f"classifier {pct(e['classifier_accuracy'])}, whole system "
        f"{pct(e['whole_system_accuracy'])} (paper {pct(TEXT['whole_system_accuracy'])}), "
        f"centre error {e['center_error_cm_median']:.3f} cm")
    so = e["sorting"]
    say(f"  sorting      {per_class_line(e['per_class'])}; {so['sorted_right']} sorted right, "
        f"{so['sorted_wrong']} wrong bin, {so['left']} left on the table ({so['left_junk']} not "
        "a part of a class)")
    say(f"  label boxes  classifier {pct(lab['classifier_accuracy'])} on the scenes' "
        f"{lab['objects']} label boxes (paper {100 * TEXT['classifier_accuracy']:.2f} %) "
        f"({t['labels']:.1f} s)")
    left = arm.get("sim_others_left_share")
    say(f"  arm (sim)    {at['scene'].name} sorted through the serial protocol: "
        f"{pct(arm['sim_right_share'])} in the right bin, {pct(left or 0)} of its distractors "
        f"left on the table; journal and byte log in {sort}/ ({t['sort']:.1f} s)")
    pred = at["pred"]
    say(f"  outputs      {pred}, {pred.parent}/scenes_images/, {at['eval']}/table2.md, table2.png")
    say(f"  total        {total_s:.1f} s")
    return lines
