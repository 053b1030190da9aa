"""Settings of the `robust` extractor (pickplace/vision/robust/), one field per stage setting,
and the preset for the real partscounter photos.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from pickplace import config_default
from pickplace.vision.settings import check, default


@dataclass(frozen=True)
class RobustConfig:
    """One field per stage setting; lengths in cm, so one setting serves any camera distance.
    Each default is configs/extractor/robust.yaml's and each range the schema's
    (vision/settings.py); the comments here say why each stage works as it does."""

    # Process at this fraction of the frame: 4x fewer pixels at 0.5, and a 2.3 mm resistor body
    # is still ~4 px wide at 38 px/cm, wider than the lead opening below.
    work_scale: float = default("robust", "work_scale")
    # 1. workspace. "auto": find the bright tray (a frame that is all workspace, as the
    # synthetic sheet, comes back whole); "full": the frame is the workspace and its border the
    # workspace edge; "none": no workspace at all, so no edge rejection either.
    workspace: str = default("robust", "workspace")
    # Workspace pixels reach this fraction of the frame's bright level (its brightest 10 %):
    # the tray under uneven light stays above it, the desk and skin fall below. It is also the
    # floor under the background estimate, so a dark thing too wide for it is still dark.
    workspace_rel: float = default("robust", "workspace_rel")
    # Shrink the tray's outline by this much: drops a moulded wall that looks like parts.
    workspace_margin_cm: float = default("robust", "workspace_margin_cm")
    # Close the tray's outline across gaps this wide: parts lying across it.
    workspace_close_cm: float = default("robust", "workspace_close_cm")
    # A bright region covering this share of the frame means the frame IS the workspace.
    workspace_full_share: float = default("robust", "workspace_full_share")
    # 2. foreground. "contrast": darker than the surface or colourful; "edges": Canny, closed
    # and filled (the paper's idea); "both": their union.
    foreground: str = default("robust", "foreground")
    # The background closing's diameter: wider than any body, so bodies vanish from it.
    background_cm: float = default("robust", "background_cm")
    # Faint: this much darker than the local surface (relative) is part of something.
    dark_rel: float = default("robust", "dark_rel")
    # Core: this much darker is surely body; shadows and the tray's texture never get there.
    # A faint region holding a core is trimmed to near its cores. <= dark_rel: no cores.
    core_dark_rel: float = default("robust", "core_dark_rel")
    # ... trimmed to within this distance of its cores (about a soft shadow's width).
    core_reach_cm: float = default("robust", "core_reach_cm")
    # Colour counts as core: this many grey levels more colourful (max - min of B, G, R) than
    # the surface's median. Catches beige resistors and orange ceramics that are barely
    # darker; shadows and leads are grey. <= 0 turns colour off.
    chroma_above: float = default("robust", "chroma_above")
    # "edges": close the Canny outlines across gaps this wide before filling them.
    edge_close_cm: float = default("robust", "edge_close_cm")
    # 3. leads. Opening diameter: wider than a lead (0.5 mm wire, blurred to ~1 mm) and
    # narrower than the thinnest body (a 1/4 W resistor, 2.3 mm).
    lead_open_cm: float = default("robust", "lead_open_cm")
    # Then a closing this wide rejoins a body cut by a light band, stripe or glint.
    join_cm: float = default("robust", "join_cm")
    # 4. split. "dents": cut inward from the outline's deepest dent; "necks": distance-
    # transform markers + watershed at narrow necks; "none": blobs stay whole.
    split: str = default("robust", "split")
    # Only blobs this large are tried (the smallest pair of touching resistors is ~0.3). A core
    # up to this size is one body's, so its convex hull counts as body (a can's light top).
    split_min_area_cm2: float = default("robust", "split_min_area_cm2")
    # "dents": a dent this deep means two bodies; one body's outline noise stays under it.
    split_dent_cm: float = default("robust", "split_dent_cm")
    # ... or two facing dents, each half that deep, together this deep (a pair's waist).
    split_waist_cm: float = default("robust", "split_waist_cm")
    # ... and each piece it leaves is at least this convex (area / hull area): a cut that
    # leaves shards was the dent of one odd-shaped body (a can's ring around its light top).
    split_solidity: float = default("robust", "split_solidity")
    # A lone dent (no dent facing it) in a blob no larger than one body (split_one_body_cm2)
    # is cut only if the blob is less convex than this: a standing can whose light top leaves a
    # notch in its outline is one body. >= 1: always cut.
    split_lone_solidity: float = default("robust", "split_lone_solidity")
    # One body's area at most, cm^2 (a standing can ~0.3, a lying 5 x 11 mm can ~0.55).
    split_one_body_cm2: float = default("robust", "split_one_body_cm2")
    # "necks": the neck is at most this fraction of the thinner body's width ...
    split_neck: float = default("robust", "split_neck")
    # ... and each body's half-width at least this.
    split_min_radius_cm: float = default("robust", "split_min_radius_cm")
    # 5. filter, in cm: a 1/4 W resistor body is ~0.15 cm^2, a lying 5 x 11 mm can ~0.55.
    min_area_cm2: float = default("robust", "min_area_cm2")
    max_area_cm2: float = default("robust", "max_area_cm2")
    min_side_cm: float = default("robust", "min_side_cm")
    max_side_cm: float = default("robust", "max_side_cm")
    # ... and no longer than this many times its width (rotated box): a strip along the tray's
    # wall is a wall. A 1/4 W resistor body is under 3:1. <= 0: no limit.
    max_aspect: float = default("robust", "max_aspect")
    # A blob too big for the filter gets a second lead opening this many times wider (<= 1: no).
    reopen: float = default("robust", "reopen")
    # Drop blobs touching the workspace edge (parts cut by a hand or the frame). Off by
    # default: a part cut by the edge still has most of its body, and its centre is near.
    reject_edge: bool = default("robust", "reject_edge")

    def __post_init__(self) -> None:  # the command line's rules, for a library caller too
        check("robust", dataclasses.asdict(self))


# partscounter's scale, as `workspace=partscounter` has it (configs/workspace/partscounter.yaml
# says how it was measured): for a library caller of the preset below.
PARTSCOUNTER_PX_PER_CM = config_default(("workspace", "partscounter.yaml"), "px_per_cm")
# The defaults were chosen on the synthetic scenes and on partscounter together (there is no
# hold-out), and serve both; the preset names them for this data so that a later change to
# either stays visible.
ROBUST_PARTSCOUNTER = RobustConfig()
