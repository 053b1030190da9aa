# arm=sim (default): the simulated controller (python -m pickplace.arm.sim) on a pty, driven through
# the same pyserial code as a real port. Units: mm and mm/min in the arm's frame (base at 0,0).
# Everything but `port` and `sim` is grbl.yaml's (protocol grbl, line settings, home, limits,
# transform, bins, heights, speeds), so the sim checks the plan a GRBL machine would run; the ACL
# settings come too, for arm.protocol=acl (the simulator speaks grbl and acl).
defaults:
  - grbl                          # protocol: grbl, settings.grbl and the cell's layout
  - settings/acl@settings.acl     # settings.acl, as arm=acl has them
  - _self_

port: sim                   # sim: start the simulated controller; a device path or URL drives a real one
world: point                # point: a grip near a centre takes the part; physics: a pybullet cell (sim.physics)
sim:                        # only for port=sim
  transport: pty            # pty | socket (a TCP socket on 127.0.0.1)
  time_scale: 0.0           # simulated seconds per real second (0: instant; 1: real time)
  homing_s: 2.0             # simulated homing duration
  max_feed: 6000.0          # mm/min: the simulated GRBL machine's max rate (acl: settings.acl.max_speed)
  grip_radius: 6.0          # mm: an object whose centre is this close to the jaws is gripped
  bin_radius: 30.0          # mm: a drop this close to a bin lands in it
  grip_z_tol: 5.0           # mm: the point world grips a part only this close to its height
  echo: false               # acl only: echo each command, as a Controller-A terminal does
  physics:                  # only for world=physics (pickplace/arm/sim/physics.py); units mm, N, s
    hz: 480.0               #   physics steps per simulated second (small parts need short steps)
    clear_z: 25.0           #   above this nothing can be touched: an empty gripper jumps there
    table_friction: 0.4     #   a part on the table (and on another part)
    rolling: 0.2            #   mm: rolling and spinning resistance (leads and flats stop a roll)
    wrist_deg_s: 180.0      #   how fast the wrist turns
    accel: 2000.0           #   mm/s^2: the motion controller's acceleration (a part feels it)
    arm_base: [0.0, -140.0] #   where the xArm 6's base axis stands in the arm frame (its IK)
    tool_mm: 120.0          #   flange to tool point, mm
    moved_mm: 1.0           #   a part that moved more than this untouched was disturbed
    ik_samples: 4           #   points inside each move checked by inverse kinematics too
    iters: 50               #   solver iterations a step (20 lets thin parts squeeze through the pads)
    jaws:                   #   the parallel gripper
      opening: 11.0         #     mm between the pads when open (the widest can is 8 mm)
      pad_w: 4.0            #     mm, pad width across the closing direction
      pad_t: 3.0            #     mm, pad thickness along it
      pad_h: 20.0           #     mm the pads reach down
      tip: 1.5              #     the tool point's height above the pads' lower ends, mm
      squeeze: 0.5          #     N, each pad's closing force
      close_speed: 40.0     #     mm/s
      friction: 0.8         #     pad rubber on a part
      press: 1.5            #     N the tool pushes down with on what it lands on (a sprung tool)
      torsion: 1.0          #     mm: the pads' contact patch resists a part turning about the grip
  faults:                   # fault injection (tests): the N+1-th command gets the fault; null: none
    fail_after: null        #   an error reply
    alarm_after: null       #   an unprompted alarm after command N
    garbage_after: null     #   garbage bytes instead of the reply
    silent_after: null      #   no reply at all (a timeout)
    disconnect_after: null  #   the line goes away
