"""python -m pickplace.train end to end on a tiny dataset: outputs, sweeps, resilience."""

import json

import numpy as np
import pytest
import torch

from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import compose_cfg, run_module

BASE = ["log_every=50", "data.crops=labels", "progress=false"]
FAST = ["optim.iters=150", "optim.passes=1", *BASE]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = SynthConfig(n_train=40, n_scenes=0, n_scene_objects=0, n_train_other=0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("train") / "ds")


def _train(tmp_path, tiny, *args, name="run", base=FAST):
    run = tmp_path / name
    r = run_module("pickplace.train", f"data.root={tiny}", f"hydra.run.dir={run}",
                   f"cache_dir={tmp_path}/cache", *base, *args)
    return r, run


def test_a_run_folder_holds_metrics_checkpoint_and_events(tmp_path, tiny):
    r, run = _train(tmp_path, tiny, "hidden=6", "folds=4")
    assert r.returncode == 0, r.stderr
    m = json.loads((run / "metrics.json").read_text())
    assert len(m["fold_accuracy"]) == 4
    assert m["cv_accuracy_mean"] == pytest.approx(np.mean(m["fold_accuracy"]))
    assert m["cv_accuracy_std"] == pytest.approx(np.std(m["fold_accuracy"]))
    assert m["train_seconds"] > 0 and m["config"]["hidden"] == 6 and m["n_crops"] == 40
    assert m["cv_accuracy_mean"] > 0.6 and m["stalled"] == [] and "stalled" not in r.stdout
    assert np.sum(m["confusion"]) == 40
    ck = torch.load(run / "model.pt", weights_only=False)
    assert ck["classes"] == ["CAP", "RES"] and ck["state_dict"]["theta1"].shape == (6, 401)
    assert ck["preprocess"] == {"method": "resize", "size": 20}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(run), size_guidance={"images": 0, "scalars": 0})
    ea.Reload()
    tags = ea.Tags()
    assert {"fold0/loss", "fold3/val_acc", "fold2/train_acc", "final/loss"} <= set(tags["scalars"])
    assert [e.step for e in ea.Scalars("fold0/loss")] == [0, 50, 100, 150]
    losses = [e.value for e in ea.Scalars("fold0/loss")]
    assert losses[-1] < losses[0]
    assert "confusion_matrix" in tags["images"]
    assert ea.Scalars("hparam/cv_accuracy_mean")[0].value == pytest.approx(m["cv_accuracy_mean"])


def test_rerun_of_a_finished_run_is_skipped(tmp_path, tiny):
    r, run = _train(tmp_path, tiny, "hidden=4")
    assert r.returncode == 0
    before = (run / "metrics.json").read_bytes()
    r2, _ = _train(tmp_path, tiny, "hidden=4")
    assert r2.returncode == 0 and "already finished" in r2.stdout
    assert (run / "metrics.json").read_bytes() == before


