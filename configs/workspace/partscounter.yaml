# The partscounter phone frames: the tray seen from ~40 px/cm, from the found bodies' rotated
# boxes (median long sides; blur and shadow widen the short sides), good to about 10 %.
px_per_cm: 40.0          # lying 5 x 11 mm cans measure ~43 px long, 6.3 mm resistors ~28 px
size_cm: null            # the frame is used as is
corners_px: null         # no marked corners
calibration: null        # no marker calibration (see configs/workspace/default.yaml)
