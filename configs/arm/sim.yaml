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
