"""task=detect: augmentation keeps boxes and angles on their pixels, frames are held out by
capture run, and heatnet learns a small tray set, exports with ONNX parity and runs in predict and
deploy without torch."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from pickplace.data.synth import build, write
from pickplace.data.synth.settings import config_from
from pickplace.training.detect import infer, score, train_detector
from pickplace.training.detect_data import _flip_turn, load_frames, sample
from pickplace.vision.geometry import long_axis_deg
from tests.conftest import PARTSCOUNTER, compose_cfg, run_module, run_without_torch

SMALL = ["look=tray", "look.image_px=[320,240]", "look.scale_px_per_cm=[30,34]",
         "look.tray_cm=[14,16]", "n_train=6", "n_scenes=2", "n_scene_objects=12",
         "look.train_objects=[5,7]", "look.hand_share=0", "look.tilt_deg=0"]
TINY = ["task=detect", "data=tray", "optim.steps=220", "optim.batch=6", "optim.warmup=20",
        "optim.lr=0.01", "task.crop=96", "model.channels=[12,24,32,32]", "model.blocks=1",
        "task.val_every=1000", "device=cpu", "task.augment.scale=1.1", "task.threshold=0.3"]


def _bar(angle: float, shape=(60, 80)) -> tuple[np.ndarray, np.ndarray]:
    img = np.zeros(shape + (3,), np.uint8)
    pts = cv2.boxPoints(((40.0, 30.0), (30.0, 8.0), angle)).astype(np.int32)
    cv2.fillPoly(img, [pts], (255, 255, 255))
    ys, xs = np.nonzero(img[..., 0])
    return img, np.array([[xs.min(), ys.min(), np.ptp(xs) + 1, np.ptp(ys) + 1]], float)


@pytest.mark.parametrize("seed", range(8))
def test_flips_and_turns_move_boxes_and_angles_with_the_pixels(seed):
    img, box = _bar(30.0)
    out, b, a = _flip_turn(np.random.default_rng(seed), img, box, np.array([30.0]))
    ys, xs = np.nonzero(out[..., 0])
    np.testing.assert_array_equal(b[0], [xs.min(), ys.min(), np.ptp(xs) + 1, np.ptp(ys) + 1])
    got = long_axis_deg(out[..., 0] > 0)
    assert min(abs(got - a[0]), 180 - abs(got - a[0])) < 3


@pytest.fixture(scope="module")
def tray(tmp_path_factory):
    cfg = config_from(compose_cfg("synth", SMALL))
    return write(cfg, build(cfg), tmp_path_factory.mktemp("tray") / "ds")


def test_a_crop_s_targets_sit_on_its_parts(tray):
    cfg = compose_cfg("train", [*TINY, f"data.root={tray}"])
    frames, held = load_frames(cfg, log=None)
    assert len(frames) == 6 and not held
    f = frames[0]
    assert abs(f.scale - 20.0 / json.loads((tray / "meta" / "train.json").read_text())
               ["images"][0]["px_per_cm"]) < 1e-3  # each synthetic frame by its own scale
    a = cfg.task.augment
    x, t = sample(np.random.default_rng(0), f, 96, a, 3, cfg.task.peak_spread)  # + OTHER
    assert x.shape == (3, 96, 96) and t.heat.shape == (3, 24, 24)
    # every peak cell holds a box centre of its class within its cell
    for k, iy, ix in zip(*np.nonzero(t.heat == 1), strict=True):
        c = np.array([ix, iy]) + t.reg[0:2, iy, ix]
        assert t.reg_mask[iy, ix] == 1 and np.all((c >= 0) & (c <= 24)), (k, iy, ix)


def test_real_frames_are_held_out_by_whole_capture_runs():
    if not PARTSCOUNTER.is_dir():
        pytest.skip("../shared/data/partscounter absent")
    cfg = compose_cfg("train", ["task=detect", "~data.sets.tray"])
    from pickplace.data.folds import capture_runs

    frames, held = load_frames(cfg, log=None)
    assert held and frames
    names = sorted(p.name for p in (PARTSCOUNTER / "images" / "train").iterdir())
    runs = dict(zip(names, capture_runs(names), strict=True))
    assert not {runs[f.name] for f in held} & {runs[f.name] for f in frames}
    assert all(not f.labelled.all() and f.labelled.any() for f in held)  # one class per frame
    assert 0.15 < len(held) / (len(held) + len(frames)) < 0.35


@pytest.fixture(scope="module")
def trained(tray, tmp_path_factory):
    cfg = compose_cfg("train", [*TINY, f"data.root={tray}"])
    ck = train_detector(cfg, log=lambda *a: None)
    work = tmp_path_factory.mktemp("heatnet")
    from pickplace.training.detect import save

    (work / "run").mkdir()
    save(work / "run", ck)
    return cfg, ck, work


@pytest.fixture(scope="module")
def exported(trained):
    """The tiny run exported: (export folder, the export command's result)."""
    _, _, work = trained
    r = run_module("pickplace.export", f"run={work / 'run'}", f"out={work / 'exp'}")
    return work / "exp", r


def test_heatnet_learns_the_parts_of_its_frames(trained):
    cfg, ck, _ = trained
    from pickplace.training.detect import make_net

    frames, _ = load_frames(cfg, log=None)
    net = make_net(cfg, 3)  # CAP, RES and OTHER (model.other, the default)
    net.load_state_dict(ck["state_dict"])
    m = score(frames, infer(net, frames, torch.device("cpu")), ["CAP", "RES"],
              np.array([0.3, 0.3, 0.3], np.float32), 20.0)
    assert m["objects"] > 25
    # An untrained net finds none; 220 steps on these 6 frames find about two thirds of them.
    assert m["found"] >= 0.5, m
    assert ck["metrics"]["steps"] == 220 and set(ck["thresholds"]) == {"CAP", "RES", "OTHER"}


def test_export_has_parity_and_predict_runs_it_without_torch(trained, exported, tray):
    _, ck, work = trained
    _, r = exported
    assert r.returncode == 0, r.stderr
    meta = json.loads((work / "exp" / "pickplace.json").read_text())
    assert meta["task"] == "detect" and meta["classes"] == ["CAP", "RES"]
    assert meta["channels"] == ["CAP", "RES", "OTHER"]
    assert meta["parity_max_abs_diff"] < 1e-4 and meta["input"]["px_per_cm"] == 20.0
    # parity here too, on a frame size the export never traced
    import onnxruntime as ort

    from pickplace.models.heatnet import HeatNetOutputs
    from pickplace.training.checkpoint import network

    x = torch.rand(1, 3, 144, 208, generator=torch.Generator().manual_seed(3))
    sess = ort.InferenceSession(str(work / "exp" / "model.onnx"))
    got = sess.run(["heat", "reg"], {"frame": x.numpy()})
    with torch.no_grad():
        want = HeatNetOutputs(network(ck)).eval()(x)
    assert got[0].shape == (1, 3, 36, 52) and got[1].shape == (1, 6, 36, 52)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w.numpy(), atol=1e-4)
    out = work / "p.jsonl"
    p = run_without_torch("pickplace.predict", f"weights={work / 'exp'}", f"source={tray}",
                          "split=scenes", "detector=learned", f"out={out}", timeout=120)
    assert p.returncode == 0 and "NO_TORCH" in p.stdout, p.stderr
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    dets = [d for rec in recs for d in rec["detections"]]
    assert len(recs) == 2 and dets
    assert all(d["label"] in ("CAP", "RES", "OTHER") and 0 <= d["angle_deg"] < 180 for d in dets)
    assert all(set(d["probs"]) == {"CAP", "RES"} for d in dets)
    thr = meta["thresholds"]
    assert all(d["score"] >= thr[d["label"]] for d in dets)
    r = run_module("pickplace.evaluate", f"predictions={out}", f"source={tray}", "split=scenes",
                   f"out={work / 'ev'}")
    assert r.returncode == 0, r.stderr
    ev = json.loads((work / "ev" / "metrics.json").read_text())
    assert ev["fe_accuracy"] >= 0.3, ev["fe_accuracy"]  # scenes it never saw, after 220 steps


