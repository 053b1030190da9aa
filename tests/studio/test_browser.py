"""The editor and review pages in a real browser (playwright driving Debian's chromium) against
the real `python -m pickplace.studio` on a free port, over a synthetic dataset and a proposals
file with known disagreements: what a person does with the mouse and keys lands in the audit."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
from types import SimpleNamespace

import pytest

from pickplace.data.audit import read_audit
from pickplace.data.synth import SynthConfig, build, write
from tests.conftest import ROOT

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run "
                                "installs it)")
sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright (pip install "
                               "playwright; the browser is Debian's chromium)")

SCENES = ["scene_000.jpg", "scene_001.jpg", "scene_002.jpg"]
# a part on no box, on two frames: the review queue's only items ("missing"), worst first
MISSING = {"scene_001.jpg": ("CAP", 0.9), "scene_002.jpg": ("RES", 0.8)}


def _free_rect(objects, width, height, w, h, margin=40):
    """An empty `w` x `h` spot of a scene (image px), `margin` from every part and the border,
    as near the centre as there is one."""
    spots = [(x, y) for y in range(margin, height - h - margin, 10)
             for x in range(margin, width - w - margin, 10)]
    spots.sort(key=lambda p: abs(p[0] + w / 2 - width / 2) + abs(p[1] + h / 2 - height / 2))
    for x, y in spots:
        if all(x + w + margin < bx or bx + bw + margin < x or y + h + margin < by
               or by + bh + margin < y for bx, by, bw, bh in (o["bbox"] for o in objects)):
            return [x, y, w, h]
    raise AssertionError("no empty spot in the scene")


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    """The dataset, its scenes' meta, the proposals file, the empty spot of each scene that
    proposals use (`spot`) and another that none does (`spot2`)."""
    cfg = SynthConfig(n_train=2, n_train_other=0, n_scenes=3, n_scene_objects=6,
                      touch_share=0.0, distractors_per_scene=0)
    d = tmp_path_factory.mktemp("browser")
    root = write(cfg, build(cfg), d / "ds")
    meta = {m["file"]: m for m in json.loads((root / "meta" / "scenes.json").read_text())
            ["images"]}
    assert sorted(meta) == SCENES
    lines, spots, spots2 = [], {}, {}
    for name, m in meta.items():
        # every part confirmed by a confident proposal of its class: no box is questioned
        dets = [{"bbox": o["bbox"], "label": o["label"], "score": 0.95,
                 "probs": {c: 0.95 if c == o["label"] else 0.02 for c in ("CAP", "RES")}}
                for o in m["objects"]]
        spots[name] = _free_rect(m["objects"], m["width"], m["height"], 80, 60)
        spots2[name] = _free_rect(m["objects"] + [{"bbox": spots[name]}], m["width"],
                                  m["height"], 80, 60)
        if name in MISSING:
            label, p = MISSING[name]
            dets.append({"bbox": spots[name], "label": label, "score": p,
                         "probs": {c: p if c == label else 0.05 for c in ("CAP", "RES")}})
        lines.append(json.dumps({"image": name, "detections": dets}))
    props = d / "proposals.jsonl"
    props.write_text("\n".join(lines) + "\n")
    return SimpleNamespace(root=root, meta=meta, props=props, spot=spots, spot2=spots2)


@contextlib.contextmanager
def studio(ds, audit, token=None):
    """The real command on a free port; yields its base URL and the `?token=` to append."""
    cmd = [sys.executable, "-m", "pickplace.studio", "data=yolo", f"data.root={ds.root}",
           "port=0", f"studio.audit={audit}", f"studio.proposals={ds.props}", "page=editor"]
    p = subprocess.Popen(cmd + ([f"studio.token={token}"] if token else []), cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        line = p.stdout.readline().strip()
        assert " at http://127.0.0.1:" in line and "/editor" in line, line + p.stderr.read()
        yield line.split(" at ", 1)[1].split("/editor")[0], f"token={token}" if token else ""
    finally:
        p.terminate()
        p.wait(10)


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def page(browser):
    ctx = browser.new_context(viewport={"width": 1200, "height": 800})
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    ctx.close()
    assert not errors, errors  # no script error on the page, whatever the test checked


def _editor(page, base, q, frame):
    page.goto(f"{base}/editor?frame=scenes/{frame}" + (f"&{q}" if q else ""))
    page.wait_for_selector("canvas#view[data-ready='1']")


def _view(page):
    """The canvas's place on the page and its image -> screen transform (what it draws with)."""
    return page.evaluate("""() => { const c = document.getElementById('view');
        const r = c.getBoundingClientRect();
        return {left: r.left, top: r.top, width: r.width, height: r.height,
                s: +c.dataset.scale, ox: +c.dataset.ox, oy: +c.dataset.oy}; }""")


