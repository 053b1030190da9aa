# The built-in synthetic workspace (python -m pickplace.data.synth); made on first use if missing.
name: synthetic                # logged with every run; picks the hint when the root is missing
root: data/synthetic           # YOLO dataset root (relative: to the working dir, then the repo)
split: train                   # split whose images give the classifier's crops
scene_split: scenes            # split of cluttered scenes for extraction and evaluation
classes: [CAP, RES]            # classifier outputs in order (the paper: capacitor = 1, resistor = 2)
crops: both                    # both: each object's label box and its extractor blob (one model
                               #   for label boxes and scenes) | extractor: the blob only (the
                               #   paper's way, Table 1) | labels: the label box only
px_per_cm: 37.79527559055118   # the dataset's scale (96/2.54), for extractors that filter by size in cm
group_by: none                 # folds keep groups whole: none | run (capture runs from frame timestamps)
run_gap_s: 60                  # with group_by=run: a pause longer than this starts a new capture run
holdout: 0.0                   # share of images (whole capture runs with group_by=run) kept out of
                               # training, for predict/evaluate only=<run>/holdout.txt
exclude: []                    # image names (stems) left out entirely, e.g. known label errors
negatives: true                # also crop the extractor's blobs on no label box (0 for the classes the
                               #   frame labels in full) and boxes of other classes (0 for all), so the
                               #   classifier learns to reject; false: the paper's two-class crops
exhaustive: all                # which classes each frame labels in full: all | {pattern: [classes]}
audit: null                    # corrections from the studio (pickplace.studio): the frames it lists get its
                               #   boxes and per-frame exhaustive classes; null: the labels as shipped
