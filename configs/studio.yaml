# python -m pickplace.studio: a local web app to review and correct a dataset's boxes.
defaults:
  - data: synthetic            # the dataset served: data=partscounter, data=yolo data.root=PATH, ...
  - extractor: robust          # proposes unlabelled boxes when no weights= is given
  - arm: sim                   # page=cell: the arm it drives (configs/arm/: sim | grbl | acl | uarm)
  - workspace: null            # page=cell: null, the cell decides as deploy does (arm/workspace.py)
  - cell: default              # page=cell: source=, passes=, out=, yes=... as deploy has them
  - _self_
  - override hydra/job_logging: stdout   # terminal only

host: 127.0.0.1               # where it listens; any other address needs studio.token=
port: 8765                    # the port; 0: any free one (the printed line says which)
weights: null                 # an export for proposals (heatnet, or extractor + classifier); null: the
                              #   extractor's blobs, with no class; page=cell: the cell's model
threads: 1                    # CPU threads of weights='s model (one core per frame, as predict)
page: frames                  # the page the printed address opens on: frames | editor | review | capture
                              #   | cell (the arm run from the browser: needs source=, and weights= to
                              #   sort unless source= is a detections .jsonl) | calibrate (the same
                              #   app on its Calibrate page: markers and hand-eye)
studio:
  audit: experiments/studio/${data.name}.audit.json  # where corrections go (JSON, atomic);
                              #   the dataset itself is never written, so a read-only one works
  token: null                 # a shared secret every request must carry (Bearer or ?token=)
  proposals: null             # a file of proposals instead of weights= (predict's JSONL, or a train
                              #   run's cv_outputs.jsonl: out-of-fold, from models that never saw the frame)
  calibrate:                  # the Calibrate page's markers (as python -m pickplace.calibrate's)
    markers: aruco_4x4_50     #   the ArUco dictionary printed
    marker_cm: 3.0            #   a marker's side in cm, black border included, as measured
    size_cm: [30.0, 20.0]     #   [w, h] between the markers' outer corners
    out: experiments/calibrate/calibration.json  # where "write" puts the calibration file
  handeye:                    # the Calibrate page's hand-eye part
    out: experiments/calibrate/arm_transform.json  # the arm transform file (arm.transform.file=)
    steps: [10.0, 1.0, 0.1]   #   jog step sizes, mm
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
