"""`python -m pickplace.deploy` end to end on the simulated arm, through its real command line."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import pytest
from omegaconf import OmegaConf

from pickplace.arm import journal as jr
from pickplace.arm.limits import check
from pickplace.arm.planner import Heights, plan
from pickplace.data.synth import SynthConfig, build, write
from pickplace.deploy import limits_from, transform_from
from tests.conftest import ROOT, compose_cfg, run_module, tiny_export

DEMO = ROOT / "checkpoints" / "demo"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """One synthetic scene of 8 separate objects and 2 distractors, and a detections JSONL of its
    ground truth (the distractors labelled OTHER, as the classifier rejects them)."""
    base = tmp_path_factory.mktemp("deploy")
    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=1, n_scene_objects=8,
                      touch_share=0.0, distractors_per_scene=2)
    root = write(cfg, build(cfg), base / "ds")
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    im = meta["images"][0]
    image = root / "images" / "scenes" / im["file"]
    dets = [{"label": o["label"], "score": 1.0, "bbox": o["bbox"], "center_px": o["center_px"],
             "center_cm": o["center_cm"]} for o in im["objects"]]
    jsonl = base / "truth.jsonl"
    jsonl.write_text(json.dumps({"image": str(image), "width": im["width"],
                                 "height": im["height"], "detections": dets}) + "\n")
    n = sum(d["label"] != "OTHER" for d in dets)
    return {"root": root, "image": image, "jsonl": jsonl, "n": n, "base": base}


def deploy(*args, timeout=120):
    return run_module("pickplace.deploy", *args, timeout=timeout)


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_sorts_the_scene_from_detections(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}")
    assert r.returncode == 0, r.stderr
    s = summary(tmp_path)
    assert s["sim_present"] == scene["n"] == 8 and s["sim_right_share"] >= 0.98
    assert "-> bin CAP" in r.stdout and "sim:" in r.stdout
    # The OTHER detections have no bin: left on the table, and the summary says so.
    assert s["left_on_table"] == 2 and s["left_by_label"] == {"OTHER": 2}
    assert s["sim_others"] == 2 and s["sim_others_in_bins"] == 0
    assert "2 left on the table (OTHER 2)" in r.stdout and "2/2 unsorted parts" in r.stdout
    log = (tmp_path / "bytes.log").read_text()
    assert " TX " in log and "$H" in log


def test_acl_sim(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm.protocol=acl",
               "arm.sim.echo=true")
    assert r.returncode == 0, r.stderr
    assert summary(tmp_path)["sim_right_share"] >= 0.98
    assert "SETPVC P1" in (tmp_path / "bytes.log").read_text()


@pytest.mark.skipif(not (DEMO / "model.onnx").is_file(), reason="no checkpoints/demo (make demo)")
def test_sorts_the_scene_with_the_demo_export(scene, tmp_path):
    r = deploy(f"weights={DEMO}", f"source={scene['image']}", f"out={tmp_path}")
    assert r.returncode == 0, r.stderr
    # The demo's MLP with its reject leaves a doubtful part on the table: 7 of the 8 here.
    assert summary(tmp_path)["sim_right_share"] >= 0.85


@pytest.mark.skipif(not (DEMO / "model.onnx").is_file(), reason="no checkpoints/demo (make demo)")
def test_video_source(scene, tmp_path):
    img = cv2.imread(str(scene["image"]))
    video = tmp_path / "cam.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 5,
                        (img.shape[1], img.shape[0]))
    for _ in range(3):
        w.write(img)
    w.release()
    truth = tmp_path / "truth.json"
    meta = json.loads((scene["root"] / "meta" / "scenes.json").read_text())
    truth.write_text(json.dumps({"objects": meta["images"][0]["objects"]}))
    r = deploy(f"weights={DEMO}", f"source={video}", f"out={tmp_path}/o", f"scene={truth}",
               "frames=1")
    assert r.returncode == 0, r.stderr
    assert "#frame0" in r.stdout and summary(tmp_path / "o")["sim_right_share"] >= 0.85



@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """Three synthetic scenes of separate parts, a tiny export trained beside them, and a video
    of the scenes (.mp4 as mp4v, or .avi as MJPG where this OpenCV cannot write mp4v)."""
    base = tmp_path_factory.mktemp("clip")
    cfg = SynthConfig(n_train=40, n_train_other=0, n_scenes=3, n_scene_objects=18,
                      touch_share=0.0, distractors_per_scene=0)
    root = write(cfg, build(cfg), base / "ds")
    tiny_export(root, base)
    scenes = sorted((root / "images" / "scenes").glob("scene_*.jpg"))
    first = cv2.imread(str(scenes[0]))
    for name, fourcc in (("clip.mp4", "mp4v"), ("clip.avi", "MJPG")):
        w = cv2.VideoWriter(str(base / name), cv2.VideoWriter_fourcc(*fourcc), 5,
                            (first.shape[1], first.shape[0]))
        if w.isOpened():
            break
    for p in scenes:
        w.write(cv2.imread(str(p)))
    w.release()
    n = len(json.loads((root / "meta" / "scenes.json").read_text())["images"][0]["objects"])
    return {"video": base / name, "weights": base / "exp", "n_first": n, "n": 18}


def test_a_video_of_synthetic_scenes_sorts_on_the_sim(clip, tmp_path):
    """Issue 10: a video source on arm=sim ended in FileNotFoundError, then ArmFault. Each frame
    is a job on one session; with no ground truth the sim holds no objects, and it says so."""
    r = deploy(f"weights={clip['weights']}", f"source={clip['video']}", f"out={tmp_path}",
               "frames=5")  # more than the video holds: it ends after its three
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    name = str(clip["video"])
    planned = {k: int(re.search(rf"{re.escape(name)}#frame{k}: \d+ detections, (\d+) picks",
                                r.stdout)[1]) for k in range(3)}
    done = {k: int(re.search(rf"{re.escape(name)}#frame{k}: (\d+) picks done", r.stdout)[1])
            for k in range(3)}
    assert done == planned  # every frame sorted, none skipped
    assert f"{name}#frame3: no frame to read: the stream ended" in r.stdout
    assert "#frame4" not in r.stdout
    assert sum(done.values()) >= 0.8 * clip["n"]  # most of the 18 parts found and moved
    assert "no ground truth" in r.stdout
    s = summary(tmp_path)
    assert sum(s["picks_by_label"].values()) == sum(done.values())
    assert s["sim_without_truth"] == 1 and s["sim_present"] == 0
    assert s["sim_right_share"] is None and "sim: no ground truth, not scored" in s["line"]
    state = json.loads((tmp_path / "sim" / "stream.state.json").read_text())
    closes = [c for c in state["commands"] if c.get("line") == "M3 S1000" and c["executed"]]
    assert state["homed"] and len(closes) == sum(done.values())  # the sim saw every grip
    jobs = {e["job"] for e in jr.read(tmp_path / "journal.jsonl") if e["event"] == "pick"}
    assert len(jobs) == 3


def test_a_video_with_its_first_scene_as_ground_truth_is_scored(clip, tmp_path):
    """scene=FILE gives a stream's sim its world: the first frame's parts are sorted and scored."""
    meta = json.loads((clip["weights"].parent / "ds" / "meta" / "scenes.json").read_text())
    truth = tmp_path / "truth.json"
    truth.write_text(json.dumps({"objects": meta["images"][0]["objects"]}))
    r = deploy(f"weights={clip['weights']}", f"source={clip['video']}", f"out={tmp_path}/o",
               f"scene={truth}")  # frames=1: the first scene only
    assert r.returncode == 0, r.stderr
    s = summary(tmp_path / "o")
    assert s["sim_present"] == clip["n_first"] and s["sim_without_truth"] == 0
    state = json.loads((tmp_path / "o" / "sim" / "stream.state.json").read_text())
    assert all(o["where"].startswith("bin:") for o in state["objects"])  # none left on the table
    assert s["sim_right"] >= clip["n_first"] - 2  # a 300-step model: most in the right bin


def test_dry_run_sends_nothing(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}/o", "dry_run=true")
    assert r.returncode == 0, r.stderr
    assert "G4 P0" in r.stdout and "nothing sent" in r.stdout
    assert not (tmp_path / "o").exists()


def test_fault_then_resume(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm.sim.faults.fail_after=45")
    assert r.returncode == 3
    err = [x for x in r.stderr.splitlines() if x.startswith("deploy: fault:")]
    assert len(err) == 1 and "error:20" in err[0] and "resume=true" in err[0]
    assert "stream:" not in r.stdout  # the faulted session is closed and reported once
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "resume=true")
    assert r.returncode == 0, r.stderr
    assert "already done" in r.stdout or "were done before" in r.stdout
    dones = [x["pick"] for x in jr.read(tmp_path / "journal.jsonl") if x.get("state") == "done"]
    assert len(dones) == len(set(dones)) == scene["n"]
    assert summary(tmp_path)["sim_right_share"] >= 0.98



def test_a_fault_while_connecting_is_one_line_and_exit_3(scene, tmp_path):
    """The line goes away during homing: no traceback (it was one), the fault said once."""
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm.sim.faults.disconnect_after=0")
    assert r.returncode == 3 and "Traceback" not in r.stderr
    err = [x for x in r.stderr.splitlines() if x.startswith("deploy: fault:")]
    assert len(err) == 1 and "disconnected" in err[0] and "no pick was started" in err[0]
    assert not (tmp_path / "summary.json").exists()

def test_limits_reject_the_job(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm.limits.y=[60,200]")
    assert r.returncode == 2
    assert "pick p0" in r.stderr and "nothing sent" in r.stderr and len(r.stderr.splitlines()) == 1


def test_real_port_needs_confirmation(scene, tmp_path):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "arm=grbl", "arm.port=loop://")
    assert r.returncode == 2 and "yes=true" in r.stderr


@pytest.mark.parametrize("arm", ["sim", "grbl", "acl", "uarm"])
def test_configs_compose_and_the_workspace_fits(arm):
    cfg = compose_cfg("deploy", [f"arm={arm}"])
    a = OmegaConf.to_container(cfg.arm, resolve=True)
    corners = [{"label": lab, "center_cm": c} for lab in a["bins"]
               for c in ([0, 0], [30, 0], [0, 20], [30, 20], [15, 10])]
    picks, _ = plan(corners, transform_from(a["transform"]), a["bins"],
                    Heights(**a["heights"]), a["speed"], a["speed_cap"])
    check(picks, limits_from(a), a["home"])


def test_real_port_path_over_a_socket(scene, tmp_path):
    """arm=grbl on a URL (here the simulator behind socket://), confirmation skipped by yes=true."""
    import subprocess
    import sys

    sim = subprocess.Popen([sys.executable, "-m", "pickplace.arm.sim", "--protocol", "grbl",
                            "--socket", "0", "--state", str(tmp_path / "st.json")],
                           stdout=subprocess.PIPE, text=True)
    try:
        url = sim.stdout.readline().split()[1]
        r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}/o", "arm=grbl",
                   f"arm.port={url}", "yes=true")
    finally:
        sim.terminate()
        sim.wait(10)
    assert r.returncode == 0, r.stderr
    state = json.loads((tmp_path / "st.json").read_text())
    assert state["homed"] and sum(1 for c in state["commands"] if c.get("line") == "G4 P0") == 8


