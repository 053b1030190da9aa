"""One source per setting: each default lives in configs/, each range in pickplace/schema/, and
the code's settings classes hold exactly the keys their config file has (no default of their
own, no key the file lacks). A new setting is a key in its file, its rule, and its field."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest
import yaml

from pickplace import CONFIG_DIR
from pickplace.arm.protocols import NAMES, make_protocol
from pickplace.arm.sim.gripper import Jaws
from pickplace.arm.sim.settings import physics_settings, sim_arm, world_settings
from pickplace.arm.sim.world import SETTINGS, World
from pickplace.vision.paper import PaperConfig
from pickplace.vision.robust.config import RobustConfig
from tests.conftest import compose_cfg

CONFIGS = Path(CONFIG_DIR)


def _yaml(*parts: str) -> dict:
    return yaml.safe_load((CONFIGS.joinpath(*parts)).read_text())


@pytest.mark.parametrize(("cls", "name"), [(RobustConfig, "robust"), (PaperConfig, "paper")])
def test_an_extractor_class_has_its_files_keys_and_its_values(cls, name):
    file = {k: v for k, v in _yaml("extractor", f"{name}.yaml").items() if k != "name"}
    got = dataclasses.asdict(cls())
    assert set(got) == set(file)
    assert got == {k: tuple(v) if isinstance(v, list) else v for k, v in file.items()}


def test_an_extractor_class_takes_its_range_from_the_schema():
    says = r"extractor.work_scale=1.5: expected a number in \(0, 1\]"  # as the command line
    with pytest.raises(ValueError, match=says):
        RobustConfig(work_scale=1.5)


@pytest.mark.parametrize("name", NAMES)
def test_a_protocol_keeps_no_default_and_takes_every_key_of_its_file(name):
    cls = type(make_protocol(name))
    params = {p.name: p for p in inspect.signature(cls.__init__).parameters.values()
              if p.name != "self"}
    assert all(p.default is inspect.Parameter.empty for p in params.values())
    assert set(params) == set(_yaml("arm", "settings", f"{name}.yaml"))
    # the config deploy composes holds the same file for arm=<name>
    composed = compose_cfg("deploy", [f"arm={name}"]).arm.settings[name]
    assert set(composed) == set(params)


def test_the_simulator_keeps_no_default_of_its_own():
    jaws = _yaml("arm", "sim.yaml")["sim"]["physics"]["jaws"]
    assert {f.name for f in dataclasses.fields(Jaws)} == set(jaws)
    assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(Jaws))
    required = {f.name for f in dataclasses.fields(World) if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING}
    assert required == set(SETTINGS) == set(world_settings(sim_arm()))
    assert physics_settings() == sim_arm()["sim"]["physics"]
    with pytest.raises(ValueError, match="unknown physics setting"):
        physics_settings({"gravity": 1.0})


def test_the_cells_options_and_the_sims_arm_keep_no_default_of_the_configs():
    """Options' fields that configs/cell/default.yaml holds, and the kinematics' base and tool
    (configs/arm/sim.yaml's physics), come from the composed config only."""
    from pickplace.arm.cell import Options
    from pickplace.arm.sim.kinematics import Arm

    fields = {f.name: f for f in dataclasses.fields(Options)}
    held = set(_yaml("cell", "default.yaml")) & set(fields)
    assert held >= {"out", "passes", "min_score", "dry_run", "resume", "yes", "scene", "record"}
    assert [n for n in held if fields[n].default is not dataclasses.MISSING] == []
    arm = inspect.signature(Arm).parameters
    assert {"arm_base", "tool_mm"} <= set(_yaml("arm", "sim.yaml")["sim"]["physics"])
    assert [arm[k].default for k in ("base_mm", "tool_mm")] == [inspect.Parameter.empty] * 2


def test_an_extractor_class_takes_numpy_numbers_as_a_sweep_computes_them():
    import numpy as np

    cfg = RobustConfig(min_area_cm2=np.float32(0.06), reject_edge=np.bool_(True))
    assert cfg.reject_edge and PaperConfig(min_area_px=np.int64(100)).min_area_px == 100
    with pytest.raises(ValueError, match="work_scale"):
        RobustConfig(work_scale=np.float64(2.0))