def test_sweep_batches_the_grid_and_writes_table1(tmp_path, tiny):
    sweep = tmp_path / "sweep"
    r = run_module("pickplace.train", "-m", "hidden=3,5", "preprocess=resize,center",
                   f"data.root={tiny}", f"hydra.sweep.dir={sweep}", f"cache_dir={tmp_path}/c",
                   *FAST)
    assert r.returncode == 0, r.stderr
    metrics = sorted(sweep.glob("*/metrics.json"))
    assert len(metrics) == 4
    ms = [json.loads(p.read_text()) for p in metrics]
    assert all(m["batch"]["configs"] == 4 for m in ms)
    rows = (sweep / "table1.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("data,model_no")
    assert "99.33" in (sweep / "table1.md").read_text()  # the paper's figures beside ours
    # A batched job equals the same configuration trained alone.
    one = next(m for m in ms if m["config"]["hidden"] == 5
               and m["config"]["preprocess"]["method"] == "center")
    r1, run = _train(tmp_path, tiny, "hidden=5", "preprocess=center", name="alone")
    alone = json.loads((run / "metrics.json").read_text())
    assert alone["fold_accuracy"] == one["fold_accuracy"]
    # A rerun of the same sweep folder skips every finished job.
    r2 = run_module("pickplace.train", "-m", "hidden=3,5", "preprocess=resize,center",
                    f"data.root={tiny}", f"hydra.sweep.dir={sweep}", f"cache_dir={tmp_path}/c",
                    *FAST)
    assert r2.returncode == 0 and r2.stdout.count("already finished") == 4


@pytest.mark.parametrize("args, culprit", [
    (["optim.lr=inf"], "NaN"),
    (["data.classes=[CAP]"], "two classes"),
    (["folds=1"], "folds=1"),
    (["optim=nope"], "optim"),
    (["optim=lbfgs", "optim.line_search=0"], "optim.line_search=0"),
])
def test_bad_training_inputs_fail_in_one_line(tmp_path, tiny, args, culprit):
    r, run = _train(tmp_path, tiny, *args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and culprit in r.stderr, r.stderr
    assert not (run / "model.pt").exists()


def test_a_fit_that_never_moved_says_stalled_in_its_summary_and_metrics(tmp_path, tiny):
    # A step size of 1e-9 leaves every fit at its initial weights: loss flat, accuracy at chance.
    r, run = _train(tmp_path, tiny, "optim.lr=1e-9", "optim.iters=250", "hidden=5", "folds=2")
    assert r.returncode == 0, r.stderr
    m = json.loads((run / "metrics.json").read_text())
    assert [s["fit"] for s in m["stalled"]] == ["fold0", "fold1", "final"]
    assert all(s["step"] == 0 and s["train_acc"] <= 0.6 for s in m["stalled"])
    line = r.stdout.strip().splitlines()[-1]
    assert line.startswith("train: ") and "; stalled: fold0 loss flat at " in line
    assert f"{m['stalled'][0]['loss']:.3g} from step 0" in line and "final loss flat" in line


def test_an_empty_dataset_is_a_clear_error(tmp_path):
    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=1, n_scene_objects=1)
    root = write(cfg, build(cfg), tmp_path / "empty")
    r, _ = _train(tmp_path, root)
    assert r.returncode == 2 and "no training crops" in r.stderr


@pytest.mark.parametrize("model, optim", [("mlp", "cg"), ("mlp", "lbfgs"), ("mlp", "adam"),
                                          ("cnn", "adam")])
def test_other_models_and_optimisers_train(tmp_path, tiny, model, optim):
    extra = {"cg": ["optim.iters=30"], "lbfgs": ["optim.iters=20"],
             "adam": ["optim.epochs=15"]}[optim]
    r, run = _train(tmp_path, tiny, f"model={model}", f"optim={optim}", "hidden=5", "folds=3",
                    *extra, base=BASE)
    assert r.returncode == 0, r.stderr
    m = json.loads((run / "metrics.json").read_text())
    assert m["cv_accuracy_mean"] > 0.6 and len(m["fold_accuracy"]) == 3


def test_every_config_group_composes():
    for over in (["data=partscounter"], ["data=yolo", "data.root=/x"], ["preprocess=center"],
                 ["model=cnn"], ["optim=cg"], ["optim=lbfgs"], ["optim=adam"],
                 ["hydra/launcher=joblib_local"], ["hydra/launcher=slurm"]):
        cfg = compose_cfg("train", over)
        assert cfg.folds == 5 and cfg.hidden == 25
    slurm = compose_cfg("train", ["hydra/launcher=slurm"]).hydra.launcher
    assert slurm._target_.endswith("SlurmLauncher") and slurm.timeout_min == 60
    pc = compose_cfg("train", ["data=partscounter"]).data
    assert pc.exclude and all(isinstance(n, str) and n.startswith("1_") for n in pc.exclude)
    joblib = compose_cfg("train", ["hydra/launcher=joblib_local"]).hydra.launcher
    assert joblib._target_.endswith("JoblibLauncher") and joblib.n_jobs == 2


def test_holdout_frames_are_kept_out_and_listed(tmp_path, tiny):
    r, run = _train(tmp_path, tiny, "hidden=4", "data.holdout=0.25", "folds=3")
    assert r.returncode == 0, r.stderr
    held = (run / "holdout.txt").read_text().split()
    m = json.loads((run / "metrics.json").read_text())
    assert len(held) == 10 and m["crop_stats"]["holdout_crops"] == 10 and m["n_crops"] == 30
    # The same seed holds out the same frames; predict and evaluate can be pointed at them.
    r2, run2 = _train(tmp_path, tiny, "hidden=5", "data.holdout=0.25", "folds=3", name="b")
    assert (run2 / "holdout.txt").read_text().split() == held
    r3 = run_module("pickplace.extract", f"source={tiny}", "split=train",
                    f"only={run / 'holdout.txt'}", f"out={tmp_path}/h.jsonl")
    assert r3.returncode == 0, r3.stderr
    lines = (tmp_path / "h.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["image"].split("/")[-1] for x in lines) == sorted(held)


def test_excluded_frames_are_left_out_of_training_and_holdout(tmp_path, tiny):
    r, run = _train(tmp_path, tiny, "hidden=4", "folds=3", "data.holdout=0.25",
                    "data.exclude=[train_0000,train_0001]")
    assert r.returncode == 0, r.stderr
    m = json.loads((run / "metrics.json").read_text())
    held = (run / "holdout.txt").read_text().split()
    assert m["crop_stats"]["excluded_images"] == 2 and "train_0000.jpg" not in held
    assert m["n_crops"] == 40 - 2 - len(held)


def test_both_crops_keep_an_images_two_crops_in_one_fold(tmp_path, tiny):
    from pickplace.training.data import load_train_data
    from pickplace.training.kfold import make_folds

    cfg = compose_cfg("train", [f"data.root={tiny}", "data.crops=both",
                                f"cache_dir={tmp_path}/cache", "folds=5"])
    data = load_train_data(cfg)
    img = data.crops.image
    assert len(data.y) > 40 and np.bincount(img).max() == 2  # two views of most objects
    for val in make_folds(cfg, data):
        train = np.setdiff1d(np.arange(len(img)), val)
        assert not set(img[val]) & set(img[train])  # no object seen in training and validation


def test_a_frame_rule_that_matches_no_frame_is_one_line(tmp_path, tiny):
    r, run = _train(tmp_path, tiny, "data.exhaustive={zz_:[CAP]}")
    assert r.returncode == 2 and r.stderr.strip() == (
        "train: error: data.exhaustive: pattern 'zz_' matches none of the 40 frames "
        "(e.g. train_0000.jpg)"), r.stderr
    assert not (run / "metrics.json").exists()


def test_negatives_train_a_reject_and_its_thresholds_are_saved(tmp_path_factory, tmp_path):
    """OTHER photos are crops that are 0 for both classes; the CV outputs choose thresholds."""
    cfg = SynthConfig(n_train=40, n_train_other=20, n_scenes=0, n_scene_objects=0)
    root = write(cfg, build(cfg), tmp_path_factory.mktemp("neg") / "ds")
    r, run = _train(tmp_path, root, "hidden=8", "folds=3", "optim.iters=600")
    assert r.returncode == 0, r.stderr
    m = json.loads((run / "metrics.json").read_text())
    assert m["n_crops"] == 60 and m["reject"]["negatives"] == 20
    assert np.sum(m["confusion"]) == 40  # the confusion counts the crops of the classes
    rej = m["reject"]
    assert rej["precision_target"] == 0.95 and set(rej["thresholds"]) == {"CAP", "RES"}
    for c in ("CAP", "RES"):
        cv = rej["cv"][c]
        assert cv["threshold"] == rej["thresholds"][c] and 0 < cv["threshold"] <= 1
        assert cv["positives"] == 20 and cv["reached"] and cv["precision"] >= 0.95
    ck = torch.load(run / "model.pt", weights_only=False)
    assert ck["thresholds"] == rej["thresholds"]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(run), size_guidance={"tensors": 0})
    ea.Reload()
    assert {"pr/CAP", "pr/RES"} <= set(ea.Tags()["tensors"])


@pytest.mark.parametrize("case", ["missing root", "folds above the images"])
def test_a_data_error_leaves_no_run_folder(tmp_path, case):
    """What only the data can tell is found after Hydra made the run folder: the folder goes
    again, with the empty folders made above it, so failed starts do not pile up in runs/.
    (partscounter's folds=20, the third case of issue 20, is a row of the README's bad-input
    table, whose test checks the same: tests/test_bad_input.py.)"""
    if case == "missing root":
        args, line = ["data=yolo", f"data.root={tmp_path}/missing"], "data=yolo: no dataset at"
    else:
        cfg = SynthConfig(n_train=4, n_scenes=0, n_scene_objects=0, n_train_other=0)
        root = write(cfg, build(cfg), tmp_path / "four")
        args, line = [f"data.root={root}", "folds=5"], "folds=5: only 4 "
    (tmp_path / "runs").mkdir()
    r = run_module("pickplace.train", *args, f"hydra.run.dir={tmp_path}/runs/new/run",
                   f"cache_dir={tmp_path}/cache", "progress=false", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith(f"train: error: {line}"), r.stderr
    assert list((tmp_path / "runs").iterdir()) == []  # not run/, nor the new/ made above it


def test_a_data_error_in_a_used_run_folder_keeps_what_was_there(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    r = run_module("pickplace.train", "data=yolo", f"data.root={tmp_path}/missing",
                   f"hydra.run.dir={run}", "progress=false", cwd=tmp_path)
    assert r.returncode == 2
    assert (run / "notes.txt").read_text() == "mine"