def _screen(v, x, y):
    return round(v["left"] + v["ox"] + x * v["s"]), round(v["top"] + v["oy"] + y * v["s"])


def _image(v, sx, sy):
    return (sx - v["left"] - v["ox"]) / v["s"], (sy - v["top"] - v["oy"]) / v["s"]


def _draw(page, spot):
    """Drag a box over most of `spot` (image px); the box it should make, in image px, from the
    screen points the mouse really went through."""
    v = _view(page)
    x, y, w, h = spot
    a = _screen(v, x + 10, y + 8)
    b = _screen(v, x + w - 12, y + h - 9)
    for px, py in (a, b):
        assert 0 < px - v["left"] < v["width"] and 0 < py - v["top"] < v["height"]
    page.mouse.move(*a)
    page.mouse.down()
    page.mouse.move(*b, steps=6)
    page.mouse.up()
    (x0, y0), (x1, y1) = _image(v, *a), _image(v, *b)
    return [x0, y0, x1 - x0, y1 - y0]


def _save(page):
    page.keyboard.press("s")
    page.wait_for_selector("#status[data-state=saved]")
    assert page.inner_text("#status").startswith("saved scenes/")


def _near(a, b, tol):
    return all(abs(p - q) <= tol for p, q in zip(a, b, strict=True))


def test_a_box_drawn_with_the_mouse_and_a_class_key_is_saved_where_it_was_drawn(ds, page,
                                                                                  tmp_path):
    audit = tmp_path / "audit.json"
    name = SCENES[0]
    with studio(ds, audit, token="tok") as (base, q):
        _editor(page, base, q, name)
        want = _draw(page, ds.spot[name])
        page.keyboard.press("2")  # the dataset's second class: RES
        assert page.get_attribute("canvas#view", "data-boxes") == str(
            len(ds.meta[name]["objects"]) + 1)
        _save(page)
    a = read_audit(audit)[f"scenes/{name}"]
    drawn = [b for b in a.boxes if b.source == "drawn"]
    assert len(drawn) == 1 and drawn[0].label == "RES" and _near(drawn[0].bbox, want, 1.5), (
        drawn, want)
    labels = sorted((o["label"], *o["bbox"]) for o in ds.meta[name]["objects"])
    assert sorted((b.label, *map(round, b.bbox)) for b in a.boxes
                  if b.source == "label") == labels  # the label boxes kept as they were


def test_a_proposal_accepted_with_its_key_is_saved_as_a_proposal(ds, page, tmp_path):
    audit = tmp_path / "audit.json"
    name = SCENES[1]
    with studio(ds, audit) as (base, q):
        _editor(page, base, q, name)
        assert page.locator("#items li[data-kind=missing]").count() == 1
        x, y, w, h = ds.spot[name]
        page.mouse.move(*_screen(_view(page), x + w + 15, y + h / 2))  # beside it: the nearest
        page.keyboard.press("a")
        _save(page)
        # saved, the frame is read back: the part has its box, nothing is in question any more
        assert page.locator("#items li[data-kind]").count() == 0
    got = [b for b in read_audit(audit)[f"scenes/{name}"].boxes if b.source == "proposal"]
    assert [(b.label, b.bbox, b.score) for b in got] == [("CAP", tuple(map(float, [x, y, w, h])),
                                                          0.9)]


def test_one_key_on_the_review_page_decides_the_worst_item(ds, page, tmp_path):
    audit = tmp_path / "audit.json"
    with studio(ds, audit, token="tok") as (base, q):
        page.goto(f"{base}/review?{q}")
        page.wait_for_selector("canvas#crop[data-ready='1']")
        assert page.get_attribute("#left", "data-left") == "2"
        assert page.inner_text("#left") == "2 left"
        first = page.get_attribute("body", "data-item")
        assert first.startswith("scenes/scene_001.jpg#missing:")  # 0.9 before 0.8
        page.keyboard.press("1")  # a part of the first class: CAP
        page.wait_for_selector("#left[data-left='1']")
        assert page.inner_text("#left") == "1 left"
        page.wait_for_function("document.body.dataset.item.startsWith('scenes/scene_002.jpg#')")
        assert page.inner_text("#kind").lower() == "missing"
    a = read_audit(audit)
    assert list(a) == ["scenes/scene_001.jpg"]
    added = [b for b in a["scenes/scene_001.jpg"].boxes if b.source == "proposal"]
    x, y, w, h = ds.spot["scene_001.jpg"]
    assert [(b.label, b.bbox, b.checked) for b in added] == [
        ("CAP", tuple(map(float, [x, y, w, h])), True)]


