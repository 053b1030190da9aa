# The frame is the workspace at one calibrated scale (pickplace/vision/locate.py).
px_per_cm: 37.79527559055118   # 96/2.54, one pixel at 96 DPI; the paper's 37.875 is a typo of it
size_cm: null                  # [w, h]: resize the frame to the workspace first (eq. 1-2); null: as is
corners_px: null               # [[x, y] x 4] TL, TR, BR, BL workspace corners in the frame -> homography
calibration: null              # a file from `python -m pickplace.calibrate` (4 ArUco markers): its
                               #   homography maps pixels to cm and its scale replaces px_per_cm;
                               #   frames must have its image_size; not with corners_px
