"""Driving a pick-and-place arm, floor by floor: types (a pick's moves) <- planner, limits,
protocols, transport <- runner (safety, journal) <- cell (session, job, looking again, summary),
fed by source (stills, video, camera, detections); sim/ is the simulated controller.

Nothing here imports torch (the deployed path runs on a small robot PC), nor any entry point.
"""