def test_the_exhaustive_toggle_is_saved(ds, page, tmp_path):
    audit = tmp_path / "audit.json"
    name = SCENES[0]
    with studio(ds, audit) as (base, q):
        _editor(page, base, q, name)
        boxes = page.locator("input[data-class]")
        assert [boxes.nth(i).get_attribute("data-class") for i in range(boxes.count())] == [
            "CAP", "RES", "OTHER"]
        assert all(boxes.nth(i).is_checked() for i in range(boxes.count()))  # data.exhaustive=all
        page.click("input[data-class=CAP]")
        assert page.inner_text("#status") == "unsaved changes"
        _save(page)
        assert not page.is_checked("input[data-class=CAP]")
    a = read_audit(audit)[f"scenes/{name}"]
    assert a.exhaustive == ("RES", "OTHER")
    assert len(a.boxes) == len(ds.meta[name]["objects"])


def test_zoom_and_pan_move_the_view_but_a_box_still_lands_on_its_image_pixels(ds, page,
                                                                             tmp_path):
    audit = tmp_path / "audit.json"
    name = SCENES[2]
    with studio(ds, audit) as (base, q):
        _editor(page, base, q, name)
        x, y, w, h = ds.spot[name]
        v0 = _view(page)
        at = _screen(v0, x + w / 2, y + h / 2)
        under = _image(v0, *at)
        page.mouse.move(*at)
        page.mouse.wheel(0, -600)
        page.wait_for_function(f"+document.getElementById('view').dataset.scale > {v0['s']}")
        v1 = _view(page)
        assert v1["s"] > 2 * v0["s"]
        assert _near(_image(v1, *at), under, 0.5)  # zoomed at the cursor: the point stays put
        dx = 120 if at[0] < v1["left"] + v1["width"] / 2 else -120  # towards the middle
        page.keyboard.down(" ")
        page.mouse.down()
        page.mouse.move(at[0] + dx, at[1], steps=5)
        page.mouse.up()
        page.keyboard.up(" ")
        v2 = _view(page)
        assert abs(v2["ox"] - v1["ox"] - dx) < 0.5 and v2["s"] == v1["s"]
        want = _draw(page, ds.spot[name])
        page.keyboard.press("1")
        _save(page)
    drawn = [b for b in read_audit(audit)[f"scenes/{name}"].boxes if b.source == "drawn"]
    assert len(drawn) == 1 and drawn[0].label == "CAP" and _near(drawn[0].bbox, want, 0.5), (
        drawn, want)
    # the drawn box: not the proposal on the same spot (drawn inside it, well inside)
    assert drawn[0].bbox[2] < w - 15 and drawn[0].bbox[3] < h - 10


def _drag(page, a, b):
    page.mouse.move(*a)
    page.mouse.down()
    page.mouse.move(*b, steps=5)
    page.mouse.up()


def test_move_resize_undo_delete_reject_and_next_saving_first(ds, page, tmp_path):
    audit = tmp_path / "audit.json"
    name = SCENES[2]
    n = len(ds.meta[name]["objects"])
    with studio(ds, audit) as (base, q):
        _editor(page, base, q, name)
        v = _view(page)
        x, y, w, h = _draw(page, ds.spot2[name])
        page.keyboard.press("2")
        cx, cy = _screen(v, x + w / 2, y + h / 2)
        _drag(page, (cx, cy), (cx + 30, cy + 12))  # from inside it: moves it
        moved = [x + 30 / v["s"], y + 12 / v["s"], w, h]
        corner = _screen(v, moved[0] + w, moved[1] + h)  # the bottom-right handle
        _drag(page, corner, (corner[0] + 25, corner[1] + 20))
        at = [float(t) for t in page.inner_text("#selected").split(" at ")[1].split(",")]
        assert _near(at, [moved[0], moved[1], w + 25 / v["s"], h + 20 / v["s"]], 1.5), at
        page.keyboard.press("Control+z")  # the resize undone, the move kept
        _draw(page, ds.spot[name])  # a second box, over the proposal there, deleted again
        assert page.get_attribute("canvas#view", "data-boxes") == str(n + 2)
        page.keyboard.press("Delete")
        assert page.get_attribute("canvas#view", "data-boxes") == str(n + 1)
        sx, sy, sw, sh = ds.spot[name]
        page.mouse.move(*_screen(v, sx + sw / 2, sy + sh / 2))
        page.keyboard.press("r")  # the proposal there is junk
        page.keyboard.press("n")  # unsaved: saved first, then the next frame
        page.wait_for_function("document.body.dataset.frame.startsWith('train/')")
        assert "frame=train%2F" in page.url
    a = read_audit(audit)[f"scenes/{name}"]
    drawn = [b for b in a.boxes if b.source == "drawn"]
    assert len(a.boxes) == n + 1 and len(drawn) == 1 and drawn[0].label == "RES"
    assert _near(drawn[0].bbox, moved, 1.0), (drawn[0].bbox, moved)
    assert a.rejected == (tuple(map(float, ds.spot[name])),)
