# python -m pickplace.deploy — frame -> detections -> plan -> arm (no torch). See configs/arm/*.yaml.
defaults:
  - arm: sim                 # sim (default: the simulated controller on a pty) | grbl | acl | uarm
  - extractor: null          # null: the extractor the model was trained with (from the export)
  - workspace: null          # null: the export's workspace scale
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
