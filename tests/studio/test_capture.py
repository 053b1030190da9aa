"""The studio's Capture page (pickplace/studio/capture.py): frames of a real video file (written
with OpenCV from synthetic tray scenes) into a real synthetic dataset, through the real app under
TestClient, and the page in a real browser against a real server.

The video: 15 frames at 5 fps, frame i the tray scene i % 3 darkened by 1.5 % x i, so every
frame differs from every other and each part's centre is the scene meta's."""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import threading
import time
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from pickplace.data.audit import read_audit
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.synth.tray import TrayLook
from pickplace.studio.app import make_app
from pickplace.studio.capture import make_capture_router
from pickplace.studio.dataset import ReviewRule, StudioData
from pickplace.studio.proposals import extractor_proposals
from pickplace.vision.extractors import make_extractor
from pickplace.vision.image import read_image

RULE = ReviewRule(confidence=0.5, support=0.2, iou=0.3)  # configs/studio.yaml's
FPS, N_FRAMES, N_SCENES = 5.0, 15, 3
NAME = re.compile(r"capture_(\d{8}T\d{6})_(\d{3})\.jpg")
PROPOSE = extractor_proposals(make_extractor({"name": "robust"}))


@pytest.fixture(scope="module")
def stock(tmp_path_factory):
    """A small tray dataset, a video of its scenes, and that video's frames as OpenCV reads
    them back (what a capture sees) with each frame's part centres."""
    base = tmp_path_factory.mktemp("capture")
    cfg = SynthConfig(n_train=1, n_train_other=0, n_scenes=N_SCENES, n_scene_objects=9,
                      touch_share=0.0, distractors_per_scene=0,
                      look=TrayLook(hand_share=0.0, motion_blur_share=0.0))
    ds = write(cfg, build(cfg), base / "ds")
    meta = json.loads((ds / "meta" / "scenes.json").read_text())["images"]
    scenes = [read_image(ds / "images" / "scenes" / m["file"]) for m in meta]
    h, w = scenes[0].shape[:2]
    video = base / "tray.avi"
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (w, h))
    assert out.isOpened()
    for i in range(N_FRAMES):
        out.write(np.clip(scenes[i % N_SCENES] * (1 - 0.015 * i), 0, 255).astype(np.uint8))
    out.release()
    cap = cv2.VideoCapture(str(video))
    seen = []
    while (got := cap.read())[0]:
        seen.append(got[1])
    cap.release()
    assert len(seen) == N_FRAMES
    centres = [[o["center_px"] for o in meta[i % N_SCENES]["objects"]] for i in range(N_FRAMES)]
    return ds, video, seen, centres


@pytest.fixture
def studio(stock, tmp_path):
    """A fresh copy of the dataset served with the capture router: (client, root, audit)."""
    ds = shutil.copytree(stock[0], tmp_path / "ds")
    audit = tmp_path / "audit.json"
    data = StudioData(ds, audit, "all", PROPOSE, RULE)
    app = make_app(data)
    app.include_router(make_capture_router(data))
    return TestClient(app), ds, audit


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(np.int16) - b.astype(np.int16)).mean())


def _stamp(t: datetime) -> str:
    return f"{t:%Y%m%dT%H%M%S}"


def test_count_frames_at_the_videos_times_go_into_the_split(studio, stock):
    c, ds, audit = studio
    _, video, seen, _ = stock
    before = _tree(ds)
    t0 = datetime.now(UTC)
    r = c.post("/api/capture", json={"source": str(video), "split": "bench", "count": 3,
                                     "every": 1.0, "label": None})
    t1 = datetime.now(UTC)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["left_unread"] == 0 and len(d["captured"]) == 3
    names = [x["name"] for x in d["captured"]]
    assert sorted(p.name for p in (ds / "images" / "bench").iterdir()) == names
    for k, (x, name) in enumerate(zip(d["captured"], names, strict=True)):
        m = NAME.fullmatch(name)
        assert m and int(m.group(2)) == k and _stamp(t0) <= m.group(1) <= _stamp(t1), name
        assert x["split"] == "bench" and x["boxes"] == 0 and x["proposals"] > 0
        got = read_image(ds / "images" / "bench" / name)
        diffs = [_diff(got, f) for f in seen]
        # frame 5k is at k s: the saved frame is it (within JPEG error), and no other
        assert diffs[5 * k] < 2.0 and int(np.argmin(diffs)) == 5 * k, diffs
    after = _tree(ds)
    assert {k: v for k, v in after.items() if not k.startswith("images/bench/")} == before
    assert not audit.exists()  # no label: nothing to say about the frames' boxes
    listed = {(f["split"], f["name"]) for f in c.get("/api/frames").json()["frames"]}
    assert {("bench", n) for n in names} <= listed
    assert c.get(f"/image/bench/{names[0]}").content == (ds / "images" / "bench" /
                                                        names[0]).read_bytes()


