"""Watching a deploy run (`record=true`): each look's frame annotated, and the bins at the end.

The cell feeds a `Recorder` one look at a time (the frame, its detections, the planned picks and
those done) and, after the summary, the final counts. It writes `record.png`, a contact sheet of
every look's annotated frame with a caption strip below each and a last tile with the bins, and
`record.mp4`, the same tiles one video frame per look held `HOLD_S`, the bins tile last. Both are
written whole or not at all. The drawing functions are pure: arrays in, arrays out.

A record keeps every look's tile in memory (~0.5 MB each): meant for a run a person will watch,
not for a camera left sorting all day.
"""

from __future__ import annotations

import math
import tempfile
from collections import Counter
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from pickplace.arm.types import Pick
from pickplace.atomic import write_file
from pickplace.detections import OTHER, colour_of

TILE_W = 480  # a tile's width; its height follows the first frame's aspect
CAPTION_H = 56  # three lines of text under each tile
COLS = 4  # tiles per row of the contact sheet
HOLD_S = 1.0  # how long the video shows each look
FONT = cv2.FONT_HERSHEY_SIMPLEX
DONE, UNDONE = (40, 150, 40), (30, 30, 210)  # a pick done / planned but not done (BGR)
ACTIVE = (0, 200, 255)  # the pick in progress (the live view)
RING = 8  # radius of the ring round a pick's part, in tile pixels
LEGEND = ["ring: a planned pick, green done, red not", "n: x,y = its order, its target (arm mm)"]


def draw_look(bgr: np.ndarray, dets: Sequence[Mapping], picks: Sequence[Pick],
              done: Collection[str], scale: float = 1.0, active: str | None = None,
              scores: bool = False) -> np.ndarray:
    """The frame at `scale` with each detection's box, centre and label, and each planned pick
    ringed and numbered in the order it is run, beside its planned target (arm x,y): green when
    done, red when planned but not done, and `active` (the pick in progress, live) yellow and
    bold. `scores`: each label with its score, OTHER's too. Drawn after resizing: the text stays
    sharp on a tile."""
    h, w = bgr.shape[:2]
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    out = cv2.resize(bgr, size, interpolation=cv2.INTER_AREA) if scale != 1.0 else bgr.copy()
    px: dict[tuple[float, float], tuple[int, int]] = {}
    for d in sorted(dets, key=lambda d: d.get("label") != OTHER):  # rejects under the picks
        col = colour_of(d.get("label"))
        if d.get("bbox") is not None:
            x, y, bw, bh = (round(v * scale) for v in d["bbox"])
            cv2.rectangle(out, (x, y), (x + bw - 1, y + bh - 1), col, 1, cv2.LINE_AA)
            text = str(d.get("label"))
            if scores and d.get("score") is not None:
                text += f" {float(d['score']):.2f}"
            if d.get("label") not in (None, OTHER) or scores:
                cv2.putText(out, text, (x, max(y - 3, 9)), FONT, 0.33, col, 1, cv2.LINE_AA)
        if d.get("center_px") is not None:
            c = (round(d["center_px"][0] * scale), round(d["center_px"][1] * scale))
            cv2.drawMarker(out, c, col, cv2.MARKER_CROSS, 5, 1)
            px[tuple(float(v) for v in d["center_cm"])] = c  # a pick knows its part by its cm
    for k, p in enumerate(picks, 1):
        at = px.get(tuple(float(v) for v in p.source_cm))
        if at is None:  # a detection without pixels (a hand-written JSONL): nothing to point at
            continue
        col = ACTIVE if p.id == active else DONE if p.id in done else UNDONE
        # a ring, not a disc: the part and its centre stay visible inside it
        cv2.circle(out, at, RING + 3 * (p.id == active), col, 2 + (p.id == active), cv2.LINE_AA)
        _label(out, f"{k}: {p.target[0]:.0f},{p.target[1]:.0f}", (at[0] + RING + 2, at[1] + 4),
               col)
    return out


def _label(img: np.ndarray, text: str, org: tuple[int, int], back, scale: float = 0.3) -> None:
    """Small white text on a coloured backing: readable on a light sheet and a dark part."""
    (tw, th), _ = cv2.getTextSize(text, FONT, scale, 1)
    x, y = org
    cv2.rectangle(img, (x - 1, y - th - 2), (x + tw + 1, y + 2), back, -1)
    cv2.putText(img, text, (x, y), FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)


