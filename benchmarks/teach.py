"""Teach by showing, measured: a person adds diodes to a heatnet that knows CAP and RES.

    .venv/bin/python benchmarks/teach.py [--base experiments/runs/heatnet_cell]
        [--frames 10 3 5 20] [--steps 1000] [--scenes 16] [--out experiments/results/teach.md]

1. Shows the camera `max(--frames)` tray frames with only diodes on them (the generator,
   `look.kinds={diode:1}`, a seed no other dataset uses; their labels are thrown away).
2. Per count n: the studio's Capture takes the first n of them from a video with "every part
   here is DIODE" (the real app, in process: POST /api/capture), which boxes each frame's
   class-agnostic proposals (the robust extractor) as DIODE. No box is corrected.
3. `python -m pickplace.train task=detect +experiment=teach` fine-tunes the base run (its
   weights, a fresh DIODE channel) on its own real and tray frames plus the n captured, and
   `python -m pickplace.export` exports it: the minutes from the frames to the export.
4. Fresh mixed tray scenes (another seed) with CAP, RES, diodes and transistors (OTHER) are
   predicted and evaluated per class, by the base export (CAP and RES before) and each new one.

Prints the table and writes it as markdown to --out (the README includes it) and JSON beside it.
The base run is the README's heatnet (`python -m pickplace.train task=detect
hydra.run.dir=experiments/runs/heatnet_cell`); retraining from nothing is not measured: one
fresh training alone takes longer than the 15 minutes the whole teaching may take here.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable
CLASSES = "[CAP,RES,DIODE]"
MAP = "{CAP:[electrolytic_lying,electrolytic_standing,ceramic],RES:[resistor],DIODE:[diode]}"


def run(*args: str) -> str:
    r = subprocess.run([PY, "-m", *args], cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"teach: {' '.join(args[:2])} failed: {(r.stderr or r.stdout).strip()[-500:]}")
    return r.stdout + r.stderr


def shown_frames(work: Path, n: int) -> list[Path]:
    """n tray frames of diodes only, as a person lays a handful on the tray for the camera."""
    out = work / "diode_frames"
    if not (out / "data.yaml").is_file():
        run("pickplace.data.synth", "look=tray", f"out={out}", f"n_train={n}", "n_scenes=0",
            "n_scene_objects=0", "seed=7", "look.kinds={diode:1}", "look.train_objects=[6,14]",
            "distractors_per_scene=0")
    return sorted((out / "images" / "train").glob("*.jpg"))[:n]


def test_scenes(work: Path, n: int, transistors: bool) -> Path:
    """Fresh mixed tray scenes (seed 11, 20 parts a frame): CAP, RES and DIODE by kind shares
    (the tray's capacitor kinds); `transistors`: the tray's own draw instead, with 8 distractors
    a scene, diodes (now DIODE) and transistors (still OTHER)."""
    out = work / ("test_transistors" if transistors else "test_scenes")
    draw = ["distractors_per_scene=8"] if transistors else [
        "distractors_per_scene=0", "look.kinds={electrolytic_lying:0.3,electrolytic_standing:0.06,"
        "ceramic:0.04,resistor:0.4,diode:0.2}"]
    if not (out / "data.yaml").is_file():
        run("pickplace.data.synth", "look=tray", f"out={out}", "n_train=1", f"n_scenes={n}",
            f"n_scene_objects={(16 if transistors else 20) * n}", "seed=11",
            f"look.classes={MAP}", *draw)
    return out


def capture(frames: list[Path], root: Path) -> dict:
    """The studio's Capture on a video of `frames`, label DIODE, into a new dataset at root."""
    from fastapi.testclient import TestClient
    from hydra import compose, initialize_config_dir

    from pickplace.studio.app import make_app
    from pickplace.studio.build import data_from

    video = root.parent / f"{root.name}.avi"
    first = cv2.imread(str(frames[0]))
    h, w = first.shape[:2]
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 1.0, (w, h))
    for p in frames:
        vw.write(cv2.imread(str(p)))
    vw.release()
    audit = root.parent / f"{root.name}.audit.json"
    with initialize_config_dir(config_dir=str(REPO / "configs"), version_base="1.3"):
        cfg = compose("studio", overrides=["data=yolo", f"data.root={root}", "page=capture",
                                           "data.classes=[DIODE]", "data.px_per_cm=40.0",
                                           f"studio.audit={audit}"])
    client = TestClient(make_app(data_from(cfg)))
    r = client.post("/api/capture", json={"source": str(video), "split": "train",
                                          "count": len(frames), "every": 1.0, "label": "DIODE",
                                          "who": "benchmarks/teach.py"})
    if r.status_code != 200:
        sys.exit(f"teach: capture failed: {r.text}")
    got = r.json()["captured"]
    return {"frames": len(got), "boxes": sum(g["boxes"] for g in got), "audit": audit}


