# Anyone's own dataset in the Ultralytics YOLO layout: data=yolo data.root=PATH
name: yolo                     # logged with every run
root: ???                      # YOLO dataset root (a folder with data.yaml): required
split: train                   # split whose images give the classifier's crops
scene_split: train             # split of scenes for extraction and evaluation
classes: [CAP, RES]            # classifier outputs in order; must be names in data.yaml
crops: labels                  # 'labels' (label boxes) or 'extractor' (the blob inside each box)
px_per_cm: 37.79527559055118   # the images' scale, for extractors that filter by size in cm
group_by: none                 # none | run (capture runs from timestamps in the file names)
run_gap_s: 60                  # with group_by=run: the pause that starts a new run
holdout: 0.0                   # share of images (whole capture runs with group_by=run) kept out of
                               # training, for predict/evaluate only=<run>/holdout.txt
exclude: []                    # image names (stems) left out entirely, e.g. known label errors
negatives: true                # also crop the extractor's blobs on no label box (0 for the classes the
                               #   frame labels in full) and boxes of other classes (0 for all), so the
                               #   classifier learns to reject; false: the paper's two-class crops
exhaustive: all                # which classes each frame labels in full: all | {pattern: [classes]}
audit: null                    # corrections from the studio (pickplace.studio): the frames it lists get its
                               #   boxes and per-frame exhaustive classes; null: the labels as shipped
