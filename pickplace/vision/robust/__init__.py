"""The `robust` extractor for real, cluttered photos (see pipeline.py for its stages).

config.py   its settings (`RobustConfig`) and the partscounter preset
pipeline.py the extractor: frame -> blobs, stage by stage
stages.py   the stages, pure functions over work-scale arrays
split.py    touching bodies cut apart
draw.py     pictures of the stages (`debug=True`)
"""

from pickplace.vision.robust.config import PARTSCOUNTER_PX_PER_CM, ROBUST_PARTSCOUNTER, RobustConfig
from pickplace.vision.robust.draw import draw_blobs
from pickplace.vision.robust.pipeline import extract_robust

__all__ = ["PARTSCOUNTER_PX_PER_CM", "ROBUST_PARTSCOUNTER", "RobustConfig", "extract_robust",
           "draw_blobs"]
