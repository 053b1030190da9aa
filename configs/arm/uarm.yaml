# arm=uarm: a uArm Swift Pro on USB serial (115200 8N1): `#n G0 X Y Z F` -> `$n ok`, replies matched by n.
# Frame: x forward from the base, y to the left, mm. The moving-check and abort codes are unconfirmed.
defaults:
  - settings/uarm@settings.uarm   # the protocol settings (configs/arm/settings/uarm.yaml)
  - _self_

protocol: uarm              # uArm Swift Pro G-code with sequence numbers
port: /dev/ttyACM0          # device path, socket://host:port, or spy:///dev/ttyACM0?file=traffic.txt
baud: 115200                # the Swift Pro's fixed rate
parity: none                # none | even | odd (8 data bits, 1 stop bit, no flow control)
query_retries: 2            # retries for queries only; a move of unknown outcome is never retried
home: ${.settings.uarm.home_pose}  # where "homing" leaves the tool: the protocol's home pose
limits:                     # every target of a job is checked before anything is sent (reject, never clamp)
  x: [100.0, 340.0]         # box, mm
  y: [-300.0, 300.0]
  z: [-10.0, 160.0]
  reach: [110.0, 370.0]     # min/max horizontal radius from the base axis
  a: null                   # wrist yaw range, degrees; null: no wrist (the yaw is not sent)
transform:                  # workspace cm -> arm mm: arm = scale * R(rotation) * mirror * ws + offset
  offset: [130.0, -150.0]   # arm xy of the workspace origin (top-left image corner)
  rotation_deg: 90.0        # with mirror: workspace y (image down) -> arm x (forward)
  scale: 10.0               # mm per workspace cm
  mirror: true              # flip the workspace y axis first (image y runs down)
  points_ws_cm: null        # or fit from >= 3 pairs: workspace cm points [[x, y], ...]
  points_arm: null          #   ... and the arm xy each was touched at
  file: null                # or an arm transform file (the studio's hand-eye page writes one): it
                            #   wins over the numbers above; on arm=sim those stay where the parts lie
bins:                       # place position per label (x, y, z); labels without a bin are left alone
  CAP: [150.0, 200.0, 40.0]
  RES: [150.0, -200.0, 40.0]
heights:
  travel_z: 80.0            # rise to this before moving to a new pick
  approach_z: 30.0          # hover above the pick before descending
  pick_z: 0.0               # gripper height that grips an object on the table
  lift_z: 60.0              # height after gripping and after releasing
speed: 3000.0               # requested feed, mm/min (descents and lifts use slow_share of it)
speed_cap: 5000.0           # never exceeded; a planned move above it is rejected
slow_share: 0.5             # share of `speed` used near the table and the bins
orient: true                # grip across the body (a detection's angle_deg); false: today's fixed yaw
home_yaw: 0.0               # wrist yaw at home and after every place; inside limits.a
carry_yaw: home             # home: the wrist turns back on the carry; grip: keeps the grip's yaw until the part is let go