def truth_diodes(frames: list[Path]) -> int:
    meta = json.loads((frames[0].parents[2] / "meta" / "train.json").read_text())
    names = {p.name for p in frames}
    return sum(len(r["objects"]) for r in meta["images"] if r["file"] in names)


def scores(export: Path, scenes: Path, work: Path, tag: str, classes: str) -> dict:
    pred = work / f"pred_{tag}.jsonl"
    run("pickplace.predict", f"weights={export}", f"source={scenes}", "split=scenes",
        f"out={pred}")
    ev = work / f"eval_{tag}"
    run("pickplace.evaluate", f"predictions={pred}", f"source={scenes}", "split=scenes",
        f"classes={classes}", f"out={ev}")
    m = json.loads((ev / "metrics.json").read_text())
    return {c: {k: v[k] for k in ("precision", "recall", "objects", "false_picks")}
            for c, v in m["per_class"].items()}


def pct(v) -> str:
    return "–" if v is None else f"{100 * v:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=REPO / "experiments/runs/heatnet_cell")
    ap.add_argument("--frames", type=int, nargs="+", default=[10, 3, 5, 20])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--scenes", type=int, default=16)
    ap.add_argument("--work", type=Path, default=None, help="kept there (default: a temp dir)")
    ap.add_argument("--out", type=Path, default=REPO / "experiments/results/teach.md")
    a = ap.parse_args()
    if not (a.base / "model.pt").is_file():
        sys.exit(f"teach: --base {a.base}: no model.pt (train it: python -m pickplace.train "
                 f"task=detect hydra.run.dir={a.base})")
    work = a.work or Path(tempfile.mkdtemp(prefix="teach_"))
    work.mkdir(parents=True, exist_ok=True)
    frames = shown_frames(work, max(a.frames))
    scenes, tscenes = test_scenes(work, a.scenes, False), test_scenes(work, a.scenes, True)
    base_export = work / "export_base"
    run("pickplace.export", f"run={a.base}", f"out={base_export}")
    before = scores(base_export, scenes, work, "base", "[CAP,RES]")
    print(f"teach: before: CAP P {pct(before['CAP']['precision'])} R "
          f"{pct(before['CAP']['recall'])}, RES P {pct(before['RES']['precision'])} R "
          f"{pct(before['RES']['recall'])}", flush=True)
    rows = []
    for n in a.frames:
        shown = frames[:n]
        root = work / f"shown_{n}"
        t0 = time.perf_counter()
        cap = capture(shown, root)
        run_dir, export = work / f"run_{n}", work / f"export_{n}"
        log = run("pickplace.train", "task=detect", "+experiment=teach", f"data.classes={CLASSES}",
                  f"data.sets.new.root={root}", f"data.sets.new.audit={cap['audit']}",
                  f"task.init={a.base}", f"optim.steps={a.steps}", f"hydra.run.dir={run_dir}",
                  "progress=false")
        run("pickplace.export", f"run={run_dir}", f"out={export}")
        minutes = (time.perf_counter() - t0) / 60
        d = scores(export, scenes, work, f"n{n}", CLASSES)["DIODE"]
        same = scores(export, scenes, work, f"n{n}_2", "[CAP,RES]")  # scored as `before` is
        t = scores(export, tscenes, work, f"n{n}_t", CLASSES)["DIODE"]
        row = {"frames": n, "boxes": cap["boxes"], "diodes_shown": truth_diodes(shown),
               "minutes": minutes, "diode": d, "cap": same["CAP"], "res": same["RES"],
               "with_transistors": t,
               "transistors_as_diode": int(t["false_picks"].get("OTHER", 0)),
               "train_log": log.strip().splitlines()[-1]}
        rows.append(row)
        print(f"teach: {n} frames ({cap['boxes']} boxes for {row['diodes_shown']} diodes) -> "
              f"export in {minutes:.1f} min; DIODE found {pct(d['recall'])} % precision "
              f"{pct(d['precision'])} % ({d['objects']} diodes); with transistors: precision "
              f"{pct(t['precision'])} % ({row['transistors_as_diode']} of them taken for one); "
              f"CAP P {pct(row['cap']['precision'])} R "
              f"{pct(row['cap']['recall'])}, RES P {pct(row['res']['precision'])} R "
              f"{pct(row['res']['recall'])}", flush=True)
    sort = sorted_on_sim(work / f"export_{a.frames[0]}", scenes, work) if rows else ""
    write(a, rows, before, scenes, tscenes, sort)


