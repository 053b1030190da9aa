"""The sim's world file: written whole through atomic.py, into a folder it makes."""

from __future__ import annotations

import json

from pickplace.arm.sim.settings import sim_arm, world_settings
from pickplace.arm.sim.world import World, load_scene, save_state


def test_save_state_writes_whole_files_and_makes_the_folder(tmp_path):
    w = World(**world_settings(sim_arm()),
              objects=[{"id": "a#0", "label": "CAP", "xyz": [1.0, 2.0, 2.0], "where": "table"}])
    path = tmp_path / "not" / "yet" / "st.json"  # deploy's out/sim/ may not exist yet
    save_state(path, w)
    w.grip(True)  # nothing under the jaws at home: the state changes only by its gripper
    save_state(path, w)
    assert json.loads(path.read_text())["gripper"] == "closed"
    assert [p.name for p in path.parent.iterdir()] == ["st.json"]  # no temp file left
    again = World(**world_settings(sim_arm()))
    load_scene(path, again)  # a state file is a scene to continue from
    assert again.objects == w.objects and again.closed
