# python -m pickplace.predict — classified detections JSONL with an export folder (no torch).
defaults:
  - extractor: null          # null: the extractor the model was trained with (from the export)
  - workspace: null          # null: the export's workspace scale; or e.g. workspace=partscounter
  - _self_
  - override hydra/job_logging: stdout   # terminal only

weights: null                # an export folder (model.onnx + pickplace.json): required
source: null                 # an image, a folder of images, or a YOLO dataset root: required
split: null                  # for a YOLO root: the split to read (default: scenes, else the first)
only: null                   # a file of image names (e.g. a run's holdout.txt): process just those
audit: null                  # with detector=labels: an audit file (pickplace.studio) whose boxes replace
                             #   the label files' for the frames it lists
detector: auto               # auto: learned for a heatnet export, else pipeline | pipeline: extract, then
                             #   classify | labels: classify the label boxes | learned: heatnet (task=detect)
classifier: null             # with a heatnet export: a classifier export that relabels its boxes (its
                             #   reject says OTHER); null: the heatmap's class
out: experiments/predict/detections.jsonl   # the JSONL written (atomically, when all is done)
save_images: false           # also write annotated copies (boxes, labels, scores, cm) to <out stem>_images/
threads: 1                   # onnxruntime threads (1: the deployed robot PC's one core)
workspace:                   # over the export's workspace (or the group chosen above):
  calibration: null          #   a file from `python -m pickplace.calibrate`: the camera's pixels
                             #   -> cm by its homography, at its scale; frames of its size only
reject:                      # "neither class" -> label OTHER (deploy leaves it on the table)
  enabled: true              #   false: the plain argmax, as the paper does (every blob is CAP or RES)
  threshold: null            #   one threshold for every class; null: the export's own (pickplace.json);
                             #   with a heatnet export and no classifier: its one peak threshold

hydra:
  output_subdir: null        # no .hydra folder
  run:
    dir: .                   # nothing written but `out` and its siblings