@pytest.mark.parametrize("bad", ["abc", "0", "1.5"])
def test_a_bad_passes_value_is_one_line_and_nothing_moves(scene, tmp_path, bad):
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", f"passes={bad}")
    assert r.returncode == 2 and "passes=" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "journal.jsonl").exists()  # nothing planned, nothing sent


def test_the_sim_config_is_grbl_with_the_acl_settings_and_a_sim():
    """arm=sim repeats no protocol setting: grbl.yaml's cell, both protocols' settings, `sim`
    and the simulated world (`world`, the point world unless asked)."""
    arm = {a: OmegaConf.to_container(compose_cfg("deploy", [f"arm={a}"]).arm, resolve=True)
           for a in ("sim", "grbl", "acl")}
    sim = arm["sim"]
    assert sim.pop("port") == "sim" and set(sim.pop("sim")) >= {"time_scale", "faults", "physics"}
    assert sim.pop("world") == "point"
    assert sim["settings"].pop("acl") == arm["acl"]["settings"]["acl"]
    del arm["grbl"]["port"]
    assert sim == arm["grbl"]


def _with_angles(scene, path: Path) -> Path:
    """The scene's truth JSONL with each object's true `angle_deg` (as extract now writes it)."""
    meta = json.loads((scene["root"] / "meta" / "scenes.json").read_text())
    angles = [o["angle_deg"] for o in meta["images"][0]["objects"]]
    rec = json.loads(scene["jsonl"].read_text())
    for d, a in zip(rec["detections"], angles, strict=True):
        d["angle_deg"] = a
    path.write_text(json.dumps(rec) + "\n")
    return path


