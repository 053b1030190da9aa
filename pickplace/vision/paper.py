"""The paper's feature extraction (section III.A, Figs. 3-8) composed from the MATLAB stages.

gray (rgb2gray) -> binary (graythresh + im2bw) -> Canny -> imdilate (rectangle) -> imfill holes
-> 8-connected blobs with bounding boxes.

MATLAB's even 16-tap Canny filter puts each edge on the lower-index side of its step, so a box
from this pipeline sits half a pixel up and left of the part (its centre, eq. 10-11, too).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

from pickplace.vision.blobs import find_blobs
from pickplace.vision.canny import canny_fast, canny_matlab
from pickplace.vision.grayscale import rgb2gray
from pickplace.vision.image import as_bgr8
from pickplace.vision.morphology import dilate_rect, fill_holes
from pickplace.vision.otsu import graythresh, im2bw
from pickplace.vision.settings import check, default
from pickplace.vision.types import Blob

STAGES = ("gray", "binary", "edges", "dilated", "filled", "boxes")


@dataclass(frozen=True)
class PaperConfig:
    """Settings of the paper extractor; the defaults reproduce it as closely as the text allows.

    canny_input: "binary" (default) runs Canny on the Otsu image, in the order the paper's text
      gives ("once the images are converted to binary, edge detection ... is applied"); "gray"
      runs it on the grey image. Binary won clearly on the 32 default synthetic scenes
      (pickplace.data.synth, 448 parts; a part counts as found at box IoU >= 0.5): found 76 %
      with 65 % of blobs real, against 15 % and 2 % for gray. On a mostly empty white frame
      MATLAB's automatic threshold (70 % of pixels are non-edges) lands inside the sensor noise,
      so Canny on grey draws noise edges everywhere, which the dilation joins into big blobs;
      Otsu removes that noise and Canny only sees the outlines. Binary loses what Otsu loses:
      parts lighter than the level (pale leads, beige bands) and, in frames with very few
      parts, the background itself is split by its lighting gradient (visible in Fig. 4 terms
      as large false blobs).
    canny: "matlab" (edge.m, exact) or "fast" (OpenCV suppression, ~4x quicker).
    dilate: strel('rectangle', [rows cols]); 3x3 closes 1-px gaps in an outline (5x5 merged
      neighbours: found 74 %; 2x2 left gaps: 73 %).
    min_area_px: filled blobs smaller than this are specks (noise edges after dilation); 150
      px (a 12x12 patch; the smallest part body is ~20x20 at 37.8 px/cm) raised the share of
      real blobs from 49 % (at 60) to 65 % without losing a part; 250 starts losing them.
    max_area_frac: a blob whose box covers more of the frame than this is not a component
      (the sheet's edge or a shadow at the frame border) and is dropped.
    """

    canny_input: str = default("paper", "canny_input")
    canny: str = default("paper", "canny")
    sigma: float = default("paper", "sigma")
    dilate: tuple[int, int] = default("paper", "dilate")
    min_area_px: int = default("paper", "min_area_px")
    max_area_frac: float = default("paper", "max_area_frac")
    gray_weights: str = default("paper", "gray_weights")

    def __post_init__(self) -> None:  # the command line's rules, for a library caller too
        check("paper", dataclasses.asdict(self))


def draw_boxes(bgr: np.ndarray, blobs: list[Blob]) -> np.ndarray:
    """The frame with each blob's box in red (the paper's Fig. 8)."""
    out = bgr.copy()
    for b in blobs:
        x, y, w, h = b.bbox
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 1)
    return out


def extract_paper(bgr: np.ndarray, cfg: PaperConfig = PaperConfig(), debug: bool = False):
    """Blobs of the objects in a workspace frame, by the paper's pipeline.

    Returns list[Blob] (bwlabel order), or with debug=True (blobs, stages) where stages maps
    "gray", "binary", "edges", "dilated", "filled" (HxW uint8 / bool) and "boxes" (HxWx3 BGR).
    """
    bgr = as_bgr8(bgr, "extract_paper")
    gray = rgb2gray(bgr, cfg.gray_weights)
    binary = im2bw(gray, graythresh(gray))
    canny = canny_matlab if cfg.canny == "matlab" else canny_fast
    edges, _ = canny(binary if cfg.canny_input == "binary" else gray, cfg.sigma)
    dilated = dilate_rect(edges, cfg.dilate)
    filled = fill_holes(dilated)
    h, w = gray.shape
    blobs = [b for b in find_blobs(filled, min_area=cfg.min_area_px)
             if b.bbox[2] * b.bbox[3] <= cfg.max_area_frac * h * w]
    if not debug:
        return blobs
    stages = {"gray": gray, "binary": binary, "edges": edges, "dilated": dilated,
              "filled": filled, "boxes": draw_boxes(bgr, blobs)}
    return blobs, stages
