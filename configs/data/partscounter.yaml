# Real 1280x720 photos of a parts tray (../shared/data/partscounter; not shipped, never copied).
name: partscounter             # logged with every run; picks the hint when the root is missing
root: ../shared/data/partscounter  # YOLO dataset root beside the repo
split: train                   # its only split
scene_split: train             # the same frames are the scenes (each labelled for ONE class, see README)
classes: [CAP, RES]            # classifier outputs in order
crops: both                    # label box and, where one blob lies in it, that blob: positives framed as
                               #   the extractor frames them, so a blob's framing never tells a negative
px_per_cm: 40.0                # estimated from body sizes in these frames (see README)
group_by: run                  # near-duplicate frames of one capture run never straddle folds
run_gap_s: 60                  # a pause longer than this between frames starts a new capture run
holdout: 0.0                   # share of images (whole capture runs with group_by=run) kept out of
                               # training, for predict/evaluate only=<run>/holdout.txt
exclude:                       # frames its README says box capacitors under RES: left out entirely
  - "1_1782669563855"                  # quoted: YAML would read 1_178... as a number
  - "1_1782669573778"
  - "1_1782740507985"
negatives: true                # blobs on no label box: 0 for the class the frame labels, unknown for the
                               #   other (an unboxed part of it may lie there)
exhaustive:                    # its README: each frame boxes every part of ONE class
  "3_*": [CAP]                 # 3_* frames box every capacitor (and no resistor)
  "1_*": [RES]                 # 1_* frames box every resistor (and no capacitor)
audit: data/audits/partscounter.audit.json  # our audit of these frames with the studio's review
                               #   queue (README): the frames it lists get its boxes and per-frame exhaustive
                               #   classes; data.audit=null: the labels as shipped