def test_a_heatnet_export_with_detector_labels_is_one_line(tmp_path, trained, exported):
    _, _, work = trained
    r = run_module("pickplace.predict", f"weights={work / 'exp'}", "source=.", "detector=labels",
                   f"out={tmp_path / 'x.jsonl'}")
    assert r.returncode != 0 and "detector=learned" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_wrong_model_for_task_detect_is_one_line(tmp_path, tray):
    r = run_module("pickplace.train", "task=detect", "model=mlp", f"data.root={tray}",
                   "data=tray", f"hydra.run.dir={tmp_path}")
    assert r.returncode != 0 and "model=heatnet" in r.stderr and "Traceback" not in r.stderr


def test_every_config_group_composes_with_task_detect():
    for extra in ([], ["data=tray"], ["data=partscounter"], ["model.channels=[8,8,8,8]"]):
        cfg = compose_cfg("train", ["task=detect", *extra])
        assert cfg.task.name == "detect" and cfg.model.name == "heatnet"
        assert cfg.optim.name == "adamw"
    assert compose_cfg("train").task.name == "classify"
    assert Path(compose_cfg("train", ["task=detect"]).data.sets.real.root).name == "partscounter"


def test_deploy_sorts_a_tray_scene_with_heatnet_and_never_imports_torch(trained, exported, tray):
    _, _, work = trained
    image = tray / "images" / "scenes" / "scene_000.jpg"
    out = work / "deploy"
    p = run_without_torch("pickplace.deploy", f"weights={work / 'exp'}", f"source={image}",
                          f"out={out}", "passes=1")
    assert p.returncode == 0 and "NO_TORCH" in p.stdout, p.stderr
    s = json.loads((out / "summary.json").read_text())
    # A tiny net: the plumbing, not its aim. Every pick it planned went through to done.
    picks = sum(s["picks_by_label"].values())
    assert s["sim_present"] >= 3 and picks >= 3, s
    journal = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    assert sum(j.get("state") == "done" or j.get("event") == "done" for j in journal) == picks


