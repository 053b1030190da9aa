# python -m pickplace.evaluate — the paper's Table 2 and per-class precision/recall for a JSONL.
defaults:
  - _self_
  - override hydra/job_logging: stdout   # terminal only

predictions: null           # detections JSONL from pickplace.predict (or extract): required
source: null                # the YOLO dataset root whose labels are the truth: required
split: null                 # the split scored (default: scenes if the dataset has it, else the first)
only: null                  # a file of image names (e.g. a run's holdout.txt): score just those
audit: null                 # an audit file (pickplace.studio): its frames are scored on its boxes and
                            #   the classes it boxes in full; null: the labels as shipped
out: null                   # output folder (default: <predictions stem>_eval/ beside the JSONL)
classes: [CAP, RES]         # classes scored; the first is the paper's "capacitor", the rest not
partial: auto               # none: every frame labels every class | prefix: by labelled_classes |
                            # auto: prefix when every image name matches a key below, else none
labelled_classes:           # image-name pattern (glob 3_* or prefix 3_; longest wins) -> the
  "3_": [CAP]               # classes such frames label: 3_* frames box every capacitor, no resistor
  "1_": [RES]               # 1_* frames box every resistor and no capacitor
pr_thresholds: [0.5, 0.9, 0.99]  # precision-recall table rows: called c when argmax and p_c >= t
montage: false              # true: also misses.png and false_picks.png, crops of what it got wrong

hydra:
  output_subdir: null       # no .hydra folder: the command line says it all
  run:
    dir: .                  # nothing written but `out`
