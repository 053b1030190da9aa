# arm.settings.grbl: GRBL 1.1 protocol settings (pickplace/arm/protocols/grbl.py), read by
# arm=grbl and arm=sim (whose controller speaks grbl by default).
grip_close: M3 S1000      # gripper close: the M-code the machine maps to its gripper
grip_open: M5             # gripper open
grip_dwell_s: 0.3         # G4 dwell after a gripper command, for the jaws to move
home_command: $H          # homing cycle, run before any motion
setup_lines: [G21, G90]   # sent after homing: millimetres, absolute coordinates
rapid: false              # true: travel moves as G0 (the machine's rapid rate, ignoring the feed)
reply_s: 2.0              # seconds to wait for `ok` to a queued command
home_s: 120.0             # seconds to wait for homing to end
startup_s: 5.0            # seconds to wait for the banner after a soft reset
motion_margin: 2.0        # a wait for motion may take this many times the estimated motion time
