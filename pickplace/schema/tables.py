"""The schema's tables: one per config group (configs/<group>/) and one per command."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pickplace.schema.rules import (
    COUNT,
    NONNEG,
    POSITIVE,
    SHARE,
    Bool,
    ByKey,
    Each,
    Float,
    Int,
    Labelled,
    Out,
    Pick,
    Seq,
    Sets,
    Table,
    Text,
    choice,
    pair,
    show,
    xy,
)

# ---- config groups (configs/<group>/*.yaml) -------------------------------------------------

WORKSPACE: Table = {
    "px_per_cm": POSITIVE,
    "size_cm": Seq(POSITIVE, n=2, null=True),  # [w, h]
    "corners_px": Seq(xy(), n=4, null=True),  # TL, TR, BR, BL
    "calibration": Text(null=True, hint="a calibration file from pickplace.calibrate"),
}

PAPER: Table = {
    "name": choice("paper"),
    "canny_input": choice("binary", "gray"),
    "canny": choice("matlab", "fast"),
    "sigma": POSITIVE,
    "dilate": Seq(COUNT, n=2),  # [rows, cols] of the rectangle
    "min_area_px": Int(0),
    "max_area_frac": Float(gt=0, hi=1),
    "gray_weights": choice("matlab", "paper"),
}

ROBUST: Table = {
    "name": choice("robust"),
    "work_scale": Float(gt=0, hi=1),
    "workspace": choice("auto", "full", "none"),
    "workspace_rel": SHARE,
    "workspace_margin_cm": NONNEG,
    "workspace_close_cm": NONNEG,
    "workspace_full_share": SHARE,
    "foreground": choice("contrast", "edges", "both"),
    "background_cm": POSITIVE,
    "dark_rel": SHARE,
    "core_dark_rel": SHARE,  # <= dark_rel: no cores
    "core_reach_cm": NONNEG,
    "chroma_above": Float(),  # <= 0: colour off
    "edge_close_cm": NONNEG,
    "lead_open_cm": NONNEG,
    "join_cm": NONNEG,
    "split": choice("dents", "necks", "none"),
    "split_min_area_cm2": NONNEG,
    "split_dent_cm": NONNEG,
    "split_waist_cm": NONNEG,
    "split_solidity": SHARE,
    "split_lone_solidity": NONNEG,  # >= 1: always cut
    "split_one_body_cm2": NONNEG,
    "split_neck": SHARE,
    "split_min_radius_cm": NONNEG,
    "min_area_cm2": NONNEG,
    "max_area_cm2": POSITIVE,
    "min_side_cm": NONNEG,
    "max_side_cm": POSITIVE,
    "max_aspect": Float(),  # <= 0: off
    "reopen": Float(),  # <= 1: off
    "reject_edge": Bool(),
}

EXTRACTOR = Pick("name", {"paper": PAPER, "robust": ROBUST})

DATASET: Table = {  # one dataset (configs/data/*.yaml but mix.yaml)
    "name": Text(),
    "root": Text(hint="a dataset root folder"),
    "split": Text(),
    "scene_split": Text(),
    "classes": Seq(Text(hint="a class name"), min_n=2, unique=True,
                   why="a classifier needs two classes or more"),
    "crops": choice("both", "extractor", "labels"),
    "px_per_cm": POSITIVE,
    "group_by": choice("none", "run"),
    "run_gap_s": NONNEG,
    "holdout": Float(0, lt=1),
    "exclude": Seq(Text(numbers=True, hint="image names")),
    "negatives": Bool(),
    "exhaustive": Labelled(),  # its classes must be data.classes: a cross check below
    "label_pad": pair(NONNEG),  # training label boxes grown by U(min, max) x size a side
    "audit": Text(null=True, hint="an audit file from pickplace.studio"),
}
# A mix (configs/data/mix.yaml) states name and classes and lists its datasets, each checked as one.
DATA: Table = {**DATASET, "sets": Sets(DATASET, what="dataset (data.sets.<name>)")}

PREPROCESS = Pick("method", {
    m: {"method": choice(m), "size": COUNT} for m in ("resize", "center")
})

MODEL = Pick("name", {
    "mlp": {"name": choice("mlp"), "init": choice("ex4", "torch")},
    "cnn": {"name": choice("cnn"), "channels": Seq(COUNT, n=2)},
    "heatnet": {"name": choice("heatnet"), "px_per_cm": POSITIVE, "channels": Seq(COUNT, n=4),
                "blocks": Int(0), "other": Bool()},
})

OPTIM = Pick("name", {
    "gd": {"name": choice("gd"), "lr": POSITIVE, "iters": COUNT, "passes": COUNT},
    "cg": {"name": choice("cg"), "iters": COUNT, "passes": COUNT},
    "lbfgs": {"name": choice("lbfgs"), "iters": COUNT, "passes": COUNT, "history": COUNT,
              "line_search": COUNT},
    "adam": {"name": choice("adam"), "lr": POSITIVE, "epochs": COUNT, "batch_size": COUNT,
             "passes": COUNT},
    "adamw": {"name": choice("adamw"), "lr": POSITIVE, "weight_decay": NONNEG, "steps": COUNT,
              "warmup": Int(0), "batch": COUNT},
})

TASK = Pick("name", {
    "classify": {"name": choice("classify")},
    "detect": {
        "name": choice("detect"), "holdout": Float(0, lt=1, null=True),
        "crop": Int(32),  # and a multiple of 16: _detect_crop
        "threshold": Float(gt=0, lt=1), "val_every": COUNT, "amp": Bool(),
        "peak_spread": Float(gt=0, hi=2), "init_seed": Int(0, null=True),
        "init": Text(null=True, hint="a task=detect run folder or its model.pt"),
        "init_new": choice("other", "fresh"),
        "loss_weights": {k: NONNEG for k in ("heat", "offset", "size", "angle")},
        "augment": {"scale": Float(1, 3), "object_crop_p": SHARE, "white_balance": Float(0, lt=1),
                    "brightness": Float(0, lt=1), "contrast": Float(0, lt=1), "blur_p": SHARE,
                    "blur_sigma": Float(0.3, 10), "noise": NONNEG},
    },
})

MARGIN = POSITIVE  # a wait for motion may take this many times the estimated time
PROTOCOL_SETTINGS: Mapping[str, Table] = {
    "grbl": {
        "grip_close": Text(), "grip_open": Text(), "grip_dwell_s": NONNEG,
        "home_command": Text(), "setup_lines": Seq(Text()), "rapid": Bool(),
        "reply_s": POSITIVE, "home_s": POSITIVE, "startup_s": POSITIVE, "motion_margin": MARGIN,
    },
    "acl": {
        "prompt_re": Text(regex=True), "prompt_token": Text(), "done_re": Text(regex=True),
        "error_re": Text(regex=True), "point": Text(), "max_speed": POSITIVE,
        "grip_waits": Bool(), "reply_s": POSITIVE, "home_min": POSITIVE, "startup_s": POSITIVE,
        "motion_margin": MARGIN,
    },
    "uarm": {
        "home_pose": xy(3), "grip_close": Text(), "grip_open": Text(), "moving_query": Text(),
        "moving_re": Text(regex=True), "abort_line": Text(), "grip_dwell_s": NONNEG,
        "reply_s": POSITIVE, "home_s": POSITIVE, "startup_s": POSITIVE, "motion_margin": MARGIN,
    },
}

FAULT = Int(0, null=True)  # the N+1-th command gets the fault; null: none
ARM: Table = {
    "protocol": choice(*PROTOCOL_SETTINGS),
    "port": Text(hint="sim, a device path or a URL"),
    "baud": COUNT,
    "parity": choice("none", "even", "odd"),
    "query_retries": Int(0),
    "settings": ByKey(PROTOCOL_SETTINGS),
    "home": xy(3),
    "limits": {"x": pair(), "y": pair(), "z": pair(), "reach": pair(NONNEG, null=True),
               "a": pair(null=True)},  # wrist yaw, degrees; null: no wrist
    "transform": {
        "offset": xy(),
        "rotation_deg": Float(),
        "scale": POSITIVE,
        "mirror": Bool(),
        "points_ws_cm": Seq(xy(), null=True),
        "points_arm": Seq(xy(), null=True),
        "file": Text(null=True, hint="an arm transform file from the studio's hand-eye page"),
    },
    "bins": Each(xy(3)),
    "heights": {k: Float() for k in ("travel_z", "approach_z", "pick_z", "lift_z")},
    "speed": POSITIVE,
    "speed_cap": POSITIVE,
    "slow_share": Float(gt=0, hi=1),
    "orient": Bool(),  # grip across the body (angle_deg); false: today's fixed yaw
    "home_yaw": Float(),  # the wrist's yaw at home and for every place, degrees
    "carry_yaw": choice("grip", "home"),  # when the wrist turns back to home_yaw (planner)
    "world": choice("point", "physics"),  # the simulated controller's world (arm=sim)
    "sim": {
        "transport": choice("pty", "socket"),
        "time_scale": NONNEG,
        "homing_s": NONNEG,
        "grip_radius": POSITIVE,
        "bin_radius": POSITIVE,
        "grip_z_tol": POSITIVE,
        "max_feed": POSITIVE,
        "echo": Bool(),
        "physics": {
            "hz": Float(gt=0), "clear_z": Float(), "table_friction": NONNEG, "rolling": NONNEG,
            "wrist_deg_s": POSITIVE, "accel": POSITIVE, "iters": Int(1), "arm_base": xy(),
            "tool_mm": POSITIVE,
            "moved_mm": POSITIVE, "ik_samples": Int(0),
            "jaws": {"opening": POSITIVE, "pad_w": POSITIVE, "pad_t": POSITIVE,
                     "pad_h": POSITIVE, "tip": NONNEG, "squeeze": POSITIVE,
                     "close_speed": POSITIVE, "friction": NONNEG, "torsion": NONNEG,
                     "press": POSITIVE},
        },
        "faults": {k: FAULT for k in ("fail_after", "alarm_after", "garbage_after",
                                       "silent_after", "disconnect_after")},
    },
}

# ---- commands (configs/<command>.yaml) ------------------------------------------------------

PATH = Text(hint="a path")
MAYBE = Text(null=True, hint="a path or a name")  # null: not given (the command says if required)
# What a command writes, and how (pickplace/atomic.py cannot_write): checked before any work.
OUT_FILE = Out(kind="file")  # one file, written beside itself and renamed
OUT_DIR = Out(kind="folder")  # files written inside this folder
OUT_SWAP = Out(kind="swap")  # a folder built beside itself and swapped in whole
SEED = Int(0)
# Either look's: which kinds are which class, and a draw by kind (the generator checks the kinds)
PART_CLASSES: Table = {
    "classes": Each(Seq(Text(hint="a part kind"), min_n=1, unique=True), null=True),
    "kinds": Each(NONNEG, null=True),
}
LOOK_PAPER: Table = {
    "name": choice("paper"),
    "size_spread": Float(0, lt=1),
    "lead_len_cm": pair(NONNEG),
    "lead_w_cm": NONNEG,
    "blue_resistor_share": SHARE,
    "shadow": SHARE,
    "lighting": SHARE,
    "noise": pair(NONNEG),
    "blur": pair(NONNEG),
    "jpeg_quality": pair(Int(1, 100)),
    **PART_CLASSES,
    "tilt_deg": Float(0, 30),
}

LOOK_TRAY: Table = {
    "name": choice("tray"),
    "image_px": Seq(Int(64), n=2),
    "scale_px_per_cm": pair(POSITIVE),
    "tilt_deg": Float(0, 30),
    "size_spread": Float(0, lt=1),
    "lead_len_cm": pair(NONNEG),
    "lead_w_cm": NONNEG,
    "lead_kink_deg": Float(0, 90),
    "blue_resistor_share": SHARE,
    "resistor_saturation": pair(NONNEG),
    "cap_kinds": Seq(SHARE, n=3),  # sums to 1: checked by TrayLook.validate
    "train_objects": pair(Int(0)),
    "pile_depth": pair(NONNEG),
    "desk_wood_share": SHARE,
    "desk_clutter_share": SHARE,
    "tray_cm": pair(POSITIVE),
    "tray_rim_cm": pair(NONNEG),
    "scratches": pair(Int(0)),
    "reflections": pair(Int(0)),
    "hand_share": SHARE,
    "fingers": pair(Int(0)),
    "shadow": pair(SHARE),
    "shadow_offset_px": pair(NONNEG),
    "shadow_blur_px": pair(NONNEG),
    "white_balance": pair(POSITIVE),
    "exposure": pair(POSITIVE),
    "vignette": SHARE,
    "focus_blur": pair(POSITIVE),
    "motion_blur_share": SHARE,
    "motion_blur_px": pair(NONNEG),
    "noise": pair(NONNEG),
    "shot_noise": NONNEG,
    "jpeg_quality": pair(Int(1, 100)),
    **PART_CLASSES,
}

THREADS = Int(0)  # onnxruntime threads; 0: onnxruntime picks
# The ArUco dictionaries pickplace/vision/calibration.py knows (not imported: it loads OpenCV).
MARKERS = choice(*(f"aruco_{g}_{n}" for g in ("4x4", "5x5", "6x6", "7x7")
                   for n in (50, 100, 250, 1000)))
REJECT = {"enabled": Bool(), "threshold": Float(0, 1, null=True)}

# configs/cell/default.yaml: what deploy and the studio's Cell page share
CELL: Table = {
    "split": MAYBE, "classifier": MAYBE,
    "source": Text(null=True, numbers=True, hint="a path or a camera index"),
    "frames": COUNT,
    "passes": COUNT,
    "min_score": SHARE,
    "dry_run": Bool(), "resume": Bool(), "yes": Bool(), "record": Bool(),
    "planner": {"orient": Bool(null=True)},  # an alias of arm.orient
    "reject": REJECT,
    "out": OUT_DIR,
    "scene": MAYBE,
}

COMMANDS: Mapping[str, Table] = {
    "train": {
        "task": TASK, "data": DATA, "preprocess": PREPROCESS, "model": MODEL, "optim": OPTIM,
        "extractor": EXTRACTOR,
        "hidden": COUNT,
        "lam": NONNEG,
        "folds": Int(2),  # and at most the samples: checked when the crops are loaded
        "seed": SEED,
        "final_model": Bool(),
        "device": Text(pattern=r"auto|cpu|cuda(:\d+)?|mps", hint="auto, cpu, cuda or cuda:N"),
        "dtype": choice("float32", "float64"),
        "log_every": COUNT,
        "batch_sweep": Bool(),
        "cache_dir": Out(kind="folder", null=True, hint="a folder"),
        "progress": Bool(),
        "reject": {"precision": Float(gt=0, hi=1)},
    },
    "synth": {
        "out": OUT_SWAP,
        "seed": SEED,
        "n_train": COUNT,  # the README: counts >= 1 (0 left split 'train' OTHER parts only)
        "n_scenes": Int(0),
        "n_scene_objects": Int(0),
        "touch_share": SHARE,
        "distractors_per_scene": Int(0),
        "n_train_other": Int(0),  # single OTHER parts in split 'train': what "neither" looks like
        "workspace_cm": Seq(POSITIVE, n=2),
        "train_size_cm": Seq(POSITIVE, n=2),
        "gap_cm": NONNEG,
        "px_per_cm": POSITIVE,
        "look": Pick("name", {"paper": LOOK_PAPER, "tray": LOOK_TRAY}),
        "markers": Bool(),
        "marker_cm": POSITIVE,
    },
    "extract": {
        "extractor": EXTRACTOR, "workspace": WORKSPACE,
        "source": MAYBE, "split": MAYBE, "only": MAYBE,
        "out": Out(kind="file", siblings=(("save_images", "_images"), ("debug", "_debug"))),
        "save_images": Bool(), "debug": Bool(), "debug_image": Int(0),
    },
    "predict": {
        "extractor": EXTRACTOR, "workspace": WORKSPACE,
        "weights": MAYBE, "source": MAYBE, "split": MAYBE, "only": MAYBE, "audit": MAYBE,
        "detector": choice("auto", "pipeline", "labels", "learned"), "classifier": MAYBE,
        "out": Out(kind="file", siblings=(("save_images", "_images"),)),
        "save_images": Bool(), "threads": THREADS, "reject": REJECT,
    },
    "evaluate": {
        "predictions": MAYBE, "source": MAYBE, "split": MAYBE, "only": MAYBE, "audit": MAYBE,
        "out": Out(kind="folder", null=True, beside=("predictions", "_eval")),
        "classes": Seq(Text(hint="a class name"), min_n=1, unique=True),
        "partial": choice("none", "prefix", "auto"),
        "labelled_classes": Each(Seq(Text()), null=True),
        "pr_thresholds": Seq(SHARE, min_n=1),  # the precision-recall table's rows
        "montage": Bool(),
    },
    "export": {
        "run": MAYBE, "out": OUT_SWAP,
        "opset": Int(7, 20),  # the range of torch's TorchScript-based ONNX exporter
    },
    "deploy": {"arm": ARM, "extractor": EXTRACTOR, "workspace": WORKSPACE, "weights": MAYBE,
               "threads": THREADS, **CELL},
    "calibrate": {
        "source": Text(null=True, numbers=True, hint="an image path or a camera index"),
        "markers": MARKERS,
        "marker_cm": POSITIVE,
        "workspace": {"size_cm": Seq(POSITIVE, n=2)},
        "out": OUT_FILE,
        "print": Out(null=True, pattern=r".+\.(pdf|png|PDF|PNG)",
                     hint="a file to write, FILE.pdf or FILE.png"),
        "paper": choice("a4", "letter"),
    },
    "preview": {
        "root": PATH, "out": OUT_DIR, "scene": Int(0),
        "stages": Seq(choice("paper", "robust")),
    },
    "bake": {"data": DATA, "out": OUT_SWAP},  # a dataset with its audit, as a YOLO copy
    "gap": {
        "synth": PATH, "synth_splits": Seq(Text(hint="a split name"), null=True),
        "real": Text(null=True, hint="a path"),  # null: off
        "real_splits": Seq(Text(hint="a split name"), null=True),
        "real_exclude": Seq(Text(numbers=True, hint="image names")),
        "classes": Seq(Text(hint="a class name"), min_n=1, unique=True),
        "n": COUNT, "cols": COUNT, "cell": Int(16), "margin": NONNEG, "seed": SEED, "out": OUT_DIR,
    },
    "studio": {
        "data": DATA, "extractor": EXTRACTOR,
        "host": Text(numbers=True, hint="an address to listen on"),
        "port": Int(0, 65535),
        "weights": MAYBE, "threads": THREADS,
        "page": choice("frames", "editor", "review", "capture", "cell", "calibrate"),
        "arm": ARM, "workspace": WORKSPACE, **CELL,  # the Cell page's (configs/cell/default.yaml)
        "studio": {"audit": OUT_FILE, "token": Text(null=True, numbers=True, hint="a secret"),
                   "cell": {"fps": Float(1, 60), "lease_s": POSITIVE, "tail": COUNT},
                   "calibrate": {"markers": MARKERS, "marker_cm": POSITIVE,
                                 "size_cm": Seq(POSITIVE, n=2), "out": OUT_FILE},
                   "handeye": {"out": OUT_FILE, "steps": Seq(POSITIVE, min_n=1)},
                   "proposals": Text(null=True, hint="a proposals file"),
                   "review": {"confidence": Float(0, 1), "support": Float(0, 1),
                              "iou": Float(hi=1, gt=0)}},
    },
}


# ---- checks across keys ---------------------------------------------------------------------

def _at(cfg: Mapping, key: str) -> Any:
    for part in key.split("."):
        if not isinstance(cfg, Mapping) or part not in cfg:
            return None
        cfg = cfg[part]
    return cfg


def _not_above(small: str, big: str) -> Callable[[Mapping], tuple[str, str] | None]:
    def rule(c: Mapping):
        a, b = _at(c, small), _at(c, big)
        if a is not None and b is not None and a > b:
            return small, f"must not exceed {big}={show(b)}"
        return None

    return rule


def _cnn_size(c: Mapping):
    if _at(c, "model.name") == "cnn" and (_at(c, "preprocess.size") or 4) < 4:
        return "preprocess.size", "expected an integer >= 4 with model=cnn (two 2x2 poolings)"
    return None


def _detect_crop(c: Mapping):
    if _at(c, "task.name") == "detect" and (_at(c, "task.crop") or 16) % 16:
        return "task.crop", "expected a multiple of 16 (heatnet halves its input four times)"
    return None


def _one_per_scene(c: Mapping):
    if c.get("n_scenes") and c.get("n_scene_objects", 0) < c["n_scenes"]:
        return "n_scene_objects", f"need at least one per scene (n_scenes={c['n_scenes']})"
    return None


def _datasets(c: Mapping) -> list[tuple[str, Mapping]]:
    """(key, config) of each dataset trained on: `data`, or each set of a mix."""
    sets = _at(c, "data.sets")
    if isinstance(sets, Mapping):
        return [(f"data.sets.{k}", v) for k, v in sets.items() if isinstance(v, Mapping)]
    data = _at(c, "data")
    return [("data", data)] if isinstance(data, Mapping) else []


def _exhaustive_classes(c: Mapping):
    for key, d in _datasets(c):
        rule, classes = d.get("exhaustive"), d.get("classes") or []
        if isinstance(rule, Mapping):
            for k, v in rule.items():
                bad = [x for x in v if x not in classes]
                if bad:
                    return (f"{key}.exhaustive.{k}",
                            f"{bad[0]!r} is not one of {key}.classes {classes}")
    return None


def _mix_classes(c: Mapping):
    """A mix trains one classifier: each of its sets lists the mix's classes, in its order."""
    classes = _at(c, "data.classes")
    for key, d in _datasets(c):
        if key != "data" and d.get("classes") != classes:
            return f"{key}.classes", f"must equal data.classes {show(classes)} (one order)"
    return None


