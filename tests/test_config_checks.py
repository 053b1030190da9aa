"""Every command's config is checked before any work: a bad value is one line, exit 2, no output.

The bad overrides run in-process (each command's `main` with a patched `sys.argv`, in an empty
working folder): the check stops them before Hydra starts, so no Hydra state is left behind. A
few run as real subprocesses to prove the command line itself.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

from pickplace import schema
from pickplace.errors import ConfigError
from tests.conftest import ROOT, compose_cfg, run_module

CONFIGS = ROOT / "configs"

# command -> (module whose main() runs it, prog in its messages)
COMMANDS = {
    "train": ("pickplace.train", "train"),
    "synth": ("pickplace.data.synth.__main__", "synth"),
    "extract": ("pickplace.extract", "extract"),
    "predict": ("pickplace.predict", "predict"),
    "evaluate": ("pickplace.evaluate", "evaluate"),
    "export": ("pickplace.export", "export"),
    "deploy": ("pickplace.deploy", "deploy"),
    "preview": ("pickplace.data.preview", "preview"),
    "gap": ("pickplace.data.gap.__main__", "gap"),
    "bake": ("pickplace.data.bake.__main__", "bake"),
    "calibrate": ("pickplace.calibrate", "calibrate"),
    "studio": ("pickplace.studio.__main__", "studio"),
}

# (command, overrides, the key the one line must name)
BAD = [
    # train: the known failures first
    ("train", ["hidden=-5"], "hidden=-5"),
    ("train", ["hidden=0"], "hidden=0"),
    ("train", ["seed=abc"], "seed=abc: expected an integer"),
    ("train", ["lam=-1"], "lam=-1"),
    ("train", ["optim.lr=-0.1"], "optim.lr=-0.1"),
    ("train", ["optim.iters=0"], "optim.iters=0"),
    ("train", ["optim.lr=nan"], "optim.lr=nan"),
    ("train", ["folds=1"], "folds=1"),
    ("train", ["hidden=2.5"], "hidden=2.5"),
    ("train", ["optim.passes=0"], "optim.passes"),
    ("train", ["optim=adam", "optim.batch_size=0"], "optim.batch_size=0"),
    ("train", ["task=detect", "task.crop=100"], "task.crop=100"),
    ("train", ["task=detect", "model.px_per_cm=0"], "model.px_per_cm=0"),
    ("train", ["task=detect", "task.augment.scale=0.5"], "task.augment.scale=0.5"),
    ("train", ["task=detect", "optim.steps=0"], "optim.steps=0"),
    ("predict", ["detector=yolo"], "detector=yolo"),
    ("train", ["optim=lbfgs", "optim.history=0"], "optim.history=0"),
    ("train", ["optim=cg", "optim.iters=-1"], "optim.iters=-1"),
    ("train", ["model=cnn", "model.channels=[16]"], "model.channels"),
    ("train", ["model=cnn", "preprocess.size=2"], "preprocess.size=2"),
    ("train", ["model.init=xavier"], "model.init=xavier"),
    ("train", ["preprocess.size=0"], "preprocess.size=0"),
    ("train", ["data.holdout=1.0"], "data.holdout=1.0"),
    ("train", ["data.crops=blobs"], "data.crops=blobs"),
    # the reject class (partial labels)
    ("train", ["reject.precision=0"], "reject.precision=0: expected a number in (0, 1]"),
    ("train", ["reject.precision=1.5"], "reject.precision=1.5"),
    ("train", ["data.exhaustive={3_:[DIODE]}"],  # a prefix: Hydra's
     "data.exhaustive.3_=[DIODE]: 'DIODE' is not one of data.classes"),  # keys cannot hold *
    ("train", ["data.exhaustive=some"], "data.exhaustive=some: expected all or a mapping"),
    ("train", ["data.negatives=maybe"], "data.negatives=maybe"),
    ("predict", ["reject.threshold=-0.1"], "reject.threshold=-0.1"),
    ("deploy", ["reject.enabled=3"], "reject.enabled=3"),
    ("train", ["data.px_per_cm=0"], "data.px_per_cm=0"),
    ("train", ["data.group_by=day"], "data.group_by=day"),
    ("train", ["data=yolo"], "data.root"),
    ("train", ["device=gpu"], "device=gpu"),
    ("train", ["dtype=float16"], "dtype=float16"),
    ("train", ["log_every=0"], "log_every=0"),
    ("train", ["final_model=maybe"], "final_model=maybe"),
    ("train", ["extractor.work_scale=0"], "extractor.work_scale=0"),
    ("train", ["extractor.min_side_cm=3"], "extractor.min_side_cm=3"),
    ("train", ["extractor=paper", "extractor.sigma=-1"], "extractor.sigma=-1"),
    # a sweep: every job is checked before the first one runs
    ("train", ["-m", "hidden=25,-5"], "hidden=-5"),
    ("train", ["-m", "hidden=25,30", "preprocess=resize,center", "lam=-1"], "lam=-1"),
    ("train", ["-m", "optim=glob(*)", "optim.passes=0"], "optim.passes=0"),
    ("train", ["-m", "seed=range(0,100)", "hidden=range(1,4)", "folds=0"], "folds=0"),
    ("train", ["-m", "+experiment=table1", "lam=-1"], "lam=-1"),
    ("train", ["-m", "hydra/sweeper=basic", "hidden=25,0"], "hidden=0"),
    ("train", ["-m", "+experiment=table1", "hydra.sweeper.params.hidden='25,0'"], "hidden=0"),
    # synth
    ("synth", ["seed=abc"], "seed=abc"),
    ("synth", ["n_train=-1"], "n_train=-1"),
    ("synth", ["n_scenes=1.5"], "n_scenes=1.5"),
    ("synth", ["touch_share=1.5"], "touch_share=1.5"),
    ("synth", ["workspace_cm=[30]"], "workspace_cm=[30]"),
    ("synth", ["gap_cm=-0.1"], "gap_cm=-0.1"),
    ("synth", ["px_per_cm=0"], "px_per_cm=0"),
    ("synth", ["look.size_spread=1"], "look.size_spread=1"),
    ("synth", ["look.jpeg_quality=[95,80]"], "look.jpeg_quality=[95,80]"),
    ("synth", ["look.noise=[-1,2]"], "look.noise"),
    ("synth", ["n_scenes=4", "n_scene_objects=2"], "n_scene_objects=2"),
    ("synth", ["markers=maybe"], "markers=maybe"),
    ("synth", ["look.tilt_deg=45"], "look.tilt_deg=45"),
    ("synth", ["marker_cm=0"], "marker_cm=0: expected a number > 0"),
    ("synth", ["markers=true", "marker_cm=11"], "marker_cm=11: four markers must fit"),
    # extract
    ("extract", ["workspace.px_per_cm=0"], "workspace.px_per_cm=0"),
    ("extract", ["workspace.size_cm=[30,0]"], "workspace.size_cm"),
    ("extract", ["workspace.corners_px=[[0,0],[1,0]]"], "workspace.corners_px"),
    ("extract", ["extractor.min_area_px=-1"], "extractor.min_area_px=-1"),
    ("extract", ["extractor.canny=sobel"], "extractor.canny=sobel"),
    ("extract", ["extractor=robust", "extractor.split=halves"], "extractor.split=halves"),
    ("extract", ["debug_image=-1"], "debug_image=-1"),
    ("extract", ["save_images=2"], "save_images=2"),
    ("extract", ["out=null"], "out=null"),
    # predict
    ("predict", ["threads=-1"], "threads=-1"),
    ("predict", ["threads=1.5"], "threads=1.5"),
    ("predict", ["detector=boxes"], "detector=boxes"),
    ("predict", ["save_images=yes_please"], "save_images=yes_please"),
    ("predict", ["workspace=default", "workspace.px_per_cm=-1"], "workspace.px_per_cm=-1"),
    ("predict", ["extractor=paper", "extractor.dilate=[3]"], "extractor.dilate=[3]"),
    ("predict", ["extractor=robust", "extractor.max_area_cm2=0"], "extractor.max_area_cm2=0"),
    # evaluate
    ("evaluate", ["partial=some"], "partial=some"),
    ("evaluate", ["classes=[]"], "classes=[]"),
    ("evaluate", ["classes=[CAP,CAP]"], "classes=[CAP,CAP]"),
    ("evaluate", ["labelled_classes.3_=CAP"], "labelled_classes.3_=CAP"),
    ("evaluate", ["out=3"], "out=3"),
    # export
    ("export", ["opset=6"], "opset=6"),
    ("export", ["opset=99"], "opset=99"),
    ("export", ["opset=abc"], "opset=abc"),
    ("export", ["out=null"], "out=null"),
    # deploy
    ("deploy", ["passes=0"], "passes=0"),
    ("deploy", ["frames=0"], "frames=0"),
    ("deploy", ["min_score=2"], "min_score=2"),
    ("deploy", ["threads=-1"], "threads=-1"),
    ("deploy", ["dry_run=maybe"], "dry_run=maybe"),
    ("deploy", ["arm.speed=-1"], "arm.speed=-1"),
    ("deploy", ["arm.speed_cap=0"], "arm.speed_cap=0"),
    ("deploy", ["arm.baud=0"], "arm.baud=0"),
    ("deploy", ["arm.parity=mark"], "arm.parity=mark"),
    ("deploy", ["arm.slow_share=0"], "arm.slow_share=0"),
    ("deploy", ["arm.query_retries=-1"], "arm.query_retries=-1"),
    ("deploy", ["arm.limits.x=[300,-300]"], "arm.limits.x=[300,-300]"),
    ("deploy", ["arm.transform.scale=0"], "arm.transform.scale=0"),
    ("deploy", ["arm.bins.CAP=[1,2]"], "arm.bins.CAP=[1,2]"),
    ("deploy", ["arm.home=[0,150]"], "arm.home=[0,150]"),
    ("deploy", ["arm.settings.grbl.reply_s=0"], "arm.settings.grbl.reply_s=0"),
    ("deploy", ["arm.settings.acl.done_re='('"], "arm.settings.acl.done_re"),
    ("deploy", ["arm.sim.time_scale=-1"], "arm.sim.time_scale=-1"),
    ("deploy", ["arm.sim.transport=usb"], "arm.sim.transport=usb"),
    ("deploy", ["arm.sim.faults.fail_after=-1"], "arm.sim.faults.fail_after=-1"),
    ("deploy", ["arm=uarm", "arm.settings.uarm.motion_margin=0"], "arm.settings.uarm.motion"),
    ("deploy", ["arm=grbl", "arm.protocol=ascii"], "arm.protocol=ascii"),
    # preview
    ("preview", ["scene=-1"], "scene=-1"),
    ("preview", ["stages=[paper,fancy]"], "stages=[paper,fancy]"),
    ("preview", ["root=null"], "root=null"),
    # gap
    ("gap", ["n=0"], "n=0: expected an integer >= 1"),
    ("gap", ["margin=-0.1"], "margin=-0.1"),
    ("gap", ["classes=[]"], "classes=[]"),
    ("gap", ["synth=null"], "synth=null"),
    ("gap", ["real_exclude=oops"], "real_exclude=oops"),
    # bake
    ("bake", ["out=null"], "out=null"),
    ("bake", ["data.audit=[1,2]"], "data.audit=[1,2]: expected an audit file"),
    ("bake", ["data.crops=boxes"], "data.crops=boxes"),
    ("bake", ["data=yolo"], "data.root"),
    # calibrate
    ("calibrate", ["markers=aruco_9x9_50"], "markers=aruco_9x9_50: choose one of aruco_4x4_50"),
    ("calibrate", ["marker_cm=0"], "marker_cm=0: expected a number > 0"),
    ("calibrate", ["marker_cm=11"], "marker_cm=11: four markers must fit"),
    ("calibrate", ["workspace.size_cm=[30]"], "workspace.size_cm=[30]"),
    ("calibrate", ["out=null"], "out=null"),
    ("extract", ["workspace.calibration=3"], "workspace.calibration=3"),
    # studio
    ("studio", ["port=70000"], "port=70000: expected an integer in [0, 65535]"),
    ("studio", ["page=cells"], "page=cells: choose one of frames, editor, review, capture, cell"),
    ("studio", ["studio.review.iou=0"], "studio.review.iou=0: expected a number in (0, 1]"),
    ("studio", ["studio.review.confidence=2"], "studio.review.confidence=2: expected a number"),
    ("studio", ["host=0.0.0.0"], "host=0.0.0.0: another address than this machine's needs"),
    ("studio", ["studio.token=''"], "studio.token='': expected a secret"),
]


def _main(command: str, args: list[str], monkeypatch, capfd, cwd: Path) -> tuple[int, str]:
    """Run a command's main() as `python -m` would, in `cwd`; (exit status, stderr)."""
    module, prog = COMMANDS[command]
    main = importlib.import_module(module).main
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "argv", [prog, *args])
    capfd.readouterr()
    with pytest.raises(SystemExit) as e:
        main()
    return e.value.code, capfd.readouterr().err


