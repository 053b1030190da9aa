# python -m pickplace.data.bake data=... data.audit=FILE out=DIR — a dataset with its audit applied,
# as a plain YOLO copy any other tool reads: data.yaml, images/<split>/ (copied), labels/<split>/.
defaults:
  - data: synthetic            # the dataset to bake (data=partscounter, data=yolo data.root=PATH ...)
  - _self_
  - override hydra/job_logging: stdout   # terminal only

out: data/baked                # the copy's root; built beside itself and swapped in whole

hydra:
  output_subdir: null          # no .hydra folder
  run:
    dir: .                     # nothing written outside `out`