def _tx(out: Path) -> list[str]:
    """What was sent, without the timestamps."""
    return [ln.split(" TX ", 1)[1] for ln in (out / "bytes.log").read_text().splitlines()
            if " TX " in ln]


@pytest.mark.parametrize("protocol", ["grbl", "acl"])
def test_oriented_picks_sort_the_scene(scene, tmp_path, protocol):
    from pickplace.arm.planner import grasp_yaw

    src = _with_angles(scene, tmp_path / "angles.jsonl")
    r = deploy(f"source={src}", f"out={tmp_path}/o", f"arm.protocol={protocol}")
    assert r.returncode == 0, r.stderr
    assert summary(tmp_path / "o")["sim_right_share"] >= 0.98
    a = OmegaConf.to_container(compose_cfg("deploy", []).arm, resolve=True)
    assert a["orient"] is True and a["limits"]["a"] == [-90.0, 90.0]  # the default
    tr = transform_from(a["transform"])
    dets = json.loads(src.read_text())["detections"]
    state = json.loads(next((tmp_path / "o" / "sim").glob("*.state.json")).read_text())
    got = {o["id"]: o.get("yaw") for o in state["objects"] if o["where"].startswith("bin:")}
    assert len(got) == 8
    for oid, yaw in got.items():  # each part was gripped across its own body
        d = dets[int(oid.rsplit("#", 1)[1])]
        assert yaw == pytest.approx(grasp_yaw(d["angle_deg"], tr, (-90.0, 90.0)), abs=0.05)
    word = " A" if protocol == "grbl" else "SETPVC P1 R"
    assert any(word in t for t in _tx(tmp_path / "o"))