def test_a_detector_export_that_disagrees_with_its_graph_is_one_line(trained, exported,
                                                                      tmp_path):
    import shutil

    _, _, work = trained
    bad = tmp_path / "bad"
    shutil.copytree(work / "exp", bad)
    meta = json.loads((bad / "pickplace.json").read_text())
    meta["classes"] = ["CAP", "RES", "LED", "DIODE"]
    meta["channels"] = [*meta["classes"], "OTHER"]
    meta["thresholds"].update(LED=0.5, DIODE=0.5)
    (bad / "pickplace.json").write_text(json.dumps(meta))
    r = run_module("pickplace.predict", f"weights={bad}", f"source={bad}",
                   f"out={tmp_path / 'x.jsonl'}")
    assert r.returncode != 0 and "4 classes and OTHER but model.onnx's heat has 3 channels" \
        in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    meta["classes"], meta["channels"] = ["CAP", "RES"], ["CAP", "RES", "LED"]  # LED is not OTHER
    (bad / "pickplace.json").write_text(json.dumps(meta))
    r = run_module("pickplace.predict", f"weights={bad}", f"source={bad}",
                   f"out={tmp_path / 'x.jsonl'}")
    assert r.returncode == 2 and \
        "channels ['CAP', 'RES', 'LED'] are not the classes ['CAP', 'RES']" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("holdout", [0.0, 0.34], ids=["nothing_held", "held_out"])
def test_val_every_validates_after_that_many_steps(tray, holdout):
    """val_every=5 of 12 steps: after 5 and 10 steps taken, and the last (not at 1, 6 and 11)."""
    cfg = compose_cfg("train", [*TINY, f"data.root={tray}", "optim.steps=12", "optim.warmup=2",
                                "task.val_every=5", f"data.holdout={holdout}"])
    lines: list[str] = []
    ck = train_detector(cfg, log=lines.append)
    said = [int(s.split()[2].split("/")[0]) for s in lines if s.startswith("detect: step")]
    assert said == [5, 10, 12], lines
    hist = [r["step"] for r in ck["metrics"]["history"]]
    assert hist == ([5, 10, 12] if holdout else []) and bool(ck["metrics"]["frames"]["held_out"]) \
        == bool(holdout)


