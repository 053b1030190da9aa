"""The simulated arm: a controller process behind a pty or socket, its world, and its camera.

  controller.py  the controller process itself (`python -m pickplace.arm.sim`): grbl and acl framing
  world.py       what it moves: position, motion time, gripper, limits, objects and bins
  process.py     starting and stopping that process; its scene from ground truth; the score
  camera.py      a synthetic scene re-rendered without the parts the arm took away

Nothing is imported here, so that starting the controller loads only what it needs.
"""
