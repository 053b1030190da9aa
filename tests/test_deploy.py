"""`python -m pickplace.deploy` end to end on the simulated arm, through its real command line."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest
from omegaconf import OmegaConf

from pickplace.arm import journal as jr
from pickplace.arm.layout import limits_from, transform_from
from pickplace.arm.limits import check
from pickplace.arm.planner import Heights, plan
from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import ROOT, built_once, compose_cfg, run_module, tiny_export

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


def _bins_hold_the_picks(out: Path) -> dict:
    """The summary, once each bin is checked to hold no more than the picks sent to it (a pick
    of a false detection grips nothing) and most picks to have carried a part."""
    s = summary(out)
    (state,) = (out / "sim").glob("*.state.json")
    counts = json.loads(state.read_text())["counts"]
    binned = {k.removeprefix("bin:"): v for k, v in counts.items() if k.startswith("bin:")}
    picks = s["picks_by_label"]
    assert set(binned) <= set(picks) and all(binned[k] <= picks[k] for k in binned)
    assert sum(binned.values()) >= 0.75 * sum(picks.values())
    return s


def test_sorts_the_scene_with_a_small_trained_export(scene, small_export, tmp_path):
    """A real model in CI (the demo's recipe, small): image, model, plan, the sim's bins; each
    bin holds only parts sent to it, and the 8 parts and 2 distractors are all accounted for."""
    r = deploy(f"weights={small_export}", f"source={scene['image']}", f"out={tmp_path}")
    assert r.returncode == 0, r.stderr
    s = _bins_hold_the_picks(tmp_path)
    assert s["sim_present"] == scene["n"] == 8 and sum(s["picks_by_label"].values()) >= 4
    assert s["sim_others"] == 2 and s["sim_right"] <= sum(s["picks_by_label"].values())


def test_video_source(scene, small_export, tmp_path):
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
    r = deploy(f"weights={small_export}", f"source={video}", f"out={tmp_path}/o",
               f"scene={truth}", "frames=1")
    assert r.returncode == 0, r.stderr
    assert "#frame0" in r.stdout
    s = _bins_hold_the_picks(tmp_path / "o")  # one session for the stream: its one state file
    assert s["sim_present"] == scene["n"] and sum(s["picks_by_label"].values()) >= 4



def _build_clip(base: Path) -> None:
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


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """Three synthetic scenes of separate parts, a tiny export trained beside them, and a video
    of the scenes (.mp4 as mp4v, or .avi as MJPG where this OpenCV cannot write mp4v): built
    once for every worker and both parts of `make test` (conftest.built_once); tests only read
    it."""
    base = built_once(tmp_path_factory, "clip", _build_clip)
    video = next(base / n for n in ("clip.mp4", "clip.avi")
                 if (base / n).is_file() and (base / n).stat().st_size)
    meta = json.loads((base / "ds" / "meta" / "scenes.json").read_text())
    return {"video": video, "weights": base / "exp", "n_first": len(meta["images"][0]["objects"]),
            "n": 18}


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
    faulted = jr.unknown_picks(jr.read(tmp_path / "journal.jsonl"))
    assert len(faulted) == 1  # the pick in flight: sent, never done
    (job, pick), = faulted
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "resume=true")
    assert r.returncode == 0, r.stderr
    assert "already done" in r.stdout or "were done before" in r.stdout
    # Its outcome is unknown: said, and not replayed from the old plan (no camera here).
    said = [x for x in r.stdout.splitlines() if x.startswith("deploy: resume: pick")]
    assert len(said) == 1 and f"pick {pick} (" in said[0] and job in said[0]
    assert f"{pick} of unknown outcome left out" in r.stdout
    recs = jr.read(tmp_path / "journal.jsonl")
    dones = [x["pick"] for x in recs if x.get("state") == "done"]
    assert len(dones) == len(set(dones)) == scene["n"] - 1 and pick not in dones
    assert sum(x.get("pick") == pick and x["event"] == "pick" and x.get("state") == "sent"
               for x in recs) == 1  # sent once, by the faulted run
    s = summary(tmp_path)
    assert s["unknown_left_out"] == 1 and "1 pick of unknown outcome left out" in s["line"]
    # yes=true replays it, and says so: every pick done once.
    r = deploy(f"source={scene['jsonl']}", f"out={tmp_path}", "resume=true", "yes=true")
    assert r.returncode == 0, r.stderr
    assert f"replaying {pick} of unknown outcome from the old plan (yes=true)" in r.stdout
    dones = [x["pick"] for x in jr.read(tmp_path / "journal.jsonl") if x.get("state") == "done"]
    assert len(dones) == len(set(dones)) == scene["n"]
    s = summary(tmp_path)
    assert s["unknown_replayed"] == 1 and s["sim_right_share"] >= 0.98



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


# --- a user's mistake leaves the run folder as it was; unreadable frames are skipped ---------


def _files(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` by relative name, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def bad(scene, clip, tmp_path_factory):
    """A finished run's folder, and the wrong inputs a user can give deploy."""
    base = tmp_path_factory.mktemp("bad")
    ran = base / "ran"
    r = deploy(f"source={scene['jsonl']}", f"out={ran}")
    assert r.returncode == 0, r.stderr
    (base / "notjson.json").write_text("objects: [1, 2]\n")
    (base / "noobjects.json").write_text(json.dumps({"images": []}))
    corrupt = base / "corrupt.jpg"
    corrupt.write_bytes(scene["image"].read_bytes()[:5000])  # cut off: no end-of-image marker
    (base / "folder").mkdir()
    (base / "folder" / "a.jpg").write_bytes(b"not a jpeg")
    (base / "folder" / "b.jpg").write_bytes(corrupt.read_bytes())
    rec = json.loads(scene["jsonl"].read_text())
    for d in rec["detections"]:  # what extract writes: found, not classified
        d["label"] = d["score"] = None
    (base / "extract.jsonl").write_text(json.dumps(rec) + "\n")
    return {"ran": ran, "base": base, "jsonl": scene["jsonl"], "image": scene["image"],
            "weights": clip["weights"]}


# (the arguments, what the one error line says); {b}: the fixture's folder, {j}: the truth
# JSONL, {w}: an export, {i}: a good scene image
MISTAKES = {
    "scene-missing": (["source={j}", "scene={b}/missing.json"],
                      "scene={b}/missing.json: no such file"),
    "scene-not-json": (["source={j}", "scene={b}/notjson.json"],
                       "scene={b}/notjson.json: not a scene file (not JSON: "),
    "scene-no-objects": (["source={j}", "scene={b}/noobjects.json"],
                         'scene={b}/noobjects.json: not a scene file (no "objects" list)'),
    "scene-resume": (["source={j}", "scene={b}/notjson.json", "resume=true"],
                     "scene={b}/notjson.json: not a scene file"),
    "port": (["source={j}", "arm=grbl", "arm.port=/dev/nonexistent", "yes=true"],
             "arm.port=/dev/nonexistent: cannot open it ("),
    "port-resume": (["source={j}", "arm=grbl", "arm.port=/dev/nonexistent", "yes=true",
                     "resume=true"], "arm.port=/dev/nonexistent: cannot open it ("),
    "unlabelled": (["source={b}/extract.jsonl"],
                   "source={b}/extract.jsonl: its detections have no labels (an extract "
                   "output?): classify them with predict first"),
    "corrupt-image": (["weights={w}", "source={b}/corrupt.jpg"],
                      "{b}/corrupt.jpg: cannot decode image (truncated JPEG"),
    "no-readable-image": (["weights={w}", "source={b}/folder"],
                          "source={b}/folder: none of its 2 images could be read"),
    "source-missing": (["weights={w}", "source={b}/missing.jpg"],
                       "source={b}/missing.jpg: no such file or folder"),
    "weights-missing": (["weights={b}/none", "source={i}"], "{b}/none/pickplace.json: missing"),
}


@pytest.mark.parametrize("case", list(MISTAKES))
def test_a_mistake_is_one_line_and_leaves_the_run_folder_as_it_was(bad, tmp_path, case):
    """Issue 20 (4): the journal was rotated and an empty one left, bytes.log and sim/ written.
    Now each is one line, exit 2, and the folder byte for byte what it was."""
    out = tmp_path / "ran"
    shutil.copytree(bad["ran"], out)
    before = _files(out)
    assert "journal.jsonl" in before and "summary.json" in before
    args, says = MISTAKES[case]
    f = {"b": bad["base"], "j": bad["jsonl"], "w": bad["weights"], "i": bad["image"]}
    r = deploy(*(a.format(**f) for a in args), f"out={out}")
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [r.stderr.strip()] and "Traceback" not in r.stderr
    assert r.stderr.startswith("deploy: error: " + says.format(**f)), r.stderr
    assert _files(out) == before


@pytest.mark.parametrize("case", ["scene-not-json", "port", "corrupt-image"])
def test_a_mistake_creates_no_run_folder(bad, tmp_path, case):
    args, _ = MISTAKES[case]
    f = {"b": bad["base"], "j": bad["jsonl"], "w": bad["weights"], "i": bad["image"]}
    r = deploy(*(a.format(**f) for a in args), f"out={tmp_path}/new")
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
    assert not (tmp_path / "new").exists()


def test_a_corrupt_image_in_a_folder_is_skipped_and_the_rest_sorted(bad, scene, tmp_path):
    """Issue 20 (2): deploy sorted the first scene and stopped at the corrupt one, exit 2,
    no summary. Now: one line for it, every other image sorted, the summary says which."""
    src = tmp_path / "scenes"
    src.mkdir()
    for name in ("a.jpg", "c.jpg"):
        (src / name).write_bytes(scene["image"].read_bytes())
    (src / "b.jpg").write_bytes((bad["base"] / "corrupt.jpg").read_bytes())
    r = deploy(f"weights={bad['weights']}", f"source={src}", f"out={tmp_path}/o", "scene=null")
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == [f"deploy: skipped {src / 'b.jpg'}: cannot decode image "
                                     "(truncated JPEG: no end-of-image marker)"]
    done = {n: int(k) for n, k in re.findall(r"scenes/(\w\.jpg): (\d+) picks done", r.stdout)}
    assert set(done) == {"a.jpg", "c.jpg"} and min(done.values()) > 0
    s = summary(tmp_path / "o")
    assert s["skipped"] == [str(src / "b.jpg")]
    assert f"1 frame skipped, unreadable: {src / 'b.jpg'}" in s["line"]
    assert sum(s["picks_by_label"].values()) == sum(done.values())


# --- a killed deploy: no controller left, no pick of unknown outcome replayed ---------------


def _controllers(tag: str) -> list[int]:
    """Live simulated controller processes whose command line holds `tag`."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if b"pickplace.arm.sim" in argv and any(tag.encode() in a for a in argv) and state != "Z":
            pids.append(int(d.name))
    return pids


def _kill_mid_pick(out: Path, *args: str, tries: int = 3) -> None:
    """Run deploy with the sim slowed down and SIGKILL it once a pick after the first one done
    has closed the jaws on its part (its release still to come); then wait for its controller.
    On a loaded machine the kill can land after that pick let go: then the run is made again
    (the state every caller needs is one pick of unknown outcome whose jaws may hold a part)."""
    for _ in range(tries):
        _kill_once(out, *args)
        unknown = jr.unknown_picks(jr.read(out / "journal.jsonl"))
        if len(unknown) == 1 and next(iter(unknown.values())).get("may_hold"):
            return
        shutil.rmtree(out)
    raise AssertionError(f"no kill in {tries} tries caught a pick holding its part")


def _kill_once(out: Path, *args: str) -> None:
    p = subprocess.Popen([sys.executable, "-m", "pickplace.deploy", *args, f"out={out}",
                          "arm.sim.time_scale=0.05"], cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 90
        while time.monotonic() < end and p.poll() is None:
            recs = jr.read(out / "journal.jsonl")
            done = {x["pick"] for x in recs if x.get("state") == "done"}
            if done and any(x.get("event") == "cmd" and x["state"] == "ok"
                            and x["line"].startswith("M3") and x.get("pick") not in done
                            for x in recs):
                break
            time.sleep(0.01)
        assert p.poll() is None, "deploy ended before a pick could be caught in flight"
        assert _controllers(str(out)), "no simulated controller running mid-pick"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    end = time.monotonic() + 5
    while _controllers(str(out)) and time.monotonic() < end:
        time.sleep(0.05)
    assert not _controllers(str(out)), "the simulated controller outlived its killed deploy"


def _sent(records: list[dict]) -> list[str]:
    return [x["line"] for x in records if x.get("event") == "cmd" and x["state"] == "sent"
            and not x["line"].startswith("<")]  # real-time bytes (grbl's reset) are no lines


def _lines(state: dict) -> list[str]:
    return [c["line"] for c in state["commands"] if "n" in c]


@pytest.fixture(scope="module")
def three(scene, tmp_path_factory):
    """Three parts of the scene: its truth as a scene= file and as detections (a small table,
    so that the physics world's steps stay few)."""
    base = tmp_path_factory.mktemp("three")
    rec = json.loads(scene["jsonl"].read_text())
    meta = json.loads((scene["root"] / "meta" / "scenes.json").read_text())
    keep = [k for k, d in enumerate(rec["detections"]) if d["label"] != "OTHER"][:3]
    truth = base / "truth.json"
    truth.write_text(json.dumps({"objects": [meta["images"][0]["objects"][k] for k in keep]}))
    rec["detections"] = [rec["detections"][k] for k in keep]
    (base / "three.jsonl").write_text(json.dumps(rec) + "\n")
    return {"jsonl": base / "three.jsonl", "scene": truth}


@pytest.mark.alone  # killed mid-pick on a timer: steadiest alone on the machine
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs Linux /proc")
@pytest.mark.parametrize("world,transport", [("point", "pty"), ("physics", "socket")])
def test_a_killed_deploy_leaves_no_controller_and_resume_replays_nothing_unknown(
        three, tmp_path, world, transport):
    """Issue 20 (7): the controller outlived a kill -9 of deploy, and resume=true replayed the
    pick in flight from the old plan. Now the controller ends with its parent (both worlds,
    both transports), and resume says that pick's outcome is unknown and leaves it out."""
    out = tmp_path / "o"
    arm = [f"source={three['jsonl']}", f"scene={three['scene']}", f"arm.world={world}",
           f"arm.sim.transport={transport}"]
    _kill_mid_pick(out, *arm)
    before = jr.read(out / "journal.jsonl")
    unknown = jr.unknown_picks(before)
    assert len(unknown) == 1
    (job, pick), u = next(iter(unknown.items()))
    stale = [x["line"] for x in before if x.get("pick") == pick and x.get("event") == "cmd"
             and x["state"] == "sent"]
    state_file = next((out / "sim").glob("*.state.json"))
    kept = _lines(json.loads(state_file.read_text()))
    # the controller wrote its state on the way out: all it got, which is what the journal
    # says was sent, but for a last line the kill may have caught between journal and wire
    sent = _sent(before)
    assert kept == sent[:len(kept)] and len(sent) - len(kept) <= 1

    r = deploy(f"out={out}", *arm, "resume=true", timeout=240)
    assert r.returncode == 0, r.stderr
    said = [x for x in r.stdout.splitlines() if x.startswith("deploy: resume: pick")]
    assert len(said) == 1 and f"pick {pick} ({u['label']}) of job {job}" in said[0], r.stdout
    after = jr.read(out / "journal.jsonl")[len(before):]
    assert not any(x.get("job") == job and x.get("pick") == pick for x in after)
    got = _lines(json.loads(state_file.read_text()))[len(kept):]
    assert got == _sent(after)  # the controller got what the journal says, nothing else
    assert stale[1] not in got  # the stale pick's approach to its part never went out again
    s = summary(out)
    assert s["unknown_outcome"] == s["unknown_left_out"] == 1
    assert "1 pick of unknown outcome left out" in s["line"]
    # The jaws had closed on that part: before anything else the resume opens them over its
    # bin (the place half, not its grip again), so the part is not dropped on the next target.
    assert f"the jaws may still hold {pick}'s part ({u['label']})" in r.stdout
    jaws = [x for x in after if x.get("job") == f"{job}#jaws" and x.get("state") == "done"]
    assert [x["pick"] for x in jaws] == [f"{pick}-jaws"] and jaws[0]["bin"] == u["bin"]
    first = next(k for k, x in enumerate(after) if x.get("state") == "planned")
    assert after[first]["job"] == f"{job}#jaws"  # nothing was planned or sent before it
    fin = json.loads(state_file.read_text())
    assert [o["where"] for o in fin["objects"]] == [f"bin:{o['label']}" for o in fin["objects"]]


@pytest.mark.alone  # killed mid-pick on a timer: steadiest alone on the machine
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs Linux /proc")
def test_resume_looks_again_with_the_sim_camera_and_plans_from_that(scene, clip, tmp_path):
    """A synthetic still with weights: the sim camera shows the table as the killed run left
    it, and the resumed run plans from that look; the old plan is not run at all."""
    out = tmp_path / "o"
    args = [f"weights={clip['weights']}", f"source={scene['image']}"]
    _kill_mid_pick(out, *args)
    before = jr.read(out / "journal.jsonl")
    unknown = jr.unknown_picks(before)
    assert len(unknown) == 1
    (job, pick), = unknown
    state_file = next((out / "sim").glob("*.state.json"))
    kept = _lines(json.loads(state_file.read_text()))
    r = deploy(*args, f"out={out}", "resume=true")
    assert r.returncode == 0, r.stderr
    assert f"{scene['image']}: resume: looking again at the " in r.stdout
    after = jr.read(out / "journal.jsonl")[len(before):]
    plans = [x for x in after if x.get("state") == "planned"]
    assert [x["job"] for x in plans[:1]] == [f"{job}#jaws"]  # first the held part to its bin
    assert len(plans) > 1 and plans[1]["image"] == f"{scene['image']}#resume"
    assert not any(x.get("job") == job for x in after)  # the old frame's plan never ran again
    assert _lines(json.loads(state_file.read_text()))[len(kept):] == _sent(after)
    assert summary(out)["unknown_left_out"] == 1
