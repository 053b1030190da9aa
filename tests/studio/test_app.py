"""The studio's JSON API (FastAPI's TestClient over the real app and a real synthetic dataset), its
safety rules, and `python -m pickplace.studio` listening for real on a free port."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import urllib.error
import urllib.request

import pytest
from fastapi.testclient import TestClient
from omegaconf import OmegaConf

from pickplace.data.audit import read_audit
from pickplace.data.synth import SynthConfig, build, write
from pickplace.data.yolo import read_data_yaml
from pickplace.studio.app import make_app
from pickplace.studio.dataset import ReviewRule, StudioData
from pickplace.studio.proposals import extractor_proposals
from pickplace.vision.extractors import make_extractor
from pickplace.vision.image import read_image
from tests.conftest import ROOT

RULE = ReviewRule(confidence=0.5, support=0.2, iou=0.3)  # configs/studio.yaml's


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    cfg = SynthConfig(n_train=4, n_train_other=0, n_scenes=2, n_scene_objects=5,
                      touch_share=0.0, distractors_per_scene=0)
    return write(cfg, build(cfg), tmp_path_factory.mktemp("studio") / "ds")


@pytest.fixture
def client(ds, tmp_path):
    data = StudioData(ds, tmp_path / "audit.json", "all",
                      extractor_proposals(make_extractor({"name": "robust"})), RULE)
    return TestClient(make_app(data)), tmp_path / "audit.json"


def _labels(ds, split, name) -> int:
    p = ds / "labels" / split / (name.rsplit(".", 1)[0] + ".txt")
    return len(p.read_text().split("\n")) - 1 if p.is_file() else 0


def test_frames_lists_every_frame_with_its_boxes_per_class(client, ds):
    c, _ = client
    d = c.get("/api/frames").json()
    assert d["classes"] == read_data_yaml(ds)["names"]
    names = sorted((f["split"], f["name"]) for f in d["frames"])
    want = sorted((s, p.name) for s in ("train", "scenes")
                  for p in (ds / "images" / s).iterdir())
    assert names == want and d["reviewed"] == 0
    scenes = [f for f in d["frames"] if f["split"] == "scenes"]
    assert [sum(f["boxes"].values()) for f in scenes] == [
        _labels(ds, "scenes", f["name"]) for f in scenes]
    assert sum(sum(f["boxes"].values()) for f in scenes) == 5  # the scenes' 5 parts


def test_a_frame_has_its_size_boxes_in_pixels_and_proposals(client, ds):
    c, _ = client
    meta = json.loads((ds / "meta" / "scenes.json").read_text())["images"][0]
    f = c.get(f"/api/frames/scenes/{meta['file']}").json()
    assert (f["width"], f["height"]) == (meta["width"], meta["height"])
    got = sorted((b["label"], *[round(v) for v in b["bbox"]]) for b in f["boxes"])
    assert got == sorted((o["label"], *[round(v) for v in o["bbox"]]) for o in meta["objects"])
    assert f["exhaustive"] == read_data_yaml(ds)["names"] and not f["reviewed"]
    assert all(p["label"] is None for p in f["proposals"])  # the extractor knows no class
    for o in meta["objects"]:  # each part (separate, on white) inside a proposal
        cx, cy = o["center_px"]
        assert any(x <= cx <= x + w and y <= cy <= y + h for x, y, w, h in
                   (p["bbox"] for p in f["proposals"])), o


def test_a_save_goes_to_the_audit_and_is_read_back(client, ds):
    c, audit = client
    name = sorted(p.name for p in (ds / "images" / "scenes").iterdir())[0]
    before = (ds / "labels" / "scenes" / (name[:-4] + ".txt")).read_bytes()
    body = {"boxes": [{"label": "CAP", "bbox": [10, 20, 30, 40], "from": "drawn"}],
            "exhaustive": ["CAP"], "who": "test"}
    r = c.put(f"/api/frames/scenes/{name}", json=body)
    assert r.status_code == 200 and r.json()["boxes"] == 1
    a = read_audit(audit)[f"scenes/{name}"]
    assert [(b.label, b.bbox) for b in a.boxes] == [("CAP", (10.0, 20.0, 30.0, 40.0))]
    assert a.exhaustive == ("CAP",) and a.who == "test"
    f = c.get(f"/api/frames/scenes/{name}").json()
    assert f["reviewed"] and [b["bbox"] for b in f["boxes"]] == [[10, 20, 30, 40]]
    listed = next(x for x in c.get("/api/frames").json()["frames"] if x["name"] == name)
    assert listed["boxes"] == {"CAP": 1} and listed["reviewed"]
    assert (ds / "labels" / "scenes" / (name[:-4] + ".txt")).read_bytes() == before


@pytest.mark.parametrize("body, says", [
    ({"boxes": [{"label": "CAP", "bbox": [10, 20, -3, 40]}], "exhaustive": []}, "bbox"),
    ({"boxes": [{"label": "", "bbox": [1, 1, 2, 2]}], "exhaustive": []}, "label"),
    ({"boxes": "none", "exhaustive": []}, "boxes"),
    ({"boxes": [], "exhaustive": ["LED"]}, "LED"),
    ({"boxes": [], "exhaustive": [], "colour": 3}, "colour"),
    ([1, 2], "object"),
])
def test_a_malformed_save_is_400_with_a_message_and_writes_nothing(client, ds, body, says):
    c, audit = client
    name = sorted(p.name for p in (ds / "images" / "scenes").iterdir())[0]
    r = c.put(f"/api/frames/scenes/{name}", json=body)
    assert r.status_code == 400 and says in r.json()["error"], r.text
    assert not audit.exists()
    r = c.put(f"/api/frames/scenes/{name}", content=b"{not json")
    assert r.status_code == 400 and not audit.exists()


def test_no_path_outside_the_root_is_served_or_written(client, ds, tmp_path):
    c, audit = client
    secret = tmp_path / "secret.jpg"
    secret.write_bytes(b"not yours")
    for url in ["/image/scenes/..%2F..%2Fdata.yaml", "/image/..%2Fdata.yaml/x",
                f"/image/scenes/{secret}", "/image/scenes/%2Fetc%2Fpasswd",
                "/api/frames/scenes/missing.jpg"]:
        assert c.get(url).status_code == 404, url
    assert c.put("/api/frames/..%2F../x.jpg", json={"boxes": [], "exhaustive": []}
                 ).status_code == 404
    assert not audit.exists()


def test_a_symlink_out_of_the_root_is_not_a_frame(ds, tmp_path):
    outside = tmp_path / "outside.jpg"
    outside.write_bytes((ds / "images" / "train" / sorted(
        p.name for p in (ds / "images" / "train").iterdir())[0]).read_bytes())
    link = ds / "images" / "train" / "zz_link.jpg"
    link.symlink_to(outside)
    try:
        c = TestClient(make_app(StudioData(ds, tmp_path / "a.json", "all", None, RULE)))
        assert c.get("/image/train/zz_link.jpg").status_code == 404
        assert all(f["name"] != "zz_link.jpg" for f in c.get("/api/frames").json()["frames"])
    finally:
        link.unlink()


def test_with_a_token_every_request_needs_it(ds, tmp_path):
    c = TestClient(make_app(StudioData(ds, tmp_path / "a.json", "all", None, RULE), token="s3cret"))
    assert c.get("/api/frames").status_code == 401
    assert c.get("/").status_code == 401
    assert c.get("/api/frames", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert c.get("/api/frames", headers={"Authorization": "Bearer s3cret"}).status_code == 200
    name = sorted(p.name for p in (ds / "images" / "train").iterdir())[0]
    assert c.get(f"/image/train/{name}?token=s3cret").status_code == 200


def test_two_saves_at_once_never_tear_the_audit(client, ds):
    c, audit = client
    names = sorted(p.name for p in (ds / "images" / "train").iterdir())
    errors = []

    def save(name, k):
        body = {"boxes": [{"label": "RES", "bbox": [k, k, 5, 5]}], "exhaustive": ["RES"]}
        r = c.put(f"/api/frames/train/{name}", json=body)
        if r.status_code != 200:
            errors.append(r.text)

    threads = [threading.Thread(target=save, args=(n, k)) for k in range(5) for n in names]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    a = read_audit(audit)  # whole JSON, every frame's last save kept
    assert sorted(a) == sorted(f"train/{n}" for n in names)


def test_a_server_killed_mid_save_leaves_a_whole_audit(ds, tmp_path):
    """SIGKILL the real server while saves stream in: the audit file is whole JSON with every
    frame as one of the bodies sent (the rename is the commit)."""
    import signal

    audit = tmp_path / "a.json"
    p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "data=yolo",
                          f"data.root={ds}", "port=0", f"studio.audit={audit}"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    url = p.stdout.readline().strip().split(" at ", 1)[1]
    names = sorted(x.name for x in (ds / "images" / "train").iterdir())
    sent, tried, stop = [], [], threading.Event()

    def stream():
        k = 0
        while not stop.is_set():
            k += 1
            body = {"boxes": [{"label": "RES", "bbox": [k % 50, 1, 5 + k % 7, 5]}] * (1 + k % 9),
                    "exhaustive": ["RES"]}
            req = urllib.request.Request(url + f"api/frames/train/{names[k % len(names)]}",
                                         json.dumps(body).encode(), method="PUT",
                                         headers={"Content-Type": "application/json"})
            tried.append(body)  # before the request: the server may write it and die unanswering
            try:
                urllib.request.urlopen(req, timeout=5).read()
                sent.append(body)
            except OSError:  # the server is gone
                return

    t = threading.Thread(target=stream)
    t.start()
    while len(sent) < 20:
        assert t.is_alive()
    os.kill(p.pid, signal.SIGKILL)
    p.wait(10)
    stop.set()
    t.join(10)
    frames = read_audit(audit)  # parses: never a torn file
    bodies = [[(b["label"], tuple(float(v) for v in b["bbox"])) for b in x["boxes"]]
              for x in tried]
    assert len(sent) >= 20 and len(frames) == len(names)
    for f in frames.values():
        assert [(b.label, b.bbox) for b in f.boxes] in bodies


def test_the_command_listens_prints_its_line_and_serves(ds, tmp_path):
    audit = tmp_path / "a.json"
    p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "data=yolo",
                          f"data.root={ds}", "port=0", f"studio.audit={audit}"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        line = p.stdout.readline().strip()
        n = sum(1 for s in ("train", "scenes") for _ in (ds / "images" / s).iterdir())
        assert line.startswith(f"studio: {ds} ({n} frames) at http://127.0.0.1:"), line
        url = line.split(" at ", 1)[1]
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "<title>pickplace studio: frames</title>" in page
        frames = json.loads(urllib.request.urlopen(url + "api/frames", timeout=10).read())
        assert len(frames["frames"]) == n
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(url + "image/train/..%2F..%2Fdata.yaml", timeout=10)
        assert e.value.code == 404
    finally:
        p.terminate()
        p.wait(10)
    assert not audit.exists()  # looking writes nothing


def test_another_host_without_a_token_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pickplace.studio", "host=0.0.0.0"], cwd=tmp_path,
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2 and r.stderr.strip() == (
        "studio: error: host=0.0.0.0: another address than this machine's needs "
        "studio.token=SECRET (anyone who reaches the port could edit the labels)")
    assert list(tmp_path.iterdir()) == []


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _dom(url: str, profile) -> str:
    """The page as headless Chromium leaves it once its scripts ran (real browser, real JS)."""
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                        "--no-first-run", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={profile}", "--virtual-time-budget=8000",
                        "--dump-dom", url], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_the_frames_page_in_a_real_browser_shows_every_frame_and_the_progress(ds, tmp_path):
    audit = tmp_path / "a.json"
    p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "data=yolo",
                          f"data.root={ds}", "port=0", f"studio.audit={audit}",
                          "studio.token=tok"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        url = p.stdout.readline().strip().split(" at ", 1)[1]
        assert url.endswith("/?token=tok")
        n = sum(1 for s in ("train", "scenes") for _ in (ds / "images" / s).iterdir())
        dom = _dom(url, tmp_path / "profile")
        assert dom.count('class="card"') == n
        assert f"0 of {n} frames reviewed; {n} shown" in dom
        name = sorted(x.name for x in (ds / "images" / "scenes").iterdir())[0]
        body = json.dumps({"boxes": [{"label": "RES", "bbox": [1, 2, 3, 4]}],
                           "exhaustive": []}).encode()
        req = urllib.request.Request(url.split("?")[0] + f"api/frames/scenes/{name}", body,
                                     method="PUT", headers={"Authorization": "Bearer tok",
                                                            "Content-Type": "application/json"})
        assert json.loads(urllib.request.urlopen(req, timeout=10).read())["boxes"] == 1
        dom = _dom(url, tmp_path / "profile")
        assert f"1 of {n} frames reviewed" in dom
        card = re.search(rf'data-frame="scenes/{re.escape(name)}".*?</div></div>', dom)
        assert card and ">RES 1<" in card.group(0) and ">reviewed<" in card.group(0)
        assert "a token is required" in _dom(url.split("?")[0], tmp_path / "profile")
    finally:
        p.terminate()
        p.wait(10)


def test_weights_give_the_exports_proposals_with_their_classes(ds, tmp_path):
    from pickplace.runtime.load import predictor_from
    from pickplace.studio.proposals import export_proposals
    from tests.conftest import untrained_exports

    ex = untrained_exports(tmp_path / "ex")
    name = sorted(p.name for p in (ds / "images" / "scenes").iterdir())[0]
    for kind in ("mlp", "heatnet"):
        pred = predictor_from(OmegaConf.create({"weights": str(ex[kind]), "threads": 1,
                                                "detector": "auto"}), "studio")
        data = StudioData(ds, tmp_path / f"{kind}.json", "all", export_proposals(pred), RULE)
        f = TestClient(make_app(data)).get(f"/api/frames/scenes/{name}").json()
        want = pred.frame(read_image(ds / "images" / "scenes" / name))
        assert [p["bbox"] for p in f["proposals"]] == [d["bbox"] for d in want], kind
        assert [p["label"] for p in f["proposals"]] == [d["label"] for d in want]
        if kind == "mlp":  # the extractor's blobs, each with both classes' outputs
            assert want and all(set(p["probs"]) == {"CAP", "RES"} for p in f["proposals"])


def test_a_missing_export_is_one_line_at_start(ds, tmp_path):
    r = subprocess.run([sys.executable, "-m", "pickplace.studio", "data=yolo", f"data.root={ds}",
                        "port=0", f"studio.audit={tmp_path}/a.json", f"weights={tmp_path}/none"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2 and r.stdout == "", r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("studio: error: ") and "none" in lines[0]