def sorted_on_sim(export: Path, scenes: Path, work: Path) -> str:
    """The first count's export sorting test scene 0 into three bins on the sim arm."""
    out = run("pickplace.deploy", f"weights={export}",
              f"source={scenes / 'images' / 'scenes' / 'scene_000.jpg'}", "arm=sim", "passes=1",
              f"out={work / 'sort'}", "+arm.bins.DIODE=[0.0,150.0,40.0]")
    return next(line for line in out.splitlines() if line.startswith("deploy: done:"))


def write(a, rows: list[dict], before: dict, scenes: Path, tscenes: Path, sort: str) -> None:
    n_sc = len(list((scenes / "images" / "scenes").glob("*.jpg")))
    t = rows[0]["with_transistors"] if rows else {"objects": 0}
    n_t = sum(o["label"] == "OTHER" for r in json.loads(
        (tscenes / "meta" / "scenes.json").read_text())["images"] for o in r["objects"])
    lines = [
        f"Fine-tuned from `{a.base.relative_to(REPO) if a.base.is_relative_to(REPO) else a.base}`"
        f" ({a.steps} steps of `+experiment=teach`) on its own real and tray frames plus the "
        f"frames shown, boxed by the studio's Capture alone. Tested on {n_sc} fresh mixed tray "
        f"scenes ({rows[0]['diode']['objects'] if rows else 0} diodes, "
        f"{before['CAP']['objects']} CAP, {before['RES']['objects']} RES); the last columns on "
        f"{n_sc} more with transistors too ({t['objects']} diodes, {n_t} transistors), which "
        "nothing shown says are not diodes.",
        "",
        "| frames shown | boxes captured (diodes) | minutes to export | DIODE found % | DIODE "
        "precision % | CAP P / R % | RES P / R % | with transistors: DIODE precision % "
        "| transistors taken as DIODE |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| before (the base) | – | – | – | – | {pct(before['CAP']['precision'])} / "
        f"{pct(before['CAP']['recall'])} | {pct(before['RES']['precision'])} / "
        f"{pct(before['RES']['recall'])} | – | – |",
    ]
    for r in sorted(rows, key=lambda r: r["frames"]):
        lines.append(
            f"| {r['frames']} | {r['boxes']} ({r['diodes_shown']}) | {r['minutes']:.1f} | "
            f"{pct(r['diode']['recall'])} | {pct(r['diode']['precision'])} | "
            f"{pct(r['cap']['precision'])} / {pct(r['cap']['recall'])} | "
            f"{pct(r['res']['precision'])} / {pct(r['res']['recall'])} | "
            f"{pct(r['with_transistors']['precision'])} | {r['transistors_as_diode']} |")
    if sort:
        lines += ["", f"The {a.frames[0]}-frame export on test scene 0, sim arm, a bin for DIODE: "
                      f"`{sort.removeprefix('deploy: done: ')}`"]
    text = "\n".join(lines) + "\n"
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(a.out)
    a.out.with_suffix(".json").write_text(json.dumps(
        {"before": before, "rows": rows}, indent=1, default=str) + "\n")
    print(text)


if __name__ == "__main__":
    main()