@pytest.mark.parametrize("command, args, names", BAD, ids=[" ".join([c, *a]) for c, a, _ in BAD])
def test_a_bad_value_is_one_line_exit_2_and_nothing_written(command, args, names, tmp_path,
                                                            monkeypatch, capfd):
    # Output paths default to relative ones (experiments/..., checkpoints/..., data/...): in an
    # empty working folder anything a command wrote would show up there.
    code, err = _main(command, args, monkeypatch, capfd, tmp_path)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith(f"{COMMANDS[command][1]}: error: "), err
    assert names in lines[0], lines[0]
    assert list(tmp_path.iterdir()) == []


def test_every_command_has_bad_cases():
    per = {c: sum(1 for b in BAD if b[0] == c) for c in COMMANDS}
    assert min(per.values()) >= 3, per


def test_the_messages_say_what_is_expected():
    def msg(command, *overrides):
        with pytest.raises(ConfigError) as e:
            schema.check(command, compose_cfg(command, list(overrides)))
        return str(e.value)

    assert msg("train", "seed=abc") == "seed=abc: expected an integer >= 0"
    assert msg("train", "hidden=-5") == "hidden=-5: expected an integer >= 1"
    assert msg("train", "optim.lr=-0.1") == "optim.lr=-0.1: expected a number > 0"
    assert msg("train", "optim.lr=inf") == (
        "optim.lr=inf: expected a finite number > 0, not NaN or inf"
    )
    assert msg("synth", "touch_share=2") == "touch_share=2: expected a number in [0, 1]"
    assert msg("train", "data.holdout=1") == "data.holdout=1: expected a number in [0, 1)"
    assert msg("train", "optim=gd", "optim.name=sgd") == (
        "optim.name=sgd: choose one of gd, cg, lbfgs, adam, adamw"
    )
    assert msg("train", "data.classes=[CAP]").startswith("data.classes=[CAP]: expected a list of")
    assert "two classes" in msg("train", "data.classes=[CAP]")
    assert msg("train", "data=yolo") == "data.root is required: give data.root=..."
    assert msg("deploy", "arm.limits.z=[5,-5]").startswith("arm.limits.z=[5,-5]: expected [min,")


