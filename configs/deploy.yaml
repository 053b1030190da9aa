# python -m pickplace.deploy — frame -> detections -> plan -> arm (no torch). See configs/arm/*.yaml.
defaults:
  - arm: sim                 # sim (default: the simulated controller on a pty) | grbl | acl | uarm
  - extractor: null          # null: the extractor the model was trained with (from the export)
  - workspace: null          # null: the cell decides (arm/workspace.py): on arm=sim each synthetic still's
                             #   own meta, else the export's scale, said; NAME: that one for every frame
  - cell: default            # source, looks, safety switches, run folder (configs/cell/default.yaml)
  - _self_
  - override hydra/job_logging: stdout   # terminal only

weights: null                # an export folder (model.onnx + pickplace.json); not needed for a .jsonl source
                             #   (a heatnet export, task=detect, is the learned detector)
threads: 1                   # onnxruntime threads (1: the deployed robot PC's one core)

hydra:
  output_subdir: null        # no .hydra folder
  run:
    dir: .                   # nothing written but `out`