def test_orient_false_sends_exactly_the_unoriented_bytes(scene, tmp_path):
    src = _with_angles(scene, tmp_path / "angles.jsonl")
    r = deploy(f"source={src}", f"out={tmp_path}/off", "arm.orient=false")
    assert r.returncode == 0, r.stderr
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}/old")  # no angle_deg at all
    assert r.returncode == 0, r.stderr
    off, old = _tx(tmp_path / "off"), _tx(tmp_path / "old")
    assert off == old and not any(" A" in t for t in off)
    assert summary(tmp_path / "off")["sim_right_share"] >= 0.98


def test_a_yaw_outside_the_wrist_is_refused_before_any_move(scene, tmp_path):
    src = _with_angles(scene, tmp_path / "angles.jsonl")
    r = deploy(f"source={src}", f"out={tmp_path}", "arm.limits.a=[5.0,6.0]",
               "arm.home_yaw=5.0")
    assert r.returncode == 2 and "outside [5.0, 6.0]" in r.stderr, r.stderr
    assert not any(t.startswith("47 31") for t in _tx(tmp_path))  # no "G1" ever left


@pytest.mark.parametrize("protocol", ["grbl", "acl"])
def test_the_physics_world_speaks_the_same_wire_and_sorts_the_scene(scene, tmp_path, protocol):
    """arm.world=physics: exactly the bytes the point world gets, a pybullet cell behind them,
    the parts (of their real sizes) gripped across their bodies and carried to their bins."""
    src = _with_angles(scene, tmp_path / "angles.jsonl")
    outs = {}
    for w in ("point", "physics"):
        outs[w] = tmp_path / w
        r = deploy(f"source={src}", f"out={outs[w]}", f"arm.world={w}",
                   f"arm.protocol={protocol}", timeout=240)
        assert r.returncode == 0, r.stderr
    assert _tx(outs["physics"]) == _tx(outs["point"])
    s = summary(outs["physics"])
    assert s["sim_present"] == scene["n"] and s["sim_right_share"] >= 0.85, s["line"]
    state = json.loads(next((outs["physics"] / "sim").glob("*.state.json")).read_text())
    assert state["world"] == "physics" and state["physics"]["sim_s"] > 20
    from pickplace.arm.sim.bodies import NOMINAL

    sizes = {round(o["shape"]["length"], 3) for o in state["objects"]}
    nominal = {round(v["length"], 3) for v in NOMINAL.values()}
    assert len(sizes - nominal) >= scene["n"]  # each part its own size, from the scene's layout
    grips = [e for e in state["events"] if "grip" in e]
    assert sum(bool(e["held"]) for e in grips) >= 0.85 * scene["n"]
    point = json.loads(next((outs["point"] / "sim").glob("*.state.json")).read_text())
    assert "world" not in point and all("shape" not in o for o in point["objects"])


def test_planner_orient_is_the_issue_s_name_for_arm_orient(scene, tmp_path):
    src = _with_angles(scene, tmp_path / "angles.jsonl")
    for name, flag, arm in (("alias", "planner.orient=false", "arm.orient=true"),
                            ("arm", "planner.orient=null", "arm.orient=false"),
                            ("on", "planner.orient=true", "arm.orient=false")):
        r = deploy(f"source={src}", f"out={tmp_path}/{name}", flag, arm)
        assert r.returncode == 0, r.stderr
    alias, arm, on = (_tx(tmp_path / n) for n in ("alias", "arm", "on"))
    assert alias == arm and not any(" A" in t for t in alias)
    assert any(" A" in t for t in on)
