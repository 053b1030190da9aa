"""The Cell page in a real browser (playwright driving Debian's chromium) against the real
`python -m pickplace.studio page=cell` and the simulated arm, in both worlds: the live view
plays, Start sorts, Pause holds and Resume goes on, a second tab sees "controlled by another
tab" and can still Abort, and `deploy resume=true` takes the stopped run over."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from pickplace.arm import journal as jr
from tests.conftest import ROOT, run_module
from tests.studio.test_cell import truth_jsonl

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run "
                                "installs it)")
sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright")


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return truth_jsonl(tmp_path_factory.mktemp("cellb"))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """One scene of a few parts: enough to pause, resume and abort mid-job (the physics world
    takes seconds a pick)."""
    return truth_jsonl(tmp_path_factory.mktemp("cells"), 1, 7)


@contextlib.contextmanager
def studio(*args: str):
    """The real command on a free port; yields its base URL."""
    p = subprocess.Popen([sys.executable, "-m", "pickplace.studio", "page=cell", "port=0", *args],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        line = p.stdout.readline().strip()
        assert " at http://127.0.0.1:" in line and line.endswith("/cell"), line + p.stderr.read()
        yield line.split(" at ", 1)[1].removesuffix("/cell")
    finally:
        p.terminate()
        p.wait(15)


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


def open_page(browser, url: str):
    """(context, page, the page's script errors) of a fresh tab on `url`."""
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(url)
    return ctx, pg, errors


def tab(browser, base):
    ctx, pg, errors = open_page(browser, f"{base}/cell")
    pg.wait_for_function("document.getElementById('live').naturalWidth > 0")  # the stream plays
    pg.wait_for_function("document.getElementById('state').textContent === 'idle'")
    return ctx, pg, errors


def picks(pg) -> int:
    return int(pg.text_content("#picks").split()[0])


@pytest.mark.alone  # timed against a moving arm: steadiest alone on the machine
@pytest.mark.parametrize("world", ["point", "physics"])
def test_start_pause_resume_abort_and_deploy_resumes(browser, small, tmp_path, world):
    jsonl, n = small
    out = tmp_path / "run"
    with studio(f"source={jsonl}", f"out={out}", "arm.sim.time_scale=0.1",
                f"arm.world={world}") as base:
        ctx, a, errors = tab(browser, base)
        # the view is live: the clock in its strip moves, so its frames differ
        shot = a.locator("#live").screenshot()
        time.sleep(0.4)
        assert a.locator("#live").screenshot() != shot
        a.click("#start")
        a.wait_for_function("parseInt(document.getElementById('picks').textContent) >= 1",
                            timeout=60_000)
        a.click("#pause")
        a.wait_for_function("document.getElementById('state').textContent === 'paused'",
                            timeout=30_000)
        held = picks(a)
        time.sleep(0.8)
        assert a.text_content("#state") == "paused" and picks(a) == held
        assert a.is_disabled("#pause") and a.is_enabled("#resume-btn")
        a.click("#resume-btn")
        a.wait_for_function(f"parseInt(document.getElementById('picks').textContent) > {held}",
                            timeout=60_000)
        # a second tab watches: it may not control, but its Abort works at once
        ctx2, b, errors2 = tab_while_running(browser, base)
        assert "controlled by another tab" in b.text_content("#control")
        assert b.is_disabled("#start") and b.is_disabled("#pause") and b.is_enabled("#abort")
        b.click("#abort")
        a.wait_for_function("document.getElementById('state').textContent === 'fault'",
                            timeout=10_000)
        assert "aborted by the operator" in a.text_content("#fault")
        assert "resume=true" in a.text_content("#resume")
        done_on_page = picks(a)
        ctx.close()
        ctx2.close()
        assert not errors and not errors2, errors + errors2
    recs = jr.read(out / "journal.jsonl")
    done = {k for k, s in jr.furthest(recs).items() if s == "done"}
    unknown = jr.unknown_picks(recs)
    assert len(done) == done_on_page and len(unknown) <= 1 and len(done) + len(unknown) < n
    r = run_module("pickplace.deploy", f"source={jsonl}", f"out={out}", "resume=true",
                   f"arm.world={world}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("already done (journal); not repeated") == len(done)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["unknown_outcome"] == len(unknown)
    assert summary["sim_right"] >= summary["sim_present"] - len(unknown) - (world == "physics")


def tab_while_running(browser, base):
    ctx, pg, errors = open_page(browser, f"{base}/cell")
    pg.wait_for_function("document.getElementById('control').textContent.length > 0")
    return ctx, pg, errors


def test_the_calibrate_page_finds_the_markers_and_writes_the_file(browser, tmp_path):
    import cv2

    from pickplace.vision.calibration import read_calibration
    from tests.vision.test_calibration import tilted_sheet

    bgr, _ = tilted_sheet(10.0, 2.5)
    cv2.imwrite(str(tmp_path / "sheet.png"), bgr)
    out = tmp_path / "cal.json"
    with studio(f"source={tmp_path / 'sheet.png'}", f"out={tmp_path / 'run'}",
                f"studio.calibrate.out={out}", "data=yolo", f"data.root={tmp_path}/none") as base:
        ctx, pg, errors = open_page(browser, f"{base}/calibrate")
        pg.wait_for_function("document.getElementById('error').textContent.includes('median')")
        assert pg.text_content("#found") == ("0 (top-left), 1 (top-right), 2 (bottom-right), "
                                             "3 (bottom-left)")
        pg.wait_for_function("document.getElementById('view').naturalWidth === 800")
        # no dataset served: the nav links the cell's two pages only
        assert pg.locator("#nav a").all_text_contents() == ["Cell", "Calibrate"]
        assert pg.get_attribute("#nav a.current", "href") == "/calibrate"
        pg.click("#write-cal")
        pg.wait_for_function("document.getElementById('cal-msg').textContent.startsWith('wrote')")
        ctx.close()
        assert not errors, errors
    assert read_calibration(out).error_mm[1] < 0.5


def test_hand_eye_jogs_the_sim_arm_to_the_corners_and_its_file_sorts(browser, scenes, tmp_path):
    from pickplace.arm.handeye import corners_cm
    from tests.studio.test_calibrate_page import SIM

    jsonl, n = scenes
    out = tmp_path / "arm.json"
    with studio(f"source={jsonl}", f"out={tmp_path / 'run'}", f"studio.handeye.out={out}") as base:
        ctx, pg, errors = open_page(browser, f"{base}/calibrate")
        pg.wait_for_function("document.getElementById('limits').textContent.length > 0")
        pg.click("#connect")
        pg.wait_for_function("document.getElementById('pos').textContent === '0.0, 150.0, 150.0'")
        pg.keyboard.press("ArrowRight")  # one 10 mm step in x, by key
        pg.wait_for_function("document.getElementById('pos').textContent === '10.0, 150.0, 150.0'")
        pg.click("#jog button[data-d='z,-1']")  # and one by button
        pg.wait_for_function("document.getElementById('pos').textContent === '10.0, 150.0, 140.0'")
        for k, ws in enumerate(corners_cm((30.0, 20.0))):
            x, y = SIM.apply(ws)
            pg.fill("#gx", str(x))
            pg.fill("#gy", str(y))
            pg.fill("#gz", "2")
            pg.click("#go")
            pg.wait_for_function(f"document.getElementById('pos').textContent === "
                                 f"'{x:.1f}, {y:.1f}, 2.0'")
            pg.click(f"#here-{k}")
        pg.wait_for_function("document.getElementById('fit').textContent.includes('rms 0.00 mm')")
        pg.click("#write-arm")
        pg.wait_for_function("document.getElementById('arm-msg').textContent.startsWith('wrote')")
        pg.click("#disconnect")
        ctx.close()
        assert not errors, errors
    r = run_module("pickplace.deploy", f"source={jsonl}", f"out={tmp_path / 'd'}",
                   f"arm.transform.file={out}")
    assert r.returncode == 0, r.stderr
    first = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert first["sim_right"] == first["sim_present"] and first["sim_present"] >= n
