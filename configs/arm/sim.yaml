# arm=sim (default): the simulated controller (python -m pickplace.arm.sim) on a pty, driven through
# the same pyserial code as a real port. Units: mm and mm/min in the arm's frame (base at 0,0).
protocol: grbl              # what the simulated controller speaks: grbl | acl
port: sim                   # sim: start the simulated controller; a device path or URL drives a real one
baud: 115200                # line speed (a pty ignores it; kept to mirror grbl.yaml)
parity: none                # none | even | odd (8 data bits, 1 stop bit, no flow control)
query_retries: 2            # retries for queries only; a move of unknown outcome is never retried
settings:                   # protocol settings, by protocol (pickplace/arm/protocols/*.py)
  grbl:
    grip_close: M3 S1000      # gripper close: the M-code the machine maps to its gripper
    grip_open: M5             # gripper open
    grip_dwell_s: 0.3         # G4 dwell after a gripper command, for the jaws to move
    home_command: $H          # homing cycle, run before any motion
    reply_s: 2.0              # seconds to wait for `ok` to a queued command
    home_s: 120.0             # seconds to wait for homing to end
    startup_s: 5.0            # seconds to wait for the banner after a soft reset
    motion_margin: 2.0        # a wait for motion may take this many times the estimated motion time
  acl:
    prompt_re: '^>\s*$'      # a reply line that is the prompt (unconfirmed: configurable)
    prompt_token: '>'       # how the prompt begins (it ends no line)
    done_re: '^Done\.?$'     # completion of HOME / MOVED / OPEN / CLOSE (unconfirmed)
    error_re: '^\*\*\*|(?i:^error)'   # an error line
    point: P1               # the point variable each move redefines with SETPVC
    max_speed: 6000.0       # mm/min at SPEED 100 (the speed cap becomes a SPEED percentage)
    grip_waits: true        # OPEN/CLOSE answer a completion before the prompt
    reply_s: 3.0            # seconds to wait for the prompt
    home_min: 5.0           # minutes to wait for HOME
    startup_s: 5.0          # seconds to wait for a prompt at start
    motion_margin: 2.0      # a MOVED may take this many times its estimated time (+1 s)
home: [0.0, 150.0, 150.0]   # where homing leaves the tool (x, y, z); the first pick starts there
limits:                     # every target of a job is checked before anything is sent (reject, never clamp)
  x: [-300.0, 300.0]        # box, mm
  y: [60.0, 400.0]
  z: [-5.0, 200.0]
  reach: [60.0, 420.0]      # min/max horizontal radius from the base axis; null for a gantry
transform:                  # workspace cm -> arm mm: arm = scale * R(rotation) * mirror * ws + offset
  offset: [-150.0, 120.0]   # arm xy of the workspace origin (top-left image corner)
  rotation_deg: 0.0         # workspace x axis direction in the arm frame
  scale: 10.0               # mm per workspace cm
  mirror: false             # flip the workspace y axis first (image y runs down)
  points_ws_cm: null        # or fit from >= 3 pairs: workspace cm points [[x, y], ...]
  points_arm: null          #   ... and the arm xy each was touched at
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
sim:                        # only for port=sim
  transport: pty            # pty | socket (a TCP socket on 127.0.0.1)
  time_scale: 0.0           # simulated seconds per real second (0: instant; 1: real time)
  homing_s: 2.0             # simulated homing duration
  grip_radius: 6.0          # mm: an object whose centre is this close to the jaws is gripped
  bin_radius: 30.0          # mm: a drop this close to a bin lands in it
  echo: false               # acl only: echo each command, as a Controller-A terminal does
  faults:                   # fault injection (tests): the N+1-th command gets the fault; null: none
    fail_after: null        #   an error reply
    alarm_after: null       #   an unprompted alarm after command N
    garbage_after: null     #   garbage bytes instead of the reply
    silent_after: null      #   no reply at all (a timeout)
    disconnect_after: null  #   the line goes away