# ---- every valid config passes --------------------------------------------------------------

# The config groups each command composes, and a value a group option needs to be complete.
GROUPS = {
    "train": ["data", "preprocess", "model", "optim", "extractor", "hparams_search"],
    "extract": ["extractor", "workspace"],
    "predict": ["extractor", "workspace"],
    "deploy": ["arm", "extractor", "workspace"],
    "synth": ["look"],
    "bake": ["data"],
    "studio": ["data", "extractor", "arm", "workspace"],
}
NEEDS = {("data", "yolo"): ["data.root=some/dataset"],
         ("+experiment", "teach"): ["data.sets.new.root=some/dataset", "task.init=some/run",
                                    "data.classes=[CAP,RES,DIODE]"]}


def _options():
    for command, groups in GROUPS.items():
        for group in groups:
            for f in sorted((CONFIGS / group).glob("*.yaml")):
                yield command, group, f.stem
    for f in sorted((CONFIGS / "experiment").glob("*.yaml")):  # +experiment=NAME
        yield "train", "+experiment", f.stem


def _runs(command: str) -> list[tuple[str, ...]]:
    """The command's default config and each of its group options (with what it needs)."""
    return [()] + [(f"{g}={o}", *NEEDS.get((g, o), [])) for c, g, o in _options() if c == command]


