"""Extractor configs mirror the settings dataclasses, and the factory builds from them."""

import dataclasses

import numpy as np
import pytest
import yaml

from pickplace.cli import CONFIG_DIR
from pickplace.vision.extractors import make_extractor
from pickplace.vision.paper import PaperConfig
from pickplace.vision.robust import RobustConfig


@pytest.mark.parametrize("name, cls", [("paper", PaperConfig), ("robust", RobustConfig)])
def test_config_file_lists_every_setting_at_its_default(name, cls):
    y = yaml.safe_load(open(f"{CONFIG_DIR}/extractor/{name}.yaml"))
    assert y.pop("name") == name
    defaults = {k: list(v) if isinstance(v, tuple) else v
                for k, v in dataclasses.asdict(cls()).items()}
    assert y.keys() == defaults.keys()
    for k, v in defaults.items():
        assert y[k] == (pytest.approx(v) if isinstance(v, float) else v), k


def test_factory_round_trips_settings_and_rejects_unknown_ones():
    ex = make_extractor({"name": "robust", "lead_open_cm": 0.2}, px_per_cm=40)
    assert ex.config.lead_open_cm == 0.2 and ex.px_per_cm == 40
    again = make_extractor(ex.settings(), 40)
    assert again.config == ex.config
    with pytest.raises(ValueError, match="unknown extractor setting"):
        make_extractor({"name": "paper", "sigma2": 1})
    with pytest.raises(ValueError, match="choose one of"):
        make_extractor({"name": "yolo"})
    img = np.full((80, 120, 3), 245, np.uint8)
    assert make_extractor({"name": "paper"})(img) == []
