# python -m pickplace.studio: a local web app to review and correct a dataset's boxes.
defaults:
  - data: synthetic            # the dataset served: data=partscounter, data=yolo data.root=PATH, ...
  - extractor: robust          # proposes unlabelled boxes when no weights= is given
  - arm: sim                   # page=cell: the arm it drives (configs/arm/: sim | grbl | acl | uarm)
  - workspace: null            # page=cell: null, the export's workspace scale
  - cell: default              # page=cell: source=, passes=, out=, yes=... as deploy has them
  - _self_
  - override hydra/job_logging: stdout   # terminal only

host: 127.0.0.1               # where it listens; any other address needs studio.token=
port: 8765                    # the port; 0: any free one (the printed line says which)
weights: null                 # an export for proposals (heatnet, or extractor + classifier); null: the
                              #   extractor's blobs, with no class; page=cell: the cell's model
threads: 1                    # CPU threads of weights='s model (one core per frame, as predict)
page: frames                  # the page the printed address opens on: frames | editor | review | capture
                              #   | cell (the arm run from the browser: needs source=, and weights=
                              #   unless source= is a detections .jsonl)
studio:
  audit: experiments/studio/${data.name}.audit.json  # where corrections go (JSON, atomic);
                              #   the dataset itself is never written, so a read-only one works
  token: null                 # a shared secret every request must carry (Bearer or ?token=)
  proposals: null             # a file of proposals instead of weights= (predict's JSONL, or a train
                              #   run's cv_outputs.jsonl: out-of-fold, from models that never saw the frame)
  cell:                       # the Cell page (page=cell)
    fps: 15                   #   the live view's frames a second, at most
    lease_s: 10               #   a controlling tab not heard from this long gives control up
    tail: 14                  #   journal records shown
  review:                     # what the review queue calls a disagreement
    confidence: 0.5           #   a proposal at least this sure of its class on no box: "missing"
    support: 0.2              #   a box its class gets less than this from every proposal on it
    iou: 0.3                  #   boxes overlapping this much (or a centre inside the other) are one part

hydra:
  output_subdir: null         # no .hydra folder
  run:
    dir: .                    # nothing written but the audit file
