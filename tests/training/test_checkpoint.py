"""training/checkpoint.py: one model.pt format for both tasks, with a version; models.build the
one place a network is made; training/export.py the one exporter."""

from __future__ import annotations

import json

import pytest
import torch

from pickplace.errors import UserError
from pickplace.models import MLP, HeatNet, SmallCNN, build
from pickplace.training import checkpoint
from tests.conftest import untrained_exports

ARCHS = [
    ({"name": "mlp", "n_in": 400, "hidden": 7, "n_out": 2}, MLP, (3, 1, 20, 20)),
    ({"name": "cnn", "n_out": 3, "channels": [4, 8], "size": 20}, SmallCNN, (3, 1, 20, 20)),
    ({"name": "heatnet", "n_out": 3, "channels": [4, 8, 8, 8], "blocks": 0}, HeatNet,
     (1, 3, 64, 64)),
]


@pytest.mark.parametrize(("arch", "kind", "shape"), ARCHS)
def test_save_then_load_gives_the_same_network(tmp_path, arch, kind, shape):
    torch.manual_seed(0)
    net = build(arch).eval()
    assert isinstance(net, kind)
    ck = {"task": "detect" if arch["name"] == "heatnet" else "classify", "arch": arch,
          "state_dict": net.state_dict(), "classes": ["CAP", "RES"], "config": {},
          "metrics": {}}
    checkpoint.save(tmp_path / "model.pt", ck)
    back = checkpoint.load(tmp_path)
    assert back["version"] == checkpoint.VERSION == 2 and back["arch"] == arch
    x = torch.rand(*shape, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        want, got = net(x), checkpoint.network(back)(x)
    for w, g in zip(*(v if isinstance(v, tuple) else (v,) for v in (want, got)), strict=True):
        assert torch.equal(w, g)


def test_a_version_1_classifier_checkpoint_still_loads(tmp_path):
    net = MLP(400, 5, 2)
    torch.save({"model": "mlp", "hidden": 5, "input_size": 20, "classes": ["CAP", "RES"],
                "state_dict": net.state_dict(), "config": {}}, tmp_path / "model.pt")
    ck = checkpoint.load(tmp_path)
    assert ck["task"] == "classify" and checkpoint.arch_of(ck) == {
        "name": "mlp", "n_in": 400, "hidden": 5, "n_out": 2}
    assert torch.equal(checkpoint.network(ck).theta1, net.theta1)


@pytest.mark.parametrize(("content", "says"), [
    (None, "run=WHERE: no model.pt there (train with final_model=true)"),
    (b"not a pickle", "not a pickplace checkpoint (UnpicklingError)"),
    ({"state_dict": {}}, "not a pickplace checkpoint (no state_dict/classes)"),
    ({"state_dict": {}, "classes": [], "version": 3}, "checkpoint version 3, newer than this"),
])
def test_a_bad_checkpoint_is_one_user_error(tmp_path, content, says):
    if isinstance(content, bytes):
        (tmp_path / "model.pt").write_bytes(content)
    elif content is not None:
        torch.save(content, tmp_path / "model.pt")
    with pytest.raises(UserError) as e:
        checkpoint.load(tmp_path)
    assert says.replace("WHERE", str(tmp_path)) in str(e.value)


def test_a_writer_must_give_every_key(tmp_path):
    with pytest.raises(ValueError, match="without"):
        checkpoint.save(tmp_path / "model.pt", {"state_dict": {}, "classes": []})
    assert not (tmp_path / "model.pt").exists()
    with pytest.raises(ValueError, match="unknown network"):
        build({"name": "resnet"})


def test_both_tasks_come_out_of_the_one_exporter_with_the_same_file_keys(tmp_path):
    ex = untrained_exports(tmp_path)
    metas = {k: json.loads((p / "pickplace.json").read_text()) for k, p in ex.items()}
    common = {"format", "classes", "source_run", "git_commit", "onnx_sha256",
              "parity_max_abs_diff", "thresholds", "workspace", "input", "training", "metrics"}
    for meta in metas.values():
        assert common <= set(meta) and meta["parity_max_abs_diff"] < 1e-4
    assert metas["heatnet"]["task"] == "detect" and "task" not in metas["mlp"]
    assert (ex["mlp"] / "model.ts").is_file() and (ex["mlp"] / "Theta1.txt").is_file()
    assert not (ex["heatnet"] / "model.ts").exists()
