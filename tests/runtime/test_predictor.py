"""The deployed workspace (pickplace/runtime/): a calibration file in predict's and deploy's
settings, over the export's workspace, and the scale the learned detector resizes by."""

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from pickplace.errors import UserError
from pickplace.runtime.detector import frame_px_per_cm
from pickplace.runtime.load import _over
from pickplace.runtime.predictor import Predictor, workspace_from
from pickplace.vision.calibration import detect_markers, fit_calibration
from tests.conftest import compose_cfg
from tests.vision.test_calibration import DOTS_CM, FRAME, MARKER_CM, SIZE_CM, tilted_sheet

EXPORT_WS = {"px_per_cm": 37.8, "size_cm": None, "corners_px": None}  # as export.py writes it


class _Bundle:
    meta = {"workspace": EXPORT_WS}


@pytest.fixture(scope="module")
def cal_file(tmp_path_factory):
    bgr, _ = tilted_sheet()
    cal = fit_calibration(detect_markers(bgr, "aruco_4x4_50"), FRAME, SIZE_CM, MARKER_CM)
    path = tmp_path_factory.mktemp("cal") / "c.json"
    path.write_text(json.dumps(cal.to_dict()))
    return cal, path


def test_a_lone_calibration_key_adds_to_the_exports_workspace(cal_file):
    cal, path = cal_file
    assert _over(_Bundle, None) is None  # no workspace settings: the export's, as before
    assert _over(_Bundle, {"calibration": None}) == {**EXPORT_WS, "calibration": None}
    ws = workspace_from(_over(_Bundle, {"calibration": str(path)}))
    assert ws.calibration is not None and ws.calibration.path == str(path)
    assert ws.px_per_cm == pytest.approx(cal.px_per_cm) and abs(ws.px_per_cm - 37.8) > 5
    group = {"px_per_cm": 40.0, "size_cm": None, "corners_px": None, "calibration": None}
    assert _over(_Bundle, group) == group  # workspace=NAME replaces the export's


def test_the_learned_detector_resizes_by_the_calibrations_scale(cal_file):
    cal, path = cal_file
    ws = workspace_from({**EXPORT_WS, "calibration": str(path)})
    assert frame_px_per_cm(ws, (720, 1280, 3)) == pytest.approx(cal.px_per_cm)
    assert frame_px_per_cm(workspace_from(EXPORT_WS), (720, 1280, 3)) == 37.8


def test_a_missing_calibration_file_is_one_line(tmp_path):
    with pytest.raises(UserError, match="workspace.calibration=.*nope.json: no such file"):
        workspace_from({**EXPORT_WS, "calibration": str(tmp_path / "nope.json")})


class _Classifier:
    """A stand-in classify export: the paper's extractor, every crop CAP."""

    classes = ["CAP", "RES"]
    size = 20
    meta = {"workspace": EXPORT_WS, "preprocess": {"method": "resize", "size": 20},
            "classes": classes,
            "extractor": OmegaConf.to_container(compose_cfg("extract").extractor)}

    def probs(self, crops: np.ndarray) -> np.ndarray:
        return np.tile([0.9, 0.1], (len(crops), 1))


def test_the_pipeline_warms_at_the_calibrations_size_and_gives_the_dots_cm(cal_file):
    cal, path = cal_file
    pred = Predictor(_Classifier(), workspace=_over(_Classifier, {"calibration": str(path)}))
    pred.warm()  # a 64 x 64 warm-up frame would be refused: not the calibrated size
    bgr, _ = tilted_sheet()
    got = np.array([d["center_cm"] for d in pred.frame(bgr)])
    assert max(np.linalg.norm(got - d, axis=1).min() for d in DOTS_CM) < 0.2