def test_every_part_here_is_res_puts_the_proposals_as_res_boxes_in_the_audit(studio, stock):
    c, ds, audit = studio
    _, video, seen, centres = stock
    r = c.post("/api/capture", json={"source": str(video), "split": "train", "count": 2,
                                     "every": 0.4, "label": "RES", "who": "tester"})
    assert r.status_code == 200, r.text
    got = r.json()["captured"]
    a = read_audit(audit)
    assert sorted(a) == sorted(f"train/{x['name']}" for x in got)
    for k, x in enumerate(got):
        i = 2 * k  # 0.4 s at 5 fps
        img = read_image(ds / "images" / "train" / x["name"])
        assert int(np.argmin([_diff(img, f) for f in seen])) == i
        fa = a[f"train/{x['name']}"]
        props = PROPOSE(img)  # the proposer on the frame as saved
        assert [b.bbox for b in fa.boxes] == [tuple(float(v) for v in p["bbox"]) for p in props]
        assert {(b.label, b.source, b.checked) for b in fa.boxes} == {("RES", "proposal", False)}
        assert fa.exhaustive == ("RES",) and fa.who == "tester"
        assert (fa.width, fa.height) == (img.shape[1], img.shape[0])
        assert x["boxes"] == len(fa.boxes) == len(props)
        for cx, cy in centres[i]:  # every part of the video frame lies in a box
            assert any(bx <= cx <= bx + bw and by <= cy <= by + bh
                       for bx, by, bw, bh in (b.bbox for b in fa.boxes)), (cx, cy)
        f = c.get(f"/api/frames/train/{x['name']}").json()
        assert f["reviewed"] and {b["label"] for b in f["boxes"]} == {"RES"}
        assert f["proposals"] and {p["label"] for p in f["proposals"]} == {"RES"}
        assert f["items"] == []  # taught: the proposals agree with the boxes
    listed = {f["name"]: f for f in c.get("/api/frames").json()["frames"]}
    assert listed[got[0]["name"]]["boxes"] == {"RES": got[0]["boxes"]}
    assert listed[got[0]["name"]]["exhaustive"] == ["RES"]


def _bad_cases(stock_root_yaml: str, missing: str):
    good = {"source": "VIDEO", "split": "train", "count": 2, "every": 1.0}
    return [
        ({**good, "source": missing}, f"source={missing}: cannot open"),
        ({**good, "source": stock_root_yaml}, f"source={stock_root_yaml}: cannot open"),
        ({**good, "source": "7"}, "source=7: cannot open"),  # no camera 7 here
        ({**good, "split": "../images"}, "split='../images': expected letters"),
        ({**good, "split": "a/b"}, "split='a/b'"),
        ({**good, "split": ""}, "split=''"),
        ({**good, "label": "LED"}, "label='LED': not a class of ds (CAP, RES, OTHER)"),
        ({**good, "count": 0}, "count=0: expected a whole number 1..1000"),
        ({**good, "count": 1001}, "count=1001"),
        ({**good, "count": "3"}, "count='3'"),
        ({**good, "count": True}, "count=True"),
        ({**good, "every": 0}, "every=0: expected seconds > 0"),
        ({**good, "every": -1.5}, "every=-1.5"),
        ({**good, "every": "fast"}, "every='fast'"),
        ({**good, "colour": "red"}, "unknown field(s): colour"),
        ([1, 2], "expected a JSON object"),
    ]


def test_each_bad_request_is_400_with_its_message_and_writes_nothing(studio, stock):
    c, ds, audit = studio
    video = str(stock[1])
    before = _tree(ds)
    cases = _bad_cases(str(ds / "data.yaml"), str(ds.parent / "none.avi"))
    for body, says in cases:
        if isinstance(body, dict) and body["source"] == "VIDEO":
            body = {**body, "source": video}
        r = c.post("/api/capture", json=body)
        assert r.status_code == 400 and says in r.json()["error"], (body, r.text)
        assert "\n" not in r.json()["error"]
    r = c.post("/api/capture", content=b"{not json")
    assert r.status_code == 400 and r.json()["error"] == "the body is not JSON"
    assert _tree(ds) == before and not audit.exists()
    assert not list(ds.parent.glob("*.lock"))


