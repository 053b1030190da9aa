"""`python -m pickplace.deploy weights=DIR source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|DETECTIONS.jsonl
arm=sim|grbl|acl|uarm [arm.port=...] [dry_run=true] [resume=true] [yes=true] [record=true]`

Frame -> detections (the torch-free Predictor) -> plan (transform, bins, heights, speed cap) ->
limits check of every target -> the arm through pyserial. `arm=sim` starts the simulated
controller behind a pty and drives it through the same serial code as a real port; at the end
it says how many objects went to which bin and checks that against the simulator's final state.
`record=true` also writes record.png and record.mp4 into `out`: every look's frame annotated
and the bins at the end (`pickplace/arm/record.py`); a dry run records nothing.
A user's mistake (scene=, source=, weights=, a port that cannot be opened, no readable frame)
is found before `out` is touched; an unreadable frame among good ones is said and skipped.
`resume=true` never replays a pick of unknown outcome from the old plan (it looks again where
it can), unless `yes=true`.
Where a pixel lies in cm is the cell's camera's, not the export's (`pickplace/arm/workspace.py`):
a given workspace or calibration, on the sim each synthetic still's own meta, else the export's,
said in one line. This file turns the config into objects; the cell (`pickplace/arm/cell.py`)
does the rest.
"""

from __future__ import annotations

from omegaconf import DictConfig

from pickplace.arm.cell import Cell, Faulted
from pickplace.arm.layout import layout_from, options_from
from pickplace.arm.sim.process import truth_from
from pickplace.arm.source import is_stream, jobs
from pickplace.cli import hydra_main
from pickplace.errors import UserError
from pickplace.runtime.load import detections_unused
from pickplace.schema.given import say


def run(cfg: DictConfig) -> None:
    if cfg.source is None:
        raise UserError("source=IMAGE|FOLDER|CAMERA_INDEX|VIDEO|FILE.jsonl is required")
    truth = truth_from(cfg)  # resuming or not: a bad scene= is said before anything opens
    lay = layout_from(cfg)
    say("deploy", detections_unused(cfg))  # a .jsonl source runs no model: its settings unused
    predictor = None
    if not str(cfg.source).endswith(".jsonl") and cfg.weights is not None:
        from pickplace.runtime.load import predictor_from  # onnxruntime: only when it runs

        predictor = predictor_from(cfg)
        # a first inference is slow (allocations): not on a live frame
        predictor.warm()
    opts = options_from(cfg, truth)
    skipped: list[str] = []  # unreadable frames, said and passed over; in the summary
    todo = jobs(cfg.source, predictor, int(cfg.frames), cfg.split, keep_frames=opts.record,
                skipped=skipped)  # frames are kept only to be drawn
    try:
        Cell(lay.arm, lay.transform, lay.limits, lay.heights, opts, predictor, lay.bench()).run(
            todo, is_stream(cfg.source), skipped)
    except Faulted:  # the cell has said what stopped and how to resume
        raise SystemExit(3) from None


def main() -> None:
    hydra_main("deploy", run, "deploy")


if __name__ == "__main__":
    main()