def test_init_seed_changes_the_weights_but_not_the_held_out_frames(tray):
    runs = {}
    for extra in ([], ["task.init_seed=0"], ["task.init_seed=7"]):
        cfg = compose_cfg("train", [*TINY, f"data.root={tray}", "optim.steps=3", "optim.warmup=1",
                                    "data.holdout=0.34", *extra])
        ck = train_detector(cfg, log=lambda *a: None)
        runs[tuple(extra)] = (ck["metrics"]["held_out_names"], ck["state_dict"])
    (h0, w0), (h1, w1), (h7, w7) = runs.values()
    assert h0 == h1 == h7 and h0  # the held-out frames follow `seed` alone
    assert all(torch.equal(w0[k], w1[k]) for k in w0)  # init_seed=0 is `seed` 0
    assert not all(torch.equal(w0[k], w7[k]) for k in w0)


def test_torchrun_trains_on_two_processes_that_end_with_the_same_weights(tray, tmp_path):
    """`torchrun --nproc_per_node=2 -m pickplace.train task=detect ...` on gloo: both ranks print
    the same fingerprint, rank 0 saves exactly those weights, they moved from the initial ones,
    a finished run is skipped by both ranks, and no other rank leaves a run folder behind."""
    import subprocess
    import sys

    from pickplace.training.detect import make_net
    from pickplace.training.distributed import digest

    run = tmp_path / "run"
    args = [*TINY, f"data.root={tray}", "optim.steps=20", "optim.warmup=2",
            "data.holdout=0.34", f"hydra.run.dir={run}", "progress=false"]
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
           "--nproc_per_node=2", "-m", "pickplace.train", *args]
    env = {**__import__("os").environ, "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env,
                       cwd=Path(__file__).resolve().parents[2])
    assert r.returncode == 0, r.stderr[-3000:]
    prints = dict(s.split(" of 2: weights ") for s in r.stdout.splitlines()
                  if " of 2: weights " in s)
    assert set(prints) == {"train: rank 0", "train: rank 1"}, r.stdout
    assert len(set(prints.values())) == 1, prints  # the same weights on both ranks
    ck = torch.load(run / "model.pt", weights_only=False)
    cfg = compose_cfg("train", args)
    net = make_net(cfg, 3)
    torch.manual_seed(int(cfg.seed))
    first = digest(make_net(cfg, 3))  # the initial weights every rank starts from
    net.load_state_dict(ck["state_dict"])
    assert digest(net) == prints["train: rank 0"] != first
    m = json.loads((run / "metrics.json").read_text())
    assert m["processes"] == 2 and m["steps"] == 20 and m["held_out"]["objects"] > 0
    assert "2 processes on cpu" in r.stdout
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env,
                           cwd=Path(__file__).resolve().parents[2])
    assert again.returncode == 0 and "already finished" in again.stdout, again.stderr[-2000:]
    assert " of 2: weights " not in again.stdout  # nothing trained the second time
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_the_other_channel_peaks_on_the_other_parts_of_fully_boxed_frames(tray):
    """model.other=true: OTHER boxes get the third channel, and a synthetic frame (every part
    boxed, its data.yaml names OTHER) labels OTHER in full; without it they are background."""
    from pickplace.vision.heatmap import build_targets

    cfg = compose_cfg("train", [*TINY, f"data.root={tray}", "model.other=true"])
    frames, _ = load_frames(cfg, log=None)
    plain, _ = load_frames(compose_cfg("train", [*TINY, f"data.root={tray}", "model.other=false"]),
                           log=None)
    n_other = 0
    for f, g in zip(frames, plain, strict=True):
        assert f.labelled.tolist() == [True, True, True] and g.labelled.tolist() == [True, True]
        assert np.array_equal(f.cls == 2, g.cls == -1) and not (f.cls == -1).any()
        t = build_targets(f.image.shape[:2], f.boxes, f.cls, f.angles, f.labelled, 3,
                          cfg.task.peak_spread)
        cells = {(int((x + w / 2) // 4), int((y + h / 2) // 4))
                 for (x, y, w, h), k in zip(f.boxes, f.cls, strict=True) if k == 2}
        assert int((t.heat[2] == 1).sum()) == len(cells)  # a peak of 1 at every OTHER centre
        n_other += len(cells)
    assert n_other >= 3  # the tray frames hold transistors and diodes


def test_a_real_frame_teaches_its_audited_other_boxes_but_no_other_background():
    if not PARTSCOUNTER.is_dir():
        pytest.skip("../shared/data/partscounter absent")
    cfg = compose_cfg("train", ["task=detect", "~data.sets.tray", "model.other=true"])
    frames, held = load_frames(cfg, log=None)
    every = frames + held
    assert all(len(f.labelled) == 3 and not f.labelled[2] for f in every)
    assert sum(int((f.cls == 2).sum()) for f in every) == 30  # the audit's OTHER boxes


def test_an_other_peak_is_an_other_detection_with_the_classes_probs_only():
    from pickplace.runtime.detector import records
    from pickplace.training.detect import _heat_image
    from pickplace.vision.locate import WorkspaceSpec

    heat = np.zeros((3, 20, 30), np.float32)
    heat[:, 5, 5] = (0.45, 0.05, 0.9)  # a transistor: a weak CAP, a strong OTHER
    heat[:, 15, 20] = (0.8, 0.1, 0.2)  # a capacitor
    reg = np.zeros((6, 20, 30), np.float32)
    reg[2:4] = np.log(8.0)
    dets = records(heat, reg, ["CAP", "RES", "OTHER"], np.array([0.3, 0.3, 0.3], np.float32),
                   (1.0, 1.0), (80, 120, 3), WorkspaceSpec(px_per_cm=20.0))
    assert [(d["label"], d["score"]) for d in dets] == [("OTHER", 0.9), ("CAP", 0.8)]
    assert all(set(d["probs"]) == {"CAP", "RES"} for d in dets)
    assert dets[0]["probs"]["CAP"] == pytest.approx(0.45)
    pic = _heat_image(heat)  # TensorBoard's val/heat: CAP red, RES blue, OTHER green
    assert pic[1, 5, 5] == pytest.approx(0.9) and pic[0, 15, 20] == pytest.approx(0.8)


def test_without_the_other_channel_an_export_has_the_classes_channels_only(tray, tmp_path):
    """model.other=false (the recipe before it was measured): OTHER parts are background, the
    net has a channel per class, and predict says CAP or RES only."""
    cfg = compose_cfg("train", [*TINY, f"data.root={tray}", "model.other=false",
                                "optim.steps=40"])
    ck = train_detector(cfg, log=lambda *a: None)
    assert ck["channels"] == ["CAP", "RES"] and set(ck["thresholds"]) == {"CAP", "RES"}
    from pickplace.training.detect import save

    (tmp_path / "run").mkdir()
    save(tmp_path / "run", ck)
    r = run_module("pickplace.export", f"run={tmp_path / 'run'}", f"out={tmp_path / 'exp'}")
    assert r.returncode == 0, r.stderr
    meta = json.loads((tmp_path / "exp" / "pickplace.json").read_text())
    assert meta["classes"] == ["CAP", "RES"] and meta["channels"] == ["CAP", "RES"]
    out = tmp_path / "p.jsonl"
    p = run_module("pickplace.predict", f"weights={tmp_path / 'exp'}", f"source={tray}",
                   "split=scenes", "detector=learned", "reject.threshold=0.05", f"out={out}")
    assert p.returncode == 0, p.stderr
    dets = [d for line in out.read_text().splitlines() for d in json.loads(line)["detections"]]
    assert dets and {d["label"] for d in dets} <= {"CAP", "RES"}
    assert all(set(d["probs"]) == {"CAP", "RES"} for d in dets)


def test_held_out_real_frames_are_scored_on_the_labels_they_trained_on():
    """An audited set's validation (and so the threshold choice) counts the audit's boxes: the
    38 held-out frames hold 290 objects with the audit, 272 as shipped (evaluate's figures)."""
    if not PARTSCOUNTER.is_dir():
        pytest.skip("../shared/data/partscounter absent")
    got = {}
    for audit in ("data/audits/partscounter.audit.json", "null"):
        cfg = compose_cfg("train", ["task=detect", "~data.sets.tray",
                                    f"data.sets.real.audit={audit}"])
        _, held = load_frames(cfg, log=None)
        outs = [(np.zeros((2, -(-f.image.shape[0] // 16) * 4, -(-f.image.shape[1] // 16) * 4),
                          np.float32), np.zeros((6, 1, 1), np.float32)) for f in held]
        got[audit] = score(held, outs, ["CAP", "RES"], np.array([0.5, 0.5], np.float32), 20.0)
    assert got["data/audits/partscounter.audit.json"]["objects"] == 290
    assert got["null"]["objects"] == 272