def fit(img: np.ndarray, w: int, h: int) -> np.ndarray:
    """`img` scaled to fit w x h, centred on black (a frame of another aspect keeps its own)."""
    s = min(w / img.shape[1], h / img.shape[0])
    size = (min(w, max(1, round(img.shape[1] * s))), min(h, max(1, round(img.shape[0] * s))))
    small = img if size == img.shape[1::-1] else cv2.resize(img, size,
                                                            interpolation=cv2.INTER_AREA)
    out = np.zeros((h, w, 3), np.uint8)
    y, x = (h - small.shape[0]) // 2, (w - small.shape[1]) // 2
    out[y:y + small.shape[0], x:x + small.shape[1]] = small
    return out


def text_block(lines: Sequence[str], w: int, h: int, scale: float = 0.42,
               title: bool = True) -> np.ndarray:
    """A white w x h panel with one line of dark text per entry, the first in bold."""
    out = np.full((h, w, 3), 255, np.uint8)
    step = max(12, round(36 * scale))
    for i, line in enumerate(lines):
        y = 4 + step * (i + 1) - step // 4
        if y > h:
            break
        while line and cv2.getTextSize(line, FONT, scale, 1)[0][0] > w - 8:
            line = line[:-2] + "~"  # cut to the panel, marked
        cv2.putText(out, line, (4, y), FONT, scale, (30, 30, 30), 2 if title and i == 0 else 1,
                    cv2.LINE_AA)
    return out


def _counts(c: Mapping) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(c.items(), key=lambda kv: str(kv[0])))


def look_lines(name: str, dets: Sequence[Mapping], picks: Sequence[Pick],
               done: Collection[str]) -> list[str]:
    """A look's caption: its name, what was seen, what was planned and done."""
    seen = Counter(str(d.get("label")) for d in dets)
    moved = Counter(p.label for p in picks if p.id in done)
    n_done = sum(moved.values())
    return [Path(name).name,
            f"{len(dets)} detections" + (f": {_counts(seen)}" if seen else ""),
            f"{len(picks)} picks planned, {n_done} done" + (f": {_counts(moved)}" if moved
                                                            else "")]


def bins_lines(moved: Mapping[str, int], summary: Mapping, sims: Sequence[Mapping],
               bins: Mapping | None = None) -> list[str]:
    """The last tile: how many of each label the looks put in which bin, what was left, the sim's
    final counts and score; on a fault, that the run stopped (the looks until then)."""
    lines = ["Bins" + (" (the run stopped at a fault)" if summary.get("fault") else "")]
    if summary.get("fault"):
        lines.append(f"fault: {summary['fault']}")
    for lab, n in sorted(moved.items()):
        at = f" at {','.join(f'{v:.0f}' for v in bins[lab])}" if bins and lab in bins else ""
        lines.append(f"{lab}: {n} picked -> bin {lab}{at}")
    if not moved:
        lines.append("nothing moved")
    if summary.get("left_on_table"):
        lines.append(f"left on the table: {_counts(summary.get('left_by_label', {}))}")
    where: Counter = Counter()
    for s in sims:
        where.update(s.get("counts", {}))
    if where:
        lines.append(f"sim final: {_counts(where)}")
    if summary.get("sim_present"):
        r, n = summary["sim_right"], summary["sim_present"]
        wrong = sum(s.get("wrong", 0) for s in sims)
        others = sum(s.get("others_in_bins", 0) for s in sims)
        lines.append(f"sim: {r}/{n} in the right bin ({100 * r / n:.1f} %)")
        lines.append(f"sim: {wrong} in a wrong bin" + (f" ({others} of them OTHER)" if others
                                                         else ""))
    elif summary.get("sim_without_truth"):
        lines.append("sim: no ground truth, not scored")
    if summary.get("first_command_ms_median") is not None:
        lines.append(f"frame to first command median {summary['first_command_ms_median']:.1f} ms")
    return [*lines, "", *LEGEND]


