# python -m pickplace.data.preview — pictures of a dataset for a person to look at.
defaults:
  - _self_
  - override hydra/job_logging: stdout   # terminal only

root: data/synthetic          # a dataset written by pickplace.data.synth (needs its meta/)
out: data/synthetic/preview   # where train_montage.png and scene_annotated.png land
scene: 0                      # which scene to annotate
stages: [paper, robust]       # extractors whose stage pictures (Figs. 3-8) are tiled for that scene

hydra:
  output_subdir: null         # no .hydra folder
  run:
    dir: .                    # nothing written outside `out`
