"""Driving a pick-and-place arm: planner, limits, protocols, transport, simulator, runner.

Nothing here imports torch: the deployed path runs on a small robot PC.
"""