def sheet(tiles: Sequence[np.ndarray], cols: int = COLS) -> np.ndarray:
    """The tiles (all one size) in rows of `cols`, the last row padded with white."""
    th, tw = tiles[0].shape[:2]
    cols = max(1, min(cols, len(tiles)))
    rows = math.ceil(len(tiles) / cols)
    out = np.full((rows * th, cols * tw, 3), 255, np.uint8)
    for i, t in enumerate(tiles):
        r, c = divmod(i, cols)
        out[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = t
    return out


def write_video(path: Path, frames: Sequence[np.ndarray], hold_s: float = HOLD_S) -> bool:
    """`frames` as an mp4v video, each held `hold_s`; False (nothing written) when this OpenCV
    cannot write mp4v. Written beside `path` first, then published whole."""
    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory(prefix=f".{path.name}.", dir=path.parent) as tmp:
        part = Path(tmp) / path.name  # the writer picks its container by the suffix
        vw = cv2.VideoWriter(str(part), cv2.VideoWriter_fourcc(*"mp4v"), 1.0 / hold_s, (w, h))
        if not vw.isOpened():
            return False
        for f in frames:
            vw.write(f)
        vw.release()
        write_file(path, part.read_bytes())
    return True


class Recorder:
    """Collects a run's looks (`look`) and writes record.png and record.mp4 (`finish`)."""

    def __init__(self, out: Path, bins: Mapping | None = None, tile_w: int = TILE_W,
                 cols: int = COLS):
        self.out, self.bins, self.tile_w, self.cols = Path(out), bins, tile_w, cols
        self.tile_h: int | None = None
        self.tiles: list[np.ndarray] = []
        self.moved: Counter = Counter()  # label -> parts the looks put in its bin

    def look(self, name: str, frame_bgr: np.ndarray | None, detections: Sequence[Mapping],
             picks: Sequence[Pick], done: Collection[str]) -> None:
        """One look: its frame (None: a JSONL whose image is gone, drawn on grey), what it saw,
        the picks planned and the ids of those done."""
        if frame_bgr is None:
            frame_bgr = _blank(detections)
        h, w = frame_bgr.shape[:2]
        if self.tile_h is None:  # even sides: mp4v wants them
            self.tile_w -= self.tile_w % 2
            self.tile_h = max(2, 2 * round(self.tile_w * h / w / 2))
        self.moved.update(p.label for p in picks if p.id in done)
        img = draw_look(frame_bgr, detections, picks, done,
                        min(self.tile_w / w, self.tile_h / h))
        self.tiles.append(np.vstack([fit(img, self.tile_w, self.tile_h),
                                     text_block(look_lines(name, detections, picks, done),
                                                self.tile_w, CAPTION_H)]))

    def finish(self, summary: Mapping, sims: Sequence[Mapping]) -> list[Path]:
        """Write record.png and record.mp4 (one line instead where mp4v cannot be written);
        the paths written. Nothing when there was no look. `summary` is the cell's (or, when a
        fault stopped the run, `{"fault": why}`); `sims` the sim's reports."""
        if not self.tiles:
            print("deploy: record: no look to record")
            return []
        th, tw = self.tiles[0].shape[:2]
        last = text_block(bins_lines(self.moved, summary, sims, self.bins), tw, th, scale=0.5)
        tiles = [*self.tiles, last]
        # level 6: ~25 % smaller than OpenCV's default 1 for a few ms more; 9 takes ~7x longer
        _, png = cv2.imencode(".png", sheet(tiles, self.cols), [cv2.IMWRITE_PNG_COMPRESSION, 6])
        written = [write_file(self.out / "record.png", png.tobytes())]
        if write_video(self.out / "record.mp4", tiles):
            written.append(self.out / "record.mp4")
        else:
            print("deploy: record: this OpenCV cannot write mp4v video; record.png only")
        print(f"deploy: record: {len(self.tiles)} looks -> "
              + ", ".join(str(p) for p in written))
        return written


def _blank(dets: Sequence[Mapping]) -> np.ndarray:
    """A grey frame just big enough for the detections' boxes (at least 640 x 480)."""
    w, h = 640, 480
    for d in dets:
        if d.get("bbox") is not None:
            x, y, bw, bh = d["bbox"]
            w, h = max(w, int(x + bw) + 20), max(h, int(y + bh) + 20)
    return np.full((h, w, 3), 128, np.uint8)