@pytest.mark.parametrize("command", COMMANDS)
def test_every_default_config_passes(command):
    schema.check(command, compose_cfg(command))


@pytest.mark.parametrize("command, group, option", list(_options()))
def test_every_group_option_passes(command, group, option):
    overrides = (f"{group}={option}", *NEEDS.get((group, option), []))
    schema.check(command, compose_cfg(command, list(overrides)))


@pytest.mark.parametrize("overrides", [
    ["model=cnn", "optim=adam", "preprocess=center", "device=cpu", "dtype=float64"],
    ["data=partscounter", "optim=lbfgs", "extractor=paper", "cache_dir=null", "device=cuda:0"],
    ["hidden=70", "lam=0", "folds=10", "seed=12345", "optim.lr=1e-3", "data.holdout=0.2"],
    ["data.exclude=[1_178,abc]"],  # Hydra reads 1_178 as the number 1178: still an image name
])
def test_valid_training_settings_pass(overrides):
    schema.check("train", compose_cfg("train", overrides))


def test_valid_deploy_settings_pass():
    for o in (["source=0"], ["arm.speed=5000", "threads=0"],  # the planner caps the speed
              ["arm.protocol=acl", "arm.sim.faults.fail_after=3"], ["arm.limits.reach=null"],
              ["arm=uarm", "workspace=partscounter", "extractor=robust", "min_score=0.5"],
              ["arm.settings.grbl.rapid=true", "arm.settings.grbl.setup_lines=[G21]"]):
        schema.check("deploy", compose_cfg("deploy", o))


