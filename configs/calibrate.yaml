# python -m pickplace.calibrate — fit the camera's pixels -> workspace cm from 4 ArUco markers.
# Convention: marker ids 0, 1, 2, 3 at the workspace's top-left, top-right, bottom-right and
# bottom-left corners, each printed upright (its top edge towards the workspace's top edge) and
# lying inside the workspace with its OUTER corner on the workspace corner; leave white paper
# (a marker cell or more) around each, outside the workspace: ArUco finds the black border by it.
# The file written is taken by extract, predict and deploy as workspace.calibration=FILE.
defaults:
  - _self_
  - override hydra/job_logging: stdout   # terminal only

source: null                # an image file of the workspace, or a camera index (0): required
markers: aruco_4x4_50       # the ArUco dictionary printed (aruco_{4x4,5x5,6x6,7x7}_{50,100,250,1000})
marker_cm: 3.0              # a marker's side in cm, black border included, as measured on the print
workspace:
  size_cm: [30.0, 20.0]     # [w, h] between the markers' outer corners (the synthetic workspace's)
out: experiments/calibrate/calibration.json   # the calibration JSON (written atomically)
print: null                 # FILE.pdf or FILE.png: write the four markers to print instead (no source)
paper: a4                   # the printed page: a4 or letter

hydra:
  output_subdir: null       # no .hydra folder: the file records its settings
  run:
    dir: .                  # nothing written but `out`
