# @package _global_
# What a cell run reads beyond the arm (configs/arm/): the source, the looks, the safety switches and
# the run folder. Shared by `python -m pickplace.deploy` and the studio's Cell page, so that a run the
# page started is one deploy can resume (`out`), and each key has one home.
classifier: null             # with a heatnet export: a classifier export that relabels its boxes
source: null                 # an image, a folder or YOLO root, a camera index (0), a video file, or a
                             #   detections .jsonl (predict's output): required
split: null                  # for a YOLO root: the split to read (default: scenes)
frames: 1                    # camera/video: jobs to run, each on the next frame read after the last job
                             #   (a camera drops the frame it buffered meanwhile); a video ends at its last
passes: 3                    # arm=sim on a synthetic scene: after a job the sim camera re-renders the
                             #   scene without the parts taken and the arm sorts again, up to this many
                             #   looks (a part hidden by a touching neighbour stands alone then); 1: once
min_score: 0.0               # detections scoring below this are left on the table
dry_run: false               # print the plan and the wire commands; open no port, send nothing
resume: false                # continue the journal's jobs: a pick journalled done is not repeated; one of
                             #   unknown outcome (sent, never done) is said and never replayed from the old
                             #   plan: a synthetic still on the sim is looked at again (the sim camera) and
                             #   planned afresh, a stream's next frame is a fresh look, else it is left out
record: false                # true: record.png (each look's frame annotated: boxes, labels, numbered
                             #   picks, planned targets, done or not; the bins last) and record.mp4
                             #   (a look a second) in `out`; a dry run records nothing
"yes": false                 # a real port asks for confirmation before the first move; true skips it,
                             #   and with resume=true replays the picks of unknown outcome it cannot look at
planner:                     # the issue's names for the planner's settings (aliases of arm.*)
  orient: null               #   true/false overrides arm.orient (grip across the body); null: arm's
workspace:                   # over the export's workspace (or the group chosen above):
  calibration: null          #   a file from `python -m pickplace.calibrate`: the camera's pixels
                             #   -> cm by its homography, at its scale; frames of its size only
reject:                      # "neither class" -> label OTHER (deploy leaves it on the table)
  enabled: true              #   false: the plain argmax, as the paper does (every blob is CAP or RES)
  threshold: null            #   one threshold for every class; null: the export's own (pickplace.json);
                             #   with a heatnet export and no classifier: its one peak threshold
out: experiments/deploy      # journal.jsonl, bytes.log, sim state files and the summary go here
scene: auto                  # sim ground truth: auto (meta/<split>.json beside the image), a scene
                             #   JSON ({"objects": [{id, label, center_cm}]}), or null (none); a video
                             #   or camera has none unless a file is given: it runs, not scored