def _can_mount(where: Path) -> bool:
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(where)],
                        capture_output=True).returncode == 0
    if ok:
        subprocess.run(["umount", str(where)], check=True)
    return ok


@contextmanager
def _read_only(folder: Path):
    """`folder` made unwritable: by its mode bits, or (root writes past them) a read-only
    tmpfs mounted on it, as tests/test_bad_input.py does."""
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(0o755)
        return
    if not _can_mount(folder):
        pytest.skip("root without mount: no read-only folder to be had")
    subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(folder)],
                   check=True)
    try:
        yield
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def test_a_folder_that_cannot_be_written_is_400_before_anything_is_grabbed(stock, tmp_path):
    ds = shutil.copytree(stock[0], tmp_path / "ds")
    folder = ds / "images" / "ro"
    with _read_only(folder):
        data = StudioData(ds, tmp_path / "audit.json", "all", PROPOSE, RULE)
        app = make_app(data)
        app.include_router(make_capture_router(data))
        before = _tree(ds)
        r = TestClient(app).post("/api/capture", json={"source": str(stock[1]), "split": "ro",
                                                       "count": 1, "every": 1.0, "label": "RES"})
        assert r.status_code == 400, r.text
        err = r.json()["error"]
        assert err.startswith(f"split=ro: cannot write {folder} (") and "\n" not in err, err
        assert _tree(ds) == before and not (tmp_path / "audit.json").exists()


def test_a_split_that_leads_out_and_a_label_with_no_proposer_are_400(stock, tmp_path):
    ds = shutil.copytree(stock[0], tmp_path / "ds")
    outside = tmp_path / "outside"
    outside.mkdir()
    (ds / "images" / "out").symlink_to(outside)
    body = {"source": str(stock[1]), "split": "out", "count": 1, "every": 1.0}
    data = StudioData(ds, tmp_path / "a.json", "all", PROPOSE, RULE)
    app = make_app(data)
    app.include_router(make_capture_router(data))
    r = TestClient(app).post("/api/capture", json=body)
    assert r.status_code == 400 and r.json()["error"] == (
        f"split=out: {ds / 'images' / 'out'} leads out of the dataset")
    assert list(outside.iterdir()) == []
    bare = StudioData(ds, tmp_path / "a.json", "all", None, RULE)  # proposals from a file
    app = make_app(bare)
    app.include_router(make_capture_router(bare))
    r = TestClient(app).post("/api/capture", json={**body, "split": "train", "label": "RES"})
    assert r.status_code == 400 and r.json()["error"].startswith(
        "label=RES: this studio makes no proposals")
    assert not (tmp_path / "a.json").exists()


def test_a_video_shorter_than_count_gives_what_it_has_and_how_many_are_left(studio, stock):
    c, ds, _ = studio
    r = c.post("/api/capture", json={"source": str(stock[1]), "split": "train", "count": 5,
                                     "every": 1.0})
    assert r.status_code == 200, r.text
    d = r.json()
    assert len(d["captured"]) == 3 and d["left_unread"] == 2  # at 0, 1 and 2 s of a 3 s video
    assert [int(NAME.fullmatch(x["name"]).group(2)) for x in d["captured"]] == [0, 1, 2]
    for k, x in enumerate(d["captured"]):
        img = read_image(ds / "images" / "train" / x["name"])
        assert int(np.argmin([_diff(img, f) for f in stock[2]])) == 5 * k


def test_two_captures_in_one_second_never_replace_a_frame(studio, stock):
    c, ds, _ = studio
    body = {"source": str(stock[1]), "split": "fast", "count": 2, "every": 0.2}
    names = [x["name"] for _ in range(3) for x in c.post("/api/capture", json=body).json()[
        "captured"]]
    assert len(set(names)) == 6 and sorted(names) == names  # in order, each its own file
    assert sorted(p.name for p in (ds / "images" / "fast").iterdir()) == names


def test_the_preview_is_one_jpeg_frame_of_the_source(studio, stock):
    c, ds, _ = studio
    r = c.get("/api/capture/preview", params={"source": str(stock[1])})
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
    assert _diff(img, stock[2][0]) < 2.0  # the video's first frame
    missing = str(ds.parent / "none.avi")
    r = c.get("/api/capture/preview", params={"source": missing})
    assert r.status_code == 400 and r.json() == {"error": f"source={missing}: cannot open"}
    r = c.get("/api/capture/preview", params={"source": str(ds / "data.yaml")})
    assert r.status_code == 400 and "cannot open" in r.json()["error"]