def test_every_key_of_every_config_file_has_a_rule():
    """A key added to a YAML file gets its rule here too (or is knowingly free)."""

    def keys(table, cfg, prefix=""):
        for k, v in cfg.items():
            rule = table.get(k) if isinstance(table, dict) else None
            if rule is None:
                yield prefix + k
            elif isinstance(rule, schema.Pick):
                yield from keys(rule.options[v[rule.by]], v, f"{prefix}{k}.")
            elif isinstance(rule, schema.ByKey):
                for opt, sub in v.items():
                    yield from keys(rule.options[opt], sub, f"{prefix}{k}.{opt}.")
            elif isinstance(rule, schema.Sets):  # data=mix: each set is a dataset config
                for name, sub in v.items():
                    yield from keys(rule.table, sub, f"{prefix}{k}.{name}.")
            elif isinstance(rule, dict) and isinstance(v, dict):
                yield from keys(rule, v, f"{prefix}{k}.")

    missing = set()
    for command in COMMANDS:
        for o in _runs(command):
            cfg = schema.plain(compose_cfg(command, list(o)))
            missing |= {f"{command}: {k}" for k in keys(schema.COMMANDS[command], cfg)}
    assert not missing, sorted(missing)


def test_every_rule_has_a_key_of_some_config_file():
    """The converse: a rule whose key no config file of its command holds is a setting that
    lives only in code (or a rule left behind when a key went)."""

    def paths(table, cfgs, prefix=""):
        """(rule path, whether some config has it) for every rule of `table`."""
        for k, rule in table.items():
            here = [c[k] for c in cfgs if isinstance(c, dict) and k in c]
            if isinstance(rule, schema.Pick):
                for opt, sub in rule.options.items():
                    chosen = [c for c in here if isinstance(c, dict) and c.get(rule.by) == opt]
                    yield (f"{prefix}{k}[{rule.by}={opt}]", bool(chosen))
                    yield from paths(sub, chosen, f"{prefix}{k}.")
            elif isinstance(rule, schema.ByKey):
                for opt, sub in rule.options.items():
                    subs = [c[opt] for c in here if isinstance(c, dict) and opt in c]
                    yield (f"{prefix}{k}.{opt}", bool(subs))
                    yield from paths(sub, subs, f"{prefix}{k}.{opt}.")
            elif isinstance(rule, schema.Sets):
                subs = [v for c in here if isinstance(c, dict) for v in c.values()]
                yield (f"{prefix}{k}", bool(here))
                yield from paths(rule.table, subs, f"{prefix}{k}.*.")
            elif isinstance(rule, dict):
                yield (f"{prefix}{k}", bool(here))
                yield from paths(rule, here, f"{prefix}{k}.")
            else:
                yield (f"{prefix}{k}", bool(here))

    missing = set()
    for command in COMMANDS:
        cfgs = [schema.plain(compose_cfg(command, list(o))) for o in _runs(command)]
        missing |= {f"{command}: {p}" for p, ok in paths(schema.COMMANDS[command], cfgs)
                    if not ok}
    assert not missing, "\n".join(sorted(missing))


# ---- the real command line ------------------------------------------------------------------

