# arm.settings.uarm: uArm Swift Pro protocol settings (pickplace/arm/protocols/uarm.py), read by
# arm=uarm. The moving-check and abort codes are unconfirmed: check your firmware.
home_pose: [200.0, 0.0, 150.0]  # no homing cycle (absolute encoders): "homing" moves here
grip_close: M2232 V1    # gripper close (M2231 V1 for the suction cup)
grip_open: M2232 V0     # gripper open
moving_query: M2200     # asks whether the arm still moves (unconfirmed on firmware 4.x)
moving_re: '\bV1\b'     # a reply to moving_query meaning "still moving"
abort_line: M2019       # sent on a fault to stop the arm (unconfirmed: detach motors)
grip_dwell_s: 0.5       # seconds for the gripper to move
reply_s: 2.0            # seconds to wait for `$n ok`
home_s: 30.0            # seconds for the move to the home pose
startup_s: 5.0          # seconds to wait for the first reply
motion_margin: 2.0      # a wait for motion may take this many times the estimated time (+1 s)