_ROBUST_ORDER = [_not_above(f"extractor.min_{k}", f"extractor.max_{k}")
                 for k in ("area_cm2", "side_cm")]
def _markers_fit(c: Mapping):
    size, m = _at(c, "workspace.size_cm"), c.get("marker_cm")
    if isinstance(size, list) and m is not None and 2 * m > min(size):
        return "marker_cm", (f"four markers must fit in workspace.size_cm={show(size)} "
                             "(at most half the shorter side)")
    return None


def _synth_markers_fit(c: Mapping):
    size, m = c.get("workspace_cm"), c.get("marker_cm")
    if c.get("markers") and isinstance(size, list) and m is not None and 2 * m > min(size):
        return "marker_cm", (f"four markers must fit in workspace_cm={show(size)} "
                             "(at most half the shorter side)")
    return None


CROSS: Mapping[str, list[Callable[[Mapping], tuple[str, str] | None]]] = {
    "train": [_cnn_size, _detect_crop, _exhaustive_classes, _mix_classes, *_ROBUST_ORDER],
    "synth": [_one_per_scene, _synth_markers_fit],
    "extract": _ROBUST_ORDER,
    "predict": _ROBUST_ORDER,
    "deploy": _ROBUST_ORDER,  # arm.speed above arm.speed_cap is valid: the planner caps it
    "calibrate": [_markers_fit],
}
