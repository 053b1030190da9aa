# python -m pickplace.data.gap — real photos beside synthetic data: crops of each class, body sizes.
defaults:
  - _self_
  - override hydra/job_logging: stdout   # terminal only

synth: data/synthetic          # a synthetic dataset root (python -m pickplace.data.synth [look=...])
synth_splits: null             # its splits to read; null: every split its data.yaml lists
real: ../shared/data/partscounter  # real photos in the YOLO layout (relative: to the working dir,
                               #   then the repo); absent: the synthetic side only; null: off
real_splits: null              # as synth_splits, for the real set
real_exclude:                  # real image stems left out: partscounter's README says these box
  - "1_1782669563855"          #   capacitors under RES (as configs/data/partscounter.yaml; quoted:
  - "1_1782669573778"          #   YAML would read 1_178... as a number)
  - "1_1782740507985"
classes: [CAP, RES]            # class names (data.yaml's), one pair of row blocks each
n: 8                           # crops per row block (fewer when a class has fewer boxes)
cols: 8                        # crops per row
cell: 100                      # px: every crop is scaled to a cell this size (8 cols: ~1000 px wide)
margin: 0.3                    # context on each side of a box, a share of its long side
seed: 0                        # which boxes are drawn
out: data/synthetic/preview    # where gap_crops.jpg and gap_sizes.png land

hydra:
  output_subdir: null          # no .hydra folder
  run:
    dir: .                     # nothing written outside `out`
