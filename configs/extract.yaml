# python -m pickplace.extract — find every object in images; detections JSONL with labels null.
defaults:
  - extractor: paper        # paper (faithful MATLAB pipeline) | robust (real cluttered photos)
  - workspace: default      # how frame pixels relate to workspace centimetres
  - _self_
  - override hydra/job_logging: stdout   # terminal only

source: null                # an image file, a folder of images, or a YOLO dataset root (required)
split: null                 # for a YOLO root: the split to read (default: scenes, else the first)
only: null                  # a file of image names (one per line): process just those
out: experiments/extract/detections.jsonl   # the JSONL written (atomically, when all is done)
save_images: false          # also write annotated copies to <out stem>_images/
debug: false                # also save stage pictures (paper Figs. 3-8) to <out stem>_debug/
debug_image: 0              # which image (index in the source) the stage pictures show

hydra:
  output_subdir: null       # no .hydra folder: the command line says it all
  run:
    dir: .                  # nothing written but `out` and its siblings