def test_the_page_is_served_with_its_controls(studio):
    c, _, _ = studio
    page = c.get("/capture").text
    assert "<title>pickplace studio: capture</title>" in page
    for i in ("source", "split", "count", "every", "label", "preview", "capture", "shots"):
        assert f'id="{i}"' in page, i


CHROMIUM = shutil.which("chromium")


@contextmanager
def _serving(app):
    """`app` on a real uvicorn server on a free port, in a thread."""
    import uvicorn

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    th.start()
    t = time.monotonic()
    while not server.started:
        assert time.monotonic() - t < 30 and th.is_alive(), "the server did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        th.join(10)
        sock.close()


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_the_page_in_a_real_browser_captures_two_frames_and_shows_them(stock, tmp_path):
    from playwright.sync_api import sync_playwright

    ds = shutil.copytree(stock[0], tmp_path / "ds")
    data = StudioData(ds, tmp_path / "audit.json", "all", PROPOSE, RULE)
    app = make_app(data, token="tok")
    app.include_router(make_capture_router(data))
    with _serving(app) as url, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            page = browser.new_page()
            page.goto(f"{url}/capture?token=tok")
            # no camera here: the preview of source 0 fails and stops, saying why
            page.wait_for_function(
                "document.getElementById('preview-state').textContent.includes('stopped')")
            assert "source=0: cannot open" in page.text_content("#preview-state")
            page.fill("#source", str(stock[1]))
            page.dispatch_event("#source", "change")
            page.wait_for_function(
                "document.getElementById('preview-state').textContent.startsWith('live')")
            page.wait_for_function("document.getElementById('preview').naturalWidth > 0")
            page.fill("#count", "2")
            page.fill("#every", "0.4")
            page.select_option("#label", "RES")
            page.click("#capture")
            page.wait_for_selector("#shots .shot:nth-child(2)")
            page.wait_for_function(
                "[...document.querySelectorAll('#shots .shot img')]"
                ".every(i => i.complete && i.naturalWidth > 0)")
            shots = page.eval_on_selector_all(
                "#shots .shot", "els => els.map(e => [e.dataset.frame, e.getAttribute('href'),"
                " e.querySelector('.boxes').textContent])")
            status = page.text_content("#status")
        finally:
            browser.close()
    assert len(shots) == 2 and status == "captured 2 frame(s) into train"
    a = read_audit(tmp_path / "audit.json")
    for frame, href, boxes in shots:
        split, name = frame.split("/")
        assert split == "train" and (ds / "images" / "train" / name).is_file()
        assert href == f"/editor?frame=train/{name}&token=tok"
        assert boxes == f"RES {len(a[frame].boxes)}" and a[frame].boxes


def test_capture_on_an_empty_folder_makes_a_dataset_of_the_new_class_to_fill(stock, tmp_path,
                                                                              capsys):
    from pickplace.studio.build import data_from
    from tests.conftest import compose_cfg

    root = tmp_path / "diodes"
    audit = tmp_path / "diodes.audit.json"
    cfg = compose_cfg("studio", ["data=yolo", f"data.root={root}", "data.classes=[DIODE]",
                                 "page=capture", f"studio.audit={audit}"])
    data = data_from(cfg)
    assert f"studio: a new dataset at {root} (classes DIODE, OTHER)" in capsys.readouterr().out
    assert data.classes == ["DIODE", "OTHER"] and not data.index
    app = make_app(data)
    app.include_router(make_capture_router(data))
    r = TestClient(app).post("/api/capture", json={"source": str(stock[1]), "count": 2,
                                                   "every": 0.2, "label": "DIODE"})
    assert r.status_code == 200, r.text
    got = read_audit(audit)
    assert len(got) == 2 and all(f.exhaustive == ("DIODE",) and f.boxes and
                                 {b.label for b in f.boxes} == {"DIODE"} for f in got.values())
    assert len(list((root / "images" / "train").glob("capture_*.jpg"))) == 2
    # a folder with files but no data.yaml is not taken for an empty one
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    cfg = compose_cfg("studio", ["data=yolo", f"data.root={tmp_path}/busy", "page=capture"])
    with pytest.raises(Exception, match="not a dataset \\(no data.yaml\\) and not empty"):
        data_from(cfg)
