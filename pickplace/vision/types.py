"""The value types that flow between vision stages."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Blob:
    """One found object: an honest pixel box (0-based, numpy convention) and what it was found from.

    `bbox` is `[xmin, ymin, w, h]` with `image[ymin:ymin+h, xmin:xmin+w]` the crop; `center` is the
    paper's eq. 10-11 centre `(xmin + w/2, ymin + h/2)` in pixels. `mask` (optional) is the blob's
    own pixels inside the box, `h x w` bool.
    """

    bbox: tuple[int, int, int, int]
    area: int
    mask: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def center(self) -> tuple[float, float]:
        x, y, w, h = self.bbox
        return (x + w / 2.0, y + h / 2.0)
