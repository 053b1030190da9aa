"""Export parity with onnxruntime, the metadata guard, and the torch-free deployed predictor."""

import json
import shutil

import numpy as np
import onnxruntime as ort
import pytest
import torch

from pickplace.data.synth import SynthConfig, build, write
from pickplace.detections import read_jsonl
from pickplace.runtime.bundle import BundleError, load_bundle
from pickplace.training import checkpoint
from tests.conftest import run_module, run_without_torch


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny dataset (with OTHER photos and distractors), one MLP and one CNN run on it, and
    their exports."""
    base = tmp_path_factory.mktemp("exp")
    cfg = SynthConfig(n_train=40, n_train_other=20, n_scenes=2, n_scene_objects=12,
                      touch_share=0.0, distractors_per_scene=2)
    root = write(cfg, build(cfg), base / "ds")
    out = {"root": root}
    for model, extra in (
        ("mlp", ["optim.iters=300", "optim.passes=1"]),
        ("cnn", ["optim=adam", "optim.epochs=20"]),
    ):
        run = base / f"run_{model}"
        r = run_module(
            "pickplace.train",
            f"data.root={root}",
            f"hydra.run.dir={run}",
            f"model={model}",
            "hidden=8",
            "folds=3",
            "progress=false",
            f"cache_dir={base}/cache",
            *extra,
        )
        assert r.returncode == 0, r.stderr
        r = run_module("pickplace.export", f"run={run}", f"out={base}/export_{model}")
        assert r.returncode == 0, r.stderr
        out[model] = (run, base / f"export_{model}")
    return out


@pytest.mark.parametrize("model", ["mlp", "cnn"])
def test_onnx_matches_torch_within_1e_5(trained, model):
    run, exp = trained[model]
    net = checkpoint.network(checkpoint.load(run))
    x = torch.rand(64, 1, 20, 20, generator=torch.Generator().manual_seed(1))
    x[:8] = 1.0  # white crops, the Model 2 background
    with torch.no_grad():
        want = torch.sigmoid(net(x)).numpy()
    sess = ort.InferenceSession(str(exp / "model.onnx"), providers=["CPUExecutionProvider"])
    got = sess.run(["probs"], {"crops": x.numpy()})[0]
    assert got.shape == (64, 2) and np.abs(got - want).max() < 1e-5
    ts = torch.jit.load(str(exp / "model.ts"))
    assert torch.allclose(ts(x), torch.from_numpy(want), atol=1e-6)


def test_metadata_carries_the_training_settings(trained):
    run, exp = trained["mlp"]
    meta = json.loads((exp / "pickplace.json").read_text())
    ck = checkpoint.load(run)
    assert meta["classes"] == ["CAP", "RES"] and meta["preprocess"] == ck["preprocess"]
    assert meta["extractor"] == ck["config"]["extractor"]
    assert meta["workspace"]["px_per_cm"] == pytest.approx(96 / 2.54)
    assert meta["metrics"]["cv_accuracy_mean"] == ck["metrics"]["cv_accuracy_mean"]
    # The thresholds chosen on the CV predictions travel into pickplace.json as they are.
    m = json.loads((run / "metrics.json").read_text())
    assert meta["thresholds"] == ck["thresholds"] == m["reject"]["thresholds"]
    assert m["reject"]["precision_target"] == 0.95 and m["reject"]["negatives"] > 0
    assert set(meta["reject"]) == {"CAP", "RES"}
    assert isinstance(meta["denormal_weights_flushed"], int)
    assert meta["source_run"] == str(run.resolve()) and meta["parity_max_abs_diff"] < 1e-5
    t1 = np.loadtxt(exp / "Theta1.txt")
    assert t1.shape == (8, 401)
    assert np.allclose(t1, ck["state_dict"]["theta1"].numpy(), atol=1e-6)


def test_predict_classifies_and_never_imports_torch(trained, tmp_path):
    _, exp = trained["mlp"]
    out = tmp_path / "p.jsonl"
    r = run_without_torch("pickplace.predict", f"weights={exp}", f"source={trained['root']}",
                          f"out={out}", timeout=120)
    assert r.returncode == 0 and "NO_TORCH" in r.stdout, r.stderr
    recs = read_jsonl(out)
    assert len(recs) == 2
    dets = [d for rec in recs for d in rec["detections"]]
    assert dets and all(d["label"] in ("CAP", "RES", "OTHER") and 0 <= d["score"] <= 1
                        for d in dets)
    # The reject rule, from the export's thresholds: OTHER exactly when the largest output is
    # below its class's threshold; the score is the largest output either way.
    thr = json.loads((exp / "pickplace.json").read_text())["thresholds"]
    assert set(thr) == {"CAP", "RES"} and all(0 < v <= 1 for v in thr.values())
    for d in dets:
        top = max(d["probs"], key=d["probs"].get)
        assert d["score"] == pytest.approx(d["probs"][top], abs=1e-6)
        assert (d["label"] == "OTHER") == (d["probs"][top] < thr[top])
        assert d["label"] in ("OTHER", top)
        assert 0 <= d["angle_deg"] < 180 and list(d).index("angle_deg") == 5


def test_reject_can_be_switched_off_or_set_for_all_classes(trained, tmp_path):
    _, exp = trained["mlp"]
    got = {}
    for name, extra in (("off", ["reject.enabled=false"]), ("all", ["reject.threshold=0.999"]),
                        ("own", [])):
        r = run_module("pickplace.predict", f"weights={exp}", f"source={trained['root']}",
                       f"out={tmp_path}/{name}.jsonl", *extra)
        assert r.returncode == 0, r.stderr
        got[name] = [d for rec in read_jsonl(tmp_path / f"{name}.jsonl") for d in rec["detections"]]
    assert "no reject (argmax)" in r.stdout or "rejected as OTHER" in r.stdout
    assert all(d["label"] != "OTHER" for d in got["off"])
    assert [d["bbox"] for d in got["off"]] == [d["bbox"] for d in got["all"]]
    for off, strict in zip(got["off"], got["all"], strict=True):
        assert strict["label"] == (off["label"] if off["score"] >= 0.999 else "OTHER")
    r = run_module("pickplace.predict", f"weights={exp}", f"source={trained['root']}",
                   f"out={tmp_path}/x.jsonl", "reject.threshold=1.5")
    assert r.returncode == 2 and r.stderr.strip() == (
        "predict: error: reject.threshold=1.5: expected a number in [0, 1]")


def test_labels_detector_classifies_every_label_box(trained, tmp_path):
    _, exp = trained["mlp"]
    out = tmp_path / "l.jsonl"
    r = run_module(
        "pickplace.predict",
        f"weights={exp}",
        f"source={trained['root']}",
        "detector=labels",
        f"out={out}",
        "save_images=true",
    )
    assert r.returncode == 0, r.stderr
    meta = json.loads((trained["root"] / "meta" / "scenes.json").read_text())
    recs = read_jsonl(out)
    for rec, m in zip(recs, meta["images"], strict=True):
        objs = [o for o in m["objects"] if o["label"] != "OTHER"]  # not a class of the model
        assert len(rec["detections"]) == len(objs)
        for d, o in zip(rec["detections"], objs, strict=True):
            x, y, w, h = o["bbox"]
            assert abs(d["bbox"][0] - x) <= 1 and abs(d["bbox"][2] - w) <= 1
            assert d["angle_deg"] == (0.0 if d["bbox"][2] >= d["bbox"][3] else 90.0)  # box rule
    assert len(list((tmp_path / "l_images").glob("*.jpg"))) == 2


def _broken(trained, tmp_path, how):
    _, exp = trained["mlp"]
    d = tmp_path / "broken"
    shutil.copytree(exp, d)
    meta = json.loads((d / "pickplace.json").read_text())
    if how == "no_onnx":
        (d / "model.onnx").unlink()
    elif how == "corrupt_onnx":
        (d / "model.onnx").write_bytes(b"\x08\x01garbage")
        import hashlib

        meta["onnx_sha256"] = hashlib.sha256(b"\x08\x01garbage").hexdigest()
        (d / "pickplace.json").write_text(json.dumps(meta))
    elif how == "bad_json":
        (d / "pickplace.json").write_text("{oops")
    elif how == "other_onnx":
        shutil.copy(trained["cnn"][1] / "model.onnx", d / "model.onnx")
    elif how == "wrong_size":
        meta["preprocess"]["size"] = 24
        (d / "pickplace.json").write_text(json.dumps(meta))
    return d


@pytest.mark.parametrize(
    "how, says",
    [
        ("no_onnx", "model.onnx: missing"),
        ("corrupt_onnx", "model.onnx: cannot load"),
        ("bad_json", "pickplace.json: not valid JSON"),
        ("other_onnx", "hash mismatch"),
        ("wrong_size", "input size 24 but model.onnx takes"),
    ],
)
def test_a_broken_export_is_named(trained, tmp_path, how, says):
    d = _broken(trained, tmp_path, how)
    with pytest.raises(BundleError, match=says):
        load_bundle(d)
    r = run_module(
        "pickplace.predict", f"weights={d}", f"source={trained['root']}", f"out={tmp_path}/x.jsonl"
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and says in r.stderr


def test_export_of_a_run_without_a_model_is_one_line(tmp_path):
    r = run_module("pickplace.export", f"run={tmp_path}", f"out={tmp_path}/e")
    assert r.returncode == 2 and "no model.pt" in r.stderr and not (tmp_path / "e").exists()


def test_subnormal_weights_are_flushed_and_change_no_output():
    from pickplace.models.cnn import SmallCNN
    from pickplace.training.classify_export import flush_denormals

    torch.manual_seed(0)
    net = SmallCNN(2, (4, 8), 20).eval()
    x = torch.rand(5, 1, 20, 20)
    with torch.no_grad():
        w = net.features[3].weight
        w.view(-1)[:50] = 1e-40  # subnormal in float32: what weight decay leaves of dead units
        before = net(x)
    assert flush_denormals(net) == 50
    assert int((w.view(-1)[:50] == 0).sum()) == 50
    assert float(w.detach().abs()[w != 0].min()) >= torch.finfo(torch.float32).tiny
    with torch.no_grad():
        assert torch.equal(net(x), before)  # a subnormal weight never shows in an output
    assert flush_denormals(net) == 0
