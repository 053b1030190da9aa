"""`make demo`: the main job on the built-in default, end to end, with a short summary at the end.

synthetic workspace -> train the paper's MLP (5-fold CV + final model) -> export to
checkpoints/demo -> predict on the synthetic scenes -> evaluate (the paper's Table 2) -> classify
and evaluate the scenes' label boxes (the classifier alone) -> sort
one scene with the simulated arm over a pty, through the same serial code as a real port.
Each stage runs through its real command line, exactly as a user would type it, so the demo is
also a smoke test of the commands the README documents.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from pickplace.atomic import write_file
from pickplace.data.yolo import meta_path
from pickplace.paper import TABLE1_CHOICE_ACCURACY, TEXT

DATA = Path("data/synthetic")
RUN = Path("experiments/runs/demo")
EXPORT = Path("checkpoints/demo")
PRED = Path("experiments/demo/scenes.jsonl")
EVAL = Path("experiments/demo/scenes_eval")
LABELS = Path("experiments/demo/labels.jsonl")  # label boxes classified: the classifier alone
LABELS_EVAL = Path("experiments/demo/labels_eval")
SCENE = DATA / "images" / "scenes" / "scene_000.jpg"
SORT = Path("experiments/demo/arm")
SUMMARY = Path("experiments/results/demo.md")  # the summary as the docs and the README show it


def stage(title: str, *args: str) -> float:
    """Run `python -m args...`, echoing its output; stop the demo if it fails."""
    print(f"\n== {title}: python -m {' '.join(args)}", flush=True)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", *args])
    if r.returncode != 0:
        raise SystemExit(f"demo: stage '{title}' failed (exit {r.returncode})")
    return time.perf_counter() - t0


def main() -> None:
    t0 = time.perf_counter()
    t = {
        "data": stage("synthetic workspace", "pickplace.data.synth", f"out={DATA}"),
        "preview": stage("preview pictures", "pickplace.data.preview", f"root={DATA}",
                         f"out={DATA}/preview"),
        "train": stage("train (5-fold CV + final model)", "pickplace.train", "model=mlp",
                       "hidden=25", f"hydra.run.dir={RUN}", "progress=false"),
        "export": stage("export", "pickplace.export", f"run={RUN}", f"out={EXPORT}"),
        "predict": stage("predict the scenes", "pickplace.predict", f"weights={EXPORT}",
                         f"source={DATA}", "split=scenes", f"out={PRED}", "save_images=true"),
        "evaluate": stage("evaluate (Table 2)", "pickplace.evaluate", f"predictions={PRED}",
                          f"source={DATA}", "split=scenes", f"out={EVAL}"),
        "labels": stage("classify the label boxes", "pickplace.predict", f"weights={EXPORT}",
                        f"source={DATA}", "split=scenes", "detector=labels", f"out={LABELS}"),
        "labels_eval": stage("evaluate the label boxes", "pickplace.evaluate",
                             f"predictions={LABELS}", f"source={DATA}", "split=scenes",
                             f"out={LABELS_EVAL}"),
        "sort": stage("sort a scene with the simulated arm", "pickplace.deploy",
                      f"weights={EXPORT}", f"source={SCENE}", "arm=sim", f"out={SORT}"),
    }
    scenes, train = (json.loads(meta_path(DATA, s).read_text())["images"]
                     for s in ("scenes", "train"))
    n_other = sum(o["label"] == "OTHER" for r in train for o in r["objects"])
    n_dis = sum(o["label"] == "OTHER" for r in scenes for o in r["objects"])
    m, e, lab, arm = (json.loads(p.read_text()) for p in (
        RUN / "metrics.json", EVAL / "metrics.json", LABELS_EVAL / "metrics.json",
        SORT / "summary.json"))
    pct = lambda v: f"{100 * v:.1f} %"  # noqa: E731
    lines = ["== summary"]
    say = lines.append
    say(f"  dataset      {DATA}: {len(train) - n_other} training photos + {n_other} of "
          f"neither class (OTHER), {len(scenes)} scenes, {e['objects']} objects + {n_dis} "
          f"OTHER distractors ({t['data']:.1f} s)")
    say(f"  classifier   MLP 400-25-2, 5-fold CV {pct(m['cv_accuracy_mean'])} "
          f"(± {pct(m['cv_accuracy_std'])}; paper {TABLE1_CHOICE_ACCURACY:.2f} %) -> {RUN}/ "
          f"({t['train']:.1f} s)")
    rej = m["reject"]
    thr = ", ".join(f"{c} {v:.3f}" for c, v in rej["thresholds"].items())
    say(f"  reject       OTHER below {thr}: the lowest thresholds reaching "
          f"{pct(rej['precision_target'])} precision on the CV outputs")
    say(f"  export       {EXPORT}/model.onnx + pickplace.json ({t['export']:.1f} s)")
    say(f"  scenes       FE accuracy {pct(e['fe_accuracy'])} (paper {pct(TEXT['fe_accuracy'])}), "
          f"classifier {pct(e['classifier_accuracy'])}, whole system "
          f"{pct(e['whole_system_accuracy'])} (paper {pct(TEXT['whole_system_accuracy'])}), "
          f"centre error {e['center_error_cm_median']:.3f} cm")
    so = e["sorting"]
    per = ", ".join(f"{c} P {pct(v['precision'])} R {pct(v['recall'])}"
                    for c, v in e["per_class"].items())
    say(f"  sorting      {per}; {so['sorted_right']} sorted right, {so['sorted_wrong']} "
          f"wrong bin, {so['left']} left on the table ({so['left_junk']} not a part of a class)")
    say(f"  label boxes  classifier {pct(lab['classifier_accuracy'])} on the scenes' "
          f"{lab['objects']} label boxes (paper {100 * TEXT['classifier_accuracy']:.2f} %) "
          f"({t['labels']:.1f} s)")
    left = arm.get("sim_others_left_share")
    say(f"  arm (sim)    {SCENE.name} sorted through the serial protocol: "
          f"{pct(arm['sim_right_share'])} in the right bin, {pct(left or 0)} of its distractors "
          f"left on the table; journal and byte log in {SORT}/ ({t['sort']:.1f} s)")
    say(f"  outputs      {PRED}, {PRED.parent}/scenes_images/, {EVAL}/table2.md, table2.png")
    say(f"  total        {time.perf_counter() - t0:.1f} s")
    print("\n" + "\n".join(lines))
    # the README's copy of it is checked against this file (tests/test_readme.py)
    write_file(SUMMARY, (f"*`make demo`'s summary ({os.cpu_count()} cores):*\n\n```text\n"
                         + "\n".join(lines) + "\n```\n").encode())


if __name__ == "__main__":
    main()
