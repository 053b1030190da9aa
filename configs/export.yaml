# python -m pickplace.export — a trained run as a deployable folder (ONNX + metadata).
defaults:
  - _self_
  - override hydra/job_logging: stdout   # terminal only

run: null                    # a training run folder holding model.pt: required
out: checkpoints/export      # the export folder, written beside itself and swapped in whole
opset: 17                    # ONNX opset of model.onnx

hydra:
  output_subdir: null        # no .hydra folder
  run:
    dir: .                   # nothing written but `out`
