"""The "label a new dataset" recipe of docs/own-data.md, for real: photos with no label files
and a data.yaml of new class names, boxed through the studio's API into its audit file, then
`python -m pickplace.train ... data.audit=` trains on exactly those boxes."""

from __future__ import annotations

import json
import shutil

from fastapi.testclient import TestClient

from pickplace.data.synth import SynthConfig, build, write
from pickplace.studio.app import make_app
from pickplace.studio.dataset import ReviewRule, StudioData
from tests.conftest import run_module

NEW = {"CAP": "LED", "RES": "SCREW"}  # the synthetic parts, under a user's own class names


def test_photos_boxed_in_the_studio_train_a_model(tmp_path):
    cfg = SynthConfig(n_train=10, n_train_other=0, n_scenes=4, n_scene_objects=6,
                      touch_share=0.0, distractors_per_scene=0)
    src = write(cfg, build(cfg), tmp_path / "synth")
    mine = tmp_path / "mine"
    (mine / "images" / "train").mkdir(parents=True)
    meta = json.loads((src / "meta" / "scenes.json").read_text())["images"]
    for im in meta:  # photos only: no label files
        shutil.copy(src / "images" / "scenes" / im["file"], mine / "images" / "train")
    (mine / "data.yaml").write_text("names: [LED, SCREW]\ntrain: images/train\n")
    audit = tmp_path / "mine.audit.json"
    c = TestClient(make_app(StudioData(mine, audit, "all", None, ReviewRule(0.5, 0.2, 0.3))))
    n = 0
    for im in meta:  # a person boxes every part, as the editor's PUT does
        boxes = [{"label": NEW[o["label"]], "bbox": o["bbox"], "from": "drawn"}
                 for o in im["objects"] if o["label"] in NEW]
        n += len(boxes)
        r = c.put(f"/api/frames/train/{im['file']}",
                  json={"boxes": boxes, "exhaustive": ["LED", "SCREW"], "who": "me"})
        assert r.status_code == 200, r.text
    listed = c.get("/api/frames").json()
    assert listed["reviewed"] == len(meta) and sum(listed["boxes"].values()) == n
    run = tmp_path / "run"
    r = run_module("pickplace.train", "data=yolo", f"data.root={mine}", "data.name=mine",
                   "data.classes=[LED,SCREW]", f"data.audit={audit}", "model=cnn", "optim=adam",
                   "optim.epochs=2", "folds=2", "final_model=false", "progress=false",
                   f"cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={run}")
    assert r.returncode == 0, r.stderr[-2000:]
    m = json.loads((run / "metrics.json").read_text())
    assert m["classes"] == ["LED", "SCREW"]
    assert m["crop_stats"]["objects"] == n  # every box drawn in the studio, none else
    assert sum(map(sum, m["confusion"])) == n  # data.crops=labels: one crop per box
