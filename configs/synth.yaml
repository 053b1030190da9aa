# python -m pickplace.data.synth — the built-in synthetic workspace (the paper's setup, NOTES.md).
# Writes a YOLO-layout dataset: data.yaml, images/<split>/, labels/<split>/, meta/<split>.json.
defaults:
  - _self_                   # first, so that a look (below) may change the counts and `out`
  - look: paper              # paper: the paper's white sheet (Table 1, the demo) | tray: a phone's
                             #   view of a parts tray on a desk, randomised (configs/look/tray.yaml)
  - override hydra/job_logging: stdout   # log to the terminal only: a dataset run leaves no log files

out: data/synthetic          # dataset root; written to a temp folder, then swapped in whole
seed: 0                      # same seed and settings -> byte-identical labels and meta
n_train: 312                 # split 'train': single parts on white, half CAP half RES (paper: 312)
n_train_other: 104           # and after them, single OTHER parts (class 2): what "neither" looks like
n_scenes: 32                 # split 'scenes': cluttered test scenes (paper: 32)
n_scene_objects: 448         # CAP + RES objects over all scenes, >= 1 per scene (paper: 448)
touch_share: 0.1             # share of scene objects placed touching or overlapping a neighbour
distractors_per_scene: 3     # transistors/diodes added per scene, class OTHER (id 2), not counted above
workspace_cm: [30.0, 20.0]   # scene workspace width, height in cm (eq. 1-2 turn it into pixels)
train_size_cm: [5.0, 3.75]   # training photo width, height in cm
gap_cm: 0.15                 # least gap between bodies that are not meant to touch
markers: false               # scenes: print ArUco markers 0-3 (aruco_4x4_50) at the workspace
                             #   corners, as `python -m pickplace.calibrate` wants them; look=paper
                             #   then shows the sheet on a desk with a white border (see look.tilt_deg);
                             #   look=tray puts them on white labels, the workspace centred in view
marker_cm: 3.0               # the markers' side, black border included (calibrate's marker_cm)
# A scene whose parts, kept gap_cm apart, would need over half the workspace is refused at once
# (the message gives the areas); one that fits but leaves a part no spot is laid out afresh.
px_per_cm: 37.79527559055118 # one calibrated scale, 96/2.54 (the paper's 37.875 is a typo)

hydra:
  output_subdir: null        # no .hydra folder: the dataset's meta records its settings
  run:
    dir: .                   # nothing is written outside `out`
