# arm=acl: a SCORBOT Controller-A/B (ER-V, ER-VII, ER-IX) taking ACL text over RS-232: 9600 8N1, CR.
# The ER-4U's USB controller does not speak this: run a bridge on its PC that accepts these lines
# (see the README). Prompt and completion texts are unconfirmed: check them on your controller.
defaults:
  - _self_
  - settings/acl@settings.acl   # the protocol settings, shared with arm=sim

protocol: acl               # ACL text commands
port: /dev/ttyS0            # RS-232 device, or socket://bridge-pc:port for a bridge
baud: 9600                  # Controller-A/B default
parity: none                # none | even | odd (8 data bits, 1 stop bit, no flow control)
query_retries: 2            # retries for queries only; a move of unknown outcome is never retried
settings:                   # by protocol; from settings/acl.yaml (the defaults above)
home: [0.0, 150.0, 150.0]   # where homing leaves the tool (x, y, z); the first pick starts there
limits:                     # every target of a job is checked before anything is sent (reject, never clamp)
  x: [-300.0, 300.0]        # box, mm
  y: [60.0, 400.0]
  z: [-5.0, 200.0]
  reach: [60.0, 420.0]      # min/max horizontal radius from the base axis; null for a gantry
  a: [-90.0, 90.0]          # wrist yaw (roll R), degrees; null: no wrist (picks keep one yaw)
transform:                  # workspace cm -> arm mm: arm = scale * R(rotation) * mirror * ws + offset
  offset: [-150.0, 120.0]   # arm xy of the workspace origin (top-left image corner)
  rotation_deg: 0.0         # workspace x axis direction in the arm frame
  scale: 10.0               # mm per workspace cm
  mirror: false             # flip the workspace y axis first (image y runs down)
  points_ws_cm: null        # or fit from >= 3 pairs: workspace cm points [[x, y], ...]
  points_arm: null          #   ... and the arm xy each was touched at
  file: null                # or an arm transform file (the studio's hand-eye page writes one): it
                            #   wins over the numbers above; on arm=sim those stay where the parts lie
bins:                       # place position per label (x, y, z); labels without a bin are left alone
  CAP: [-250.0, 80.0, 40.0]
  RES: [250.0, 80.0, 40.0]
heights:
  travel_z: 80.0            # rise to this before moving to a new pick
  approach_z: 30.0          # hover above the pick before descending
  pick_z: 2.0               # gripper height that grips an object on the table
  lift_z: 60.0              # height after gripping and after releasing
speed: 3000.0               # requested feed, mm/min (descents and lifts use slow_share of it)
speed_cap: 3000.0           # never exceeded; a planned move above it is rejected
slow_share: 0.5             # share of `speed` used near the table and the bins
orient: true                # grip across the body (a detection's angle_deg); false: today's fixed yaw
home_yaw: 0.0               # wrist yaw at home and after every place; inside limits.a
carry_yaw: home             # home: the wrist turns back on the carry; grip: keeps the grip's yaw until the part is let go
