"""Decoding and normalising images: everything downstream sees HxWx3 uint8 BGR.

The paper photographs components on a white sheet, so a transparent pixel is white here (alpha is
composited on white), not black as a plain channel drop would make it.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def _to_uint8(img: np.ndarray, name: str) -> np.ndarray:
    if img.dtype == np.uint8:
        return img
    if img.dtype == np.bool_:
        return img.astype(np.uint8) * 255
    if img.dtype == np.uint16:
        # Same rule as MATLAB im2uint8 for uint16: round(x * 255 / 65535).
        return np.floor(img.astype(np.float64) * (255.0 / 65535.0) + 0.5).astype(np.uint8)
    if np.issubdtype(img.dtype, np.floating):
        if not np.all(np.isfinite(img)):
            raise ValueError(f"{name}: float image holds NaN or Inf")
        # Floats are taken as intensities in [0, 1] (the MATLAB convention); clip what strays.
        return np.floor(np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    raise ValueError(f"{name}: unsupported dtype {img.dtype} (want uint8, uint16, bool or float)")


def as_bgr8(img: np.ndarray, name: str = "image") -> np.ndarray:
    """Any decoded image (gray, HxWx1, BGR, BGRA; uint8/uint16/float/bool) -> HxWx3 uint8 BGR."""
    img = np.asarray(img)
    if img.size == 0:
        raise ValueError(f"{name}: empty image (shape {img.shape})")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        g = _to_uint8(img, name)
        return np.repeat(g[:, :, None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"{name}: unsupported shape {img.shape} (want HxW, HxWx1, HxWx3 or HxWx4)")
    if img.shape[2] == 3:
        return np.ascontiguousarray(_to_uint8(img, name))
    # BGRA: composite on white in float, so alpha 0 -> white and alpha 1 -> the colour itself.
    rgba = _to_uint8(img, name).astype(np.float64)
    alpha = rgba[:, :, 3:4] / 255.0
    out = rgba[:, :, :3] * alpha + 255.0 * (1.0 - alpha)
    return np.floor(out + 0.5).astype(np.uint8)


def _truncated_jpeg(data: np.ndarray) -> bool:
    """libjpeg decodes a cut-off JPEG into a half-grey picture with only a warning; catch it here.

    Entropy-coded data cannot hold FF D9 (FF bytes are stuffed), so a whole file has an EOI marker
    after its last start-of-scan (FF DA); an EXIF thumbnail's own EOI sits before the main scan.
    """
    raw = data.tobytes()
    if not raw.startswith(b"\xff\xd8"):
        return False
    sos = raw.rfind(b"\xff\xda")
    return sos >= 0 and raw.find(b"\xff\xd9", sos) < 0


def read_image(path: str | Path) -> np.ndarray:
    """Decode an image file to HxWx3 uint8 BGR; raise ValueError naming the file if it cannot."""
    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError as e:
        raise ValueError(f"{path}: cannot decode image ({e.strerror or e})") from None
    if data.size == 0:
        raise ValueError(f"{path}: cannot decode image (empty file)")
    if _truncated_jpeg(data):
        raise ValueError(f"{path}: cannot decode image (truncated JPEG: no end-of-image marker)")
    # IMREAD_UNCHANGED keeps 16-bit depth and alpha so as_bgr8 can treat them properly.
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: cannot decode image (corrupt or unsupported format)")
    return as_bgr8(img, name=str(path))


def write_image(path: str | Path, img: np.ndarray, params: tuple[int, ...] = ()) -> Path:
    """Encode `img` by `path`'s suffix and write it whole (a temp file renamed): a run that is
    stopped mid-write leaves the old picture or none, never half of one."""
    from pickplace.atomic import write_file

    try:
        ok, buf = cv2.imencode(Path(path).suffix or ".png", img, list(params))
    except cv2.error:
        ok = False
    if not ok:
        raise ValueError(f"{path}: OpenCV cannot encode this picture")
    return write_file(path, buf.tobytes())


def write_stages(stages: dict[str, np.ndarray], folder: Path) -> list[Path]:
    """An extractor's stage pictures (`debug()`) as numbered PNGs in pipeline order, masks as
    black and white."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, (name, img) in enumerate(stages.items(), 1):
        p = folder / f"{k:02d}_{name}.png"
        write_image(p, img.astype("uint8") * 255 if img.dtype == bool else img)
        paths.append(p)
    return paths
