# The robust extractor for real cluttered photos (pickplace/vision/robust/). Lengths in cm, at
# the workspace scale (workspace.px_per_cm / data.px_per_cm), so one setting serves any camera.
name: robust
work_scale: 0.5            # process at this fraction of the frame (4x fewer pixels at 0.5)
workspace: auto            # auto: find the bright tray (a frame that is all sheet stays whole) | full | none
workspace_rel: 0.75        # workspace pixels reach this fraction of the frame's brightest-10 % level
workspace_margin_cm: 0.0   # shrink the tray outline by this much (drops a moulded wall)
workspace_close_cm: 1.5    # close the tray outline across gaps this wide (parts lying across it)
workspace_full_share: 0.9  # a bright region this large means the whole frame is the workspace
foreground: contrast       # contrast: darker than the local surface or colourful | edges: Canny + fill | both
background_cm: 1.5         # background estimate: a grey closing wider than any body
dark_rel: 0.15             # faint: this much darker than the local surface (relative)
core_dark_rel: 0.4         # core: this much darker is surely body; faint regions trim to their cores
core_reach_cm: 0.1         # ... to within this distance of a core (a soft shadow's width)
chroma_above: 12.0         # colour counts as core: grey levels more colourful than the surface median
edge_close_cm: 0.1         # foreground=edges: close Canny outlines across gaps this wide
lead_open_cm: 0.12         # lead suppression: opening wider than a lead, narrower than a resistor body
join_cm: 0.2               # then a closing rejoins a body cut by a light band or glint
split: dents               # touching bodies: dents (cut from the outline's dents) | necks (watershed) | none
split_min_area_cm2: 0.25   # only blobs this large are tried for splitting
split_dent_cm: 0.16        # dents: a dent this deep means two bodies
split_waist_cm: 0.2        # ... or two facing dents together this deep
split_solidity: 0.6        # ... and each piece at least this convex (area / hull area)
split_lone_solidity: 0.88  # a lone dent in a one-body-sized blob this convex is a notch: not cut (>= 1: cut)
split_one_body_cm2: 0.45   # ... one body's area at most (a standing can ~0.3, a lying can ~0.55)
split_neck: 0.7            # necks: the neck at most this fraction of the thinner body's width
split_min_radius_cm: 0.08  # necks: each body's half-width at least this
min_area_cm2: 0.05         # size filter: a 1/4 W resistor body is ~0.15 cm^2
max_area_cm2: 2.5          # ... a lying 5 x 11 mm can ~0.55 cm^2
min_side_cm: 0.15          # shortest allowed box side
max_side_cm: 2.0           # longest allowed box side
max_aspect: 5.0            # rotated box at most this elongated (a strip along a wall is a wall); <= 0: off
reopen: 2.0                # an oversized blob gets a second lead opening this many times wider (<= 1: off)
reject_edge: false         # drop blobs touching the workspace edge (parts cut by a hand or the frame)
