"""`python -m pickplace.arm.sim ...`: the simulated controller (see controller.py)."""

from pickplace.arm.sim.controller import main

main()
