"""The Cell page's API (studio/cell.py) over a real console (arm/console.py) driving the
simulated controller on a pty: start, pause, resume, abort, home, one controlling tab, a real
port's confirmation, and a stopped job that `deploy resume=true` takes over."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from pickplace.arm import journal as jr
from pickplace.data.synth import SynthConfig, build, write
from pickplace.studio.build import console_from
from pickplace.studio.calibrate import make_calibrate_router
from pickplace.studio.cell import Lease, make_cell_router
from tests.conftest import compose_cfg, run_module


def truth_jsonl(base: Path, n_scenes: int = 2, n_objects: int = 20) -> tuple[Path, int]:
    """Synthetic scenes (`n_objects` parts in all) and a detections JSONL of their ground truth
    (distractors OTHER, as the reject calls them): (the file, the parts with a bin in its first
    scene)."""
    cfg = SynthConfig(n_train=0, n_train_other=0, n_scenes=n_scenes, n_scene_objects=n_objects,
                      touch_share=0.0, distractors_per_scene=1)
    root = write(cfg, build(cfg), base / "ds")
    meta = json.loads((root / "meta" / "scenes.json").read_text())
    lines = []
    for im in meta["images"]:
        dets = [{"label": o["label"], "score": 1.0, "bbox": o["bbox"],
                 "center_px": o["center_px"], "center_cm": o["center_cm"]}
                for o in im["objects"]]
        lines.append(json.dumps({"image": str(root / "images" / "scenes" / im["file"]),
                                 "width": im["width"], "height": im["height"],
                                 "detections": dets}))
    path = base / "truth.jsonl"
    path.write_text("\n".join(lines) + "\n")
    first = meta["images"][0]["objects"]
    return path, sum(o["label"] != "OTHER" for o in first)


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return truth_jsonl(tmp_path_factory.mktemp("cell"))


def client_for(overrides: list[str]):
    cfg = compose_cfg("studio", ["page=cell", *overrides])
    console = console_from(cfg)
    app, lease = FastAPI(), Lease(5.0)
    app.include_router(make_cell_router(console, lease, fps=15.0))
    app.include_router(make_calibrate_router(console, lease, dict(cfg.studio.calibrate),
                                             dict(cfg.studio.handeye)))
    return TestClient(app), console


def until(client, pred, timeout=60.0, who="a"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        s = client.get("/api/cell/state", headers={"X-Cell-Client": who}).json()
        if pred(s):
            return s
        time.sleep(0.05)
    raise AssertionError(f"timed out; last state {s}")


def post(client, what, who="a", **body):
    return client.post(f"/api/cell/{what}", headers={"X-Cell-Client": who}, json=body)


def test_a_job_runs_to_done_and_writes_deploys_run_folder(scenes, tmp_path):
    jsonl, n = scenes
    c, con = client_for([f"source={jsonl}", f"out={tmp_path}"])
    s = c.get("/api/cell/state").json()
    assert s["state"] == "idle" and s["control"] == "nobody" and s["confirm"] is None
    r = post(c, "start")
    assert r.status_code == 200 and r.json()["control"] == "you"
    s = until(c, lambda s: s["state"] in ("done", "fault"))
    assert s["state"] == "done", s["fault"]
    assert s["picks_done"] == s["picks_planned"] == n
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["sim_right"] == summary["sim_present"] == n
    assert sum(s["bins"].values()) == n and s["bins"] == summary["picks_by_label"]
    assert s["latency_ms"] is not None and s["arm"]["homed"] and s["arm"]["gripper"] == "open"
    assert any("done" in line for line in s["journal_tail"])
    # the next Start takes the next still (the cursor moved on)
    assert post(c, "start").status_code == 200
    s = until(c, lambda s: s["state"] in ("done", "fault"))
    assert s["state"] == "done" and s["job"].endswith("scene_001.jpg")


@pytest.mark.alone  # timed against a moving arm: steadiest alone on the machine
@pytest.mark.parametrize("protocol", ["grbl", "acl"])
def test_abort_stops_mid_move_and_deploy_resumes_the_journal(scenes, tmp_path, protocol):
    jsonl, n = scenes
    out = tmp_path / "run"
    c, con = client_for([f"source={jsonl}", f"out={out}", "arm.sim.time_scale=0.1",
                         f"arm.protocol={protocol}"])
    post(c, "start")
    until(c, lambda s: s["picks_done"] >= 1 and s["arm"]["in_flight"] is not None)
    t = time.monotonic()
    r = post(c, "abort", who="someone-else")  # anyone may abort
    assert r.status_code == 200 and r.json()["aborted"] is True
    s = until(c, lambda s: s["state"] == "fault", timeout=5)
    assert time.monotonic() - t < 2.0  # the protocol's stop, not the end of the move
    assert s["fault"] == "aborted by the operator" and "resume=true" in s["resume"]
    recs = jr.read(out / "journal.jsonl")
    assert any(r.get("event") == "fault" and r["reason"] == "aborted by the operator"
               for r in recs)
    done = {p for (_, p), st in jr.furthest(recs).items() if st == "done"}
    unknown = jr.unknown_picks(recs)
    assert len(done) == s["picks_done"] >= 1 and len(unknown) <= 1
    assert len(done) + len(unknown) < n  # it stopped before the end
    log = (out / "bytes.log").read_text()
    assert ("TX 21" in log and "TX 18" in log) if protocol == "grbl" else "'A\\r'" in log
    # deploy takes the run folder over: the picks done are not repeated, the unknown one is not
    # replayed from the old plan, the rest are sorted
    r = run_module("pickplace.deploy", f"source={jsonl}", f"out={out}", "resume=true",
                   f"arm.protocol={protocol}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("already done (journal); not repeated") == len(done)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["unknown_outcome"] == len(unknown)
    assert summary["sim_right"] >= summary["sim_present"] - len(unknown)


@pytest.mark.alone  # timed against a moving arm: steadiest alone on the machine
def test_pause_and_one_tab_controls_the_others_may_only_abort(tmp_path):
    jsonl, _ = truth_jsonl(tmp_path, 1, 6)  # few parts: the resumed run below is short
    c, con = client_for([f"source={jsonl}", f"out={tmp_path}", "arm.sim.time_scale=0.05"])
    assert post(c, "start", who="a").status_code == 200
    until(c, lambda s: s["picks_planned"] > 0)
    assert c.get("/api/cell/state", headers={"X-Cell-Client": "b"}).json()["control"] == "another"
    r = post(c, "pause", who="b")
    assert r.status_code == 409 and r.json()["error"] == "controlled by another tab"
    assert post(c, "start", who="b").status_code == 409
    assert post(c, "pause", who="a").status_code == 200  # the move in flight ends, then it holds
    held = until(c, lambda s: s["state"] == "paused")
    time.sleep(0.5)
    s = c.get("/api/cell/state").json()
    assert s["picks_done"] == held["picks_done"] and s["arm"]["in_flight"] is None
    assert post(c, "pause", who="a").status_code == 409  # already held
    r = c.post("/api/cell/pause")  # no id: refused, never a crash
    assert r.status_code == 409 and "X-Cell-Client" in r.json()["error"]
    assert post(c, "abort", who="b").json()["aborted"] is True
    until(c, lambda s: s["state"] == "fault", who="a")
    unknown = jr.unknown_picks(jr.read(tmp_path / "journal.jsonl"))
    # after a fault the next Start resumes the journal: the picks done are not repeated, and one
    # of unknown outcome is never replayed from the old plan (yes= stays the user's)
    assert post(c, "start", who="a").status_code == 200
    s = until(c, lambda s: s["state"] in ("done", "fault"))
    assert s["state"] == "done", s["fault"]
    assert s["summary"]["unknown_outcome"] == len(unknown) <= 1
    assert s["summary"]["unknown_replayed"] == 0
    after = jr.furthest(jr.read(tmp_path / "journal.jsonl"))
    assert all(after[k] != "done" for k in unknown)


def test_a_real_port_is_confirmed_on_the_page_and_a_bad_one_is_said(scenes, tmp_path):
    jsonl, _ = scenes
    c, con = client_for([f"source={jsonl}", f"out={tmp_path / 'run'}", "arm=grbl",
                         "arm.port=socket://127.0.0.1:9"])
    s = c.get("/api/cell/state").json()
    assert s["confirm"] == "about to home and move the arm on socket://127.0.0.1:9"
    for what in ("cell/start", "cell/home", "handeye/open"):
        r = c.post(f"/api/{what}", headers={"X-Cell-Client": "a"}, json={})
        assert r.status_code == 409 and r.json()["confirm"] == s["confirm"]
    assert c.get("/api/cell/state").json()["state"] == "idle"
    assert not (tmp_path / "run").exists()  # nothing was sent, nothing written
    assert post(c, "start", confirm=True).status_code == 200
    s = until(c, lambda s: s["state"] == "fault")
    assert s["fault"].startswith("arm.port=socket://127.0.0.1:9: cannot open it")


def test_home_on_the_sim(scenes, tmp_path):
    jsonl, _ = scenes
    c, con = client_for([f"source={jsonl}", f"out={tmp_path}"])
    assert post(c, "home").status_code == 200
    s = until(c, lambda s: s["state"] in ("done", "fault"))
    assert s["state"] == "done", s["fault"]
    assert "$H" in (tmp_path / "bytes.log").read_text()


def test_the_live_view_draws_the_look(scenes, tmp_path):
    import cv2
    import numpy as np

    jsonl, _ = scenes
    c, con = client_for([f"source={jsonl}", f"out={tmp_path}"])
    jpg = c.get("/api/cell/frame.jpg")
    assert jpg.headers["content-type"] == "image/jpeg"
    img = cv2.imdecode(np.frombuffer(jpg.content, np.uint8), cv2.IMREAD_COLOR).astype(int)
    rec = json.loads(jsonl.read_text().splitlines()[0])
    raw = cv2.imread(rec["image"])
    k = 800 / raw.shape[1]
    plain = cv2.resize(raw, (800, round(raw.shape[0] * k)), interpolation=cv2.INTER_AREA)
    assert img.shape == plain.shape
    assert img[:20].mean() < 60 < plain[:20].mean()  # the state strip along the top
    # the JSONL's detections are drawn before the job: each box's left edge, in its class's colour
    for d in rec["detections"]:
        x, y, w, h = (round(v * k) for v in d["bbox"])
        edge = img[y + 2:y + h - 2, x].mean(axis=0)
        assert np.abs(edge - plain[y + 2:y + h - 2, x].mean(axis=0)).sum() > 40, d


def test_bad_settings_are_one_line(tmp_path, scenes):
    jsonl, _ = scenes
    r = run_module("pickplace.studio", "page=cell", "port=0")
    assert r.returncode == 2 and "page=cell needs source=" in r.stderr
    r = run_module("pickplace.studio", "page=cell", "port=0", f"source={tmp_path}/none.jpg",
                   "weights=" + str(tmp_path))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = run_module("pickplace.studio", "page=cell", "port=0", f"source={tmp_path}")
    assert r.returncode == 2 and "no images" in r.stderr and len(r.stderr.splitlines()) == 1


def test_with_no_model_start_says_so_and_nothing_runs(scenes, tmp_path):
    jsonl, _ = scenes
    still = json.loads(jsonl.read_text().splitlines()[0])["image"]
    c, con = client_for([f"source={still}", f"out={tmp_path / 'run'}"])
    r = post(c, "start")
    assert r.status_code == 409 and "no model to sort with" in r.json()["error"]
    assert c.get("/api/cell/state").json()["state"] == "idle" and not (tmp_path / "run").exists()


def test_a_video_plays_live_with_its_detections_and_a_job_takes_its_newest_frame(tmp_path):
    import cv2

    from tests.conftest import untrained_exports

    jsonl, _ = truth_jsonl(tmp_path, 2, 16)
    images = [json.loads(line)["image"] for line in jsonl.read_text().splitlines()]
    first = cv2.imread(images[0])
    video = tmp_path / "clip.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10,
                        (first.shape[1], first.shape[0]))
    for k in range(20):  # two seconds: one scene, then the other
        w.write(cv2.imread(images[k // 10]))
    w.release()
    mlp = untrained_exports(tmp_path / "exports")["mlp"]  # its extractor finds the parts' blobs
    c, con = client_for([f"source={video}", f"weights={mlp}", f"out={tmp_path / 'run'}"])
    seen = set()
    end = time.monotonic() + 10
    while time.monotonic() < end and not (len(seen) > 1 and con.view()["dets"]):
        seen.add(con.feed.n)
        time.sleep(0.05)
    assert len(seen) > 1 and con.view()["dets"]  # the video plays, detected while idle
    assert post(c, "start").status_code == 200
    s = until(c, lambda s: s["state"] in ("done", "fault"))
    assert s["state"] == "done", s["fault"]
    assert s["job"] == f"{video}#frame0" and s["picks_planned"] > 0
    con.feed.stop.set()


def test_with_a_token_every_cell_call_needs_it(scenes, tmp_path):
    from pickplace.studio.app import make_app

    jsonl, _ = scenes
    cfg = compose_cfg("studio", ["page=cell", f"source={jsonl}", f"out={tmp_path}"])
    console = console_from(cfg)
    lease = Lease(5.0)
    app = make_app(None, "s3cret", [make_cell_router(console, lease),
                                    make_calibrate_router(console, lease,
                                                          dict(cfg.studio.calibrate),
                                                          dict(cfg.studio.handeye))])
    c = TestClient(app)
    for path in ("/api/cell/state", "/api/cell/frame.jpg", "/api/handeye", "/cell",
                 "/calibrate", "/api/pages"):
        assert c.get(path).status_code == 401, path
    assert c.post("/api/cell/abort").status_code == 401
    assert c.post("/api/cell/start", headers={"X-Cell-Client": "a"}).status_code == 401
    ok = c.get("/api/cell/state", headers={"Authorization": "Bearer s3cret"})
    assert ok.status_code == 200 and ok.json()["state"] == "idle"
    assert c.get("/api/pages?token=s3cret").json() == {"pages": ["cell", "calibrate"]}
    assert not (tmp_path / "journal.jsonl").exists()  # nothing ran
