"""data=mix: several datasets trained as one (configs/data/mix.yaml), on two tiny datasets.

`tray` stands in for the synthetic tray frames (one part per frame, crops=both: two crops each);
`real` for the photos: its frames are renamed to timestamps, four per capture run, and it is cut
with group_by=run as partscounter is.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from pickplace import schema
from pickplace.data.folds import capture_runs
from pickplace.data.synth import SynthConfig, build, write
from pickplace.errors import ConfigError, UserError
from pickplace.training.data import crop_spec, load_train_data
from pickplace.training.kfold import make_folds
from tests.conftest import PARTSCOUNTER, compose_cfg, run_module

RUN = 4  # frames per capture run of `real`


def _make(root: Path, seed: int, n: int) -> Path:
    cfg = SynthConfig(seed=seed, n_train=n, n_scenes=0, n_scene_objects=0, n_train_other=0)
    return write(cfg, build(cfg), root)


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("mix")
    tray = _make(base / "tray", 1, 20)
    real = _make(base / "real", 2, 24)
    for i, img in enumerate(sorted((real / "images" / "train").glob("*.jpg"))):
        # A frame a second, a run every two minutes: capture_runs finds 6 runs of 4.
        stem = f"1_{1_700_000_000_000 + (i // RUN) * 120_000 + (i % RUN) * 1000}"
        (real / "labels" / "train" / f"{img.stem}.txt").rename(
            real / "labels" / "train" / f"{stem}.txt")
        img.rename(img.with_name(f"{stem}.jpg"))
    return {"tray": tray, "real": real, "cache": base / "cache"}


def _mix(sets, *extra: str) -> list[str]:
    """data=mix on the two tiny sets: real by its label boxes alone (no extractor: fast)."""
    real = [f"data.sets.real.{k}" for k in (f"root={sets['real']}", "crops=labels",
                                            "negatives=false", "exclude=[]", "exhaustive=all")]
    return ["data=mix", f"data.sets.tray.root={sets['tray']}", *real,
            f"cache_dir={sets['cache']}", "folds=3", *extra]


def _real_alone(sets, *extra: str) -> list[str]:
    """The real set trained alone, cut as in _mix."""
    return ["data=partscounter", f"data.root={sets['real']}", "data.crops=labels",
            "data.negatives=false", "data.exclude=[]", "data.exhaustive=all",
            f"cache_dir={sets['cache']}", *extra]


def test_each_set_lands_under_data_sets_and_can_be_changed():
    cfg = compose_cfg("train", ["data=mix"])
    assert list(cfg.data.sets) == ["real", "tray"] and cfg.data.name == "mix"
    assert cfg.data.sets.real.name == "partscounter" and cfg.data.sets.real.group_by == "run"
    assert cfg.data.sets.tray.name == "tray" and cfg.data.sets.tray.root == "data/tray"
    schema.check("train", cfg)
    cfg = compose_cfg("train", ["data=mix", "data.sets.real.holdout=0.2", "~data.sets.tray",
                                "+data@data.sets.more=synthetic"])
    assert list(cfg.data.sets) == ["real", "more"] and cfg.data.sets.real.holdout == 0.2
    assert cfg.data.sets.more.root == "data/synthetic"


def test_the_mix_is_the_sum_of_its_sets_and_reuses_their_caches(sets):
    tray = load_train_data(compose_cfg("train", ["data=tray", f"data.root={sets['tray']}",
                                                 f"cache_dir={sets['cache']}"]))
    real = load_train_data(compose_cfg("train", _real_alone(sets)))
    cached = sorted(sets["cache"].iterdir())
    mix = load_train_data(compose_cfg("train", _mix(sets)))
    assert sorted(sets["cache"].iterdir()) == cached  # each set's crops came from its cache
    assert len(mix.y) == len(real.y) + len(tray.y) == 24 + 2 * 20
    assert {k: s.n_crops for k, s in mix.sets.items()} == {"real": 24, "tray": 40}
    assert np.array_equal(mix.x[:24], real.x) and np.array_equal(mix.x[24:], tray.x)
    assert mix.crops.stats["images"] == 44 and mix.crops.files[0].startswith("real/1_")
    assert mix.crops.files[-1] == "tray/train_0019.jpg"


def test_groups_never_span_two_sets_and_folds_keep_runs_and_frames_whole(sets):
    cfg = compose_cfg("train", _mix(sets))
    d = load_train_data(cfg)
    real, tray = d.groups[:24], d.groups[24:]
    assert not set(real) & set(tray)
    assert sorted(np.bincount(real)[np.unique(real)]) == [RUN] * 6  # capture runs of real
    assert np.bincount(tray - tray.min()).max() == 2  # a tray frame's label box and blob
    runs = capture_runs(d.crops.files[:24])
    assert np.array_equal(np.unique(real, return_inverse=True)[1], runs)
    for val in make_folds(cfg, d):
        train = np.setdiff1d(np.arange(len(d.y)), val)
        assert not set(d.groups[val]) & set(d.groups[train])


def test_a_sets_holdout_keeps_out_only_its_own_frames(sets):
    d = load_train_data(compose_cfg("train", _mix(sets, "data.sets.real.holdout=0.25")))
    held = d.sets["real"].holdout
    assert len(held) == 2 * RUN and d.sets["tray"].holdout == []  # two whole capture runs
    assert d.sets["tray"].n_crops == 40 and d.sets["real"].n_crops == 24 - 2 * RUN
    trained = {d.crops.files[i] for i in d.crops.image}
    assert not {f"real/{n}" for n in held} & trained
    assert len(trained) == 44 - 2 * RUN  # every tray frame is still trained on
    assert len(set(capture_runs(held))) == 2  # whole runs: two runs among the held frames
    assert d.holdout == sorted(f"real/{n}" for n in held)
    assert d.holdout_files() == {"holdout_real.txt": held}
    # The same frames as the real set held out alone (same seed, same runs).
    alone = load_train_data(compose_cfg("train", _real_alone(sets, "data.holdout=0.25")))
    assert alone.holdout == held and alone.holdout_files() == {"holdout.txt": held}


@pytest.mark.parametrize("extra, culprit", [
    (["data.sets.tray.classes=[RES,CAP]"], "data.sets.tray.classes=[RES,CAP]: must equal"),
    (["data.classes=[RES,CAP]"], "data.sets.real.classes=[CAP,RES]: must equal"),
    (["data.sets.real.holdout=1.5"], "data.sets.real.holdout=1.5"),
    (["~data.sets.real", "~data.sets.tray"], "data.sets"),
])
def test_a_bad_set_is_one_line_naming_it(sets, extra, culprit):
    cfg = compose_cfg("train", _mix(sets, *extra))
    with pytest.raises(ConfigError, match=culprit.replace("[", r"\[")):
        schema.check("train", cfg)
    with pytest.raises(UserError, match=culprit.split("=")[0].split(":")[0]):
        load_train_data(cfg)


def test_a_missing_set_names_its_root_key(sets, tmp_path):
    # The real set: a missing tray (or synthetic) root is made on first use instead.
    cfg = compose_cfg("train", _mix(sets, f"data.sets.real.root={tmp_path}/none"))
    with pytest.raises(UserError, match=r"^data\.sets\.real: data=partscounter: no dataset at"):
        load_train_data(cfg)


@pytest.mark.skipif(not PARTSCOUNTER.is_dir(), reason="the real photos are not on this machine")
def test_the_default_mix_reads_the_real_photos():
    cfg = compose_cfg("train", ["data=mix"])
    assert Path(crop_spec(cfg, data=cfg.data.sets.real).root).resolve() == PARTSCOUNTER.resolve()


def test_train_and_export_a_mix_end_to_end(sets, tmp_path):
    run, exp = tmp_path / "run", tmp_path / "exp"
    r = run_module("pickplace.train", *_mix(sets, "data.sets.real.holdout=0.25"), "folds=2",
                   "hidden=4", "optim.iters=60", "optim.passes=1", "log_every=30",
                   "progress=false", f"hydra.run.dir={run}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("train: mix mlp/gd")
    m = json.loads((run / "metrics.json").read_text())
    per = m["sets"]
    assert m["n_crops"] == per["real"]["n_crops"] + per["tray"]["n_crops"] == 16 + 40
    assert m["crop_stats"]["images"] == sum(s["crop_stats"]["images"] for s in per.values())
    assert per["real"]["holdout"] == "holdout_real.txt" and per["tray"]["holdout"] is None
    assert not (run / "holdout.txt").exists()
    held = (run / "holdout_real.txt").read_text().split()
    assert len(held) == 2 * RUN and all((sets["real"] / "images" / "train" / n).is_file()
                                        for n in held)
    from pickplace.training.export import export

    export(run, exp)  # in-process: a second interpreter start costs more than the export
    meta = json.loads((exp / "pickplace.json").read_text())
    assert meta["training"]["data"] == "mix"
    assert meta["training"]["sets"] == {"real": "partscounter", "tray": "tray"}
    assert meta["training"]["crops"] == {"real": "labels", "tray": "both"}
    assert meta["workspace"]["px_per_cm"] == m["config"]["data"]["sets"]["real"]["px_per_cm"]