def test_the_real_cli_stops_a_bad_value_before_the_crops_load(tmp_path):
    r = run_module("pickplace.train", "hidden=-5", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr == "train: error: hidden=-5: expected an integer >= 1\n"
    assert r.stdout == "" and list(tmp_path.iterdir()) == []


def test_a_sweep_with_one_bad_job_starts_no_job(tmp_path):
    r = run_module("pickplace.train", "-m", "hidden=25,30,0", "preprocess=resize,center",
                   cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == (
        "train: error: hidden=0: expected an integer >= 1"
    )
    assert list(tmp_path.iterdir()) == []  # no sweep folder, no multirun.yaml


def _composes(monkeypatch) -> list[str]:
    """The config names Hydra composes from here on (each a full load of the config tree)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    names, real = [], ConfigLoaderImpl.load_configuration

    def counted(self, config_name, *args, **kwargs):
        names.append(config_name)
        return real(self, config_name, *args, **kwargs)

    monkeypatch.setattr(ConfigLoaderImpl, "load_configuration", counted)
    return names


def test_a_plain_run_composes_its_config_once(tmp_path, monkeypatch):
    """Hydra's main composes twice and the check before it once more (~0.1 s each): a plain
    run is composed once, checked, then run. The task still sees Hydra's run state."""
    names = _composes(monkeypatch)
    r = run_module("pickplace.train", "hidden=-5", cwd=tmp_path)  # stopped by the check
    assert r.returncode == 2 and names == ["train"], r.stderr
    names.clear()
    r = run_module("pickplace.predict", "weights=nowhere", cwd=tmp_path)  # by the task
    assert r.returncode == 2 and names == ["predict"]
    assert r.stderr == "predict: error: source=IMAGE|FOLDER|YOLO_ROOT is required\n"


def test_a_sweep_or_a_bad_override_goes_through_hydras_main(tmp_path, monkeypatch):
    names = _composes(monkeypatch)
    r = run_module("pickplace.train", "hidden=1,2", cwd=tmp_path)  # a sweep without -m
    assert r.returncode == 2 and "--multirun" in r.stderr and len(names) > 1, r.stderr
    assert len(r.stderr.splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_a_torchrun_rank_but_the_first_checks_as_rank_0_does(tmp_path, monkeypatch):
    """Rank 1 checks the command line it was given (not its scratch folder's), so every rank
    stops on a bad value with rank 0's line; it goes through Hydra's main, as before."""
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "1")
    r = run_module("pickplace.train", "hidden=-5", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr == "train: error: hidden=-5: expected an integer >= 1\n"
    assert list(tmp_path.iterdir()) == []


def test_each_job_checks_again_when_the_first_check_is_skipped(tmp_path):
    """--config-dir adds configs the first check cannot see; the job's own check still stops."""
    extra = tmp_path / "extra"
    extra.mkdir()
    r = run_module("pickplace.export", "--config-dir", str(extra), "opset=3", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == (
        "export: error: opset=3: expected an integer in [7, 20]"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["extra"]


def test_more_folds_than_samples_is_one_line_after_the_data_loads(tmp_path):
    from pickplace.data.synth import SynthConfig, build, write

    cfg = SynthConfig(n_train=6, n_scenes=0, n_scene_objects=0)
    root = write(cfg, build(cfg), tmp_path / "tiny")
    r = run_module("pickplace.train", f"data.root={root}", "folds=10", "progress=false",
                   f"cache_dir={tmp_path}/c", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("train: error: folds=10: only 6 "), r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "run" / "model.pt").exists()


def test_only_the_entry_points_import_the_cli():
    import ast

    entry = {"train.py", "extract.py", "predict.py", "evaluate.py", "export.py", "deploy.py",
             "data/synth/__main__.py", "data/preview.py", "data/gap/__main__.py", "cli.py",
             "calibrate.py", "studio/__main__.py", "data/bake/__main__.py"}
    pkg = ROOT / "pickplace"
    below = []
    for p in sorted(pkg.rglob("*.py")):
        if str(p.relative_to(pkg)) in entry:
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n == "pickplace.cli" for n in names) or (
                isinstance(node, ast.ImportFrom) and node.module == "pickplace"
                and any(a.name == "cli" for a in node.names)
            ):
                below.append(str(p.relative_to(pkg)))
    assert below == []
