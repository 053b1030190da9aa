"""A phone camera over the table: a tilted view (a homography of the table plane) and its defects.

The table plane is measured in "plane px": cm times the frame's scale, with the origin at the
top-left of the view the camera would have without tilt. A camera turned about its own centre by
a rotation R maps image points by K R K^-1 (K: the pinhole intrinsics), so a tilted view of the
plane is that homography applied to the untilted one; it is re-centred so that the frame's centre
still sees the plane's centre. Parts are drawn by mapping each image pixel back onto the plane
(`plane_grid`), so their edges stay exact and their boxes are those of the drawn bodies.
"""

from __future__ import annotations

import cv2
import numpy as np


def tilt_homography(
    size: tuple[int, int], tilt_deg: float, azimuth: float, fov_deg: float = 68.0
) -> np.ndarray:
    """Plane px -> image px for a camera tilted by `tilt_deg` towards `azimuth` (radians).

    `size` is the image (width, height); `fov_deg` the horizontal field of view (a phone's ~68).
    """
    w, h = size
    f = 0.5 * w / np.tan(np.radians(fov_deg) / 2)
    k = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]])
    axis = np.array([np.cos(azimuth), np.sin(azimuth), 0.0]) * np.radians(tilt_deg)
    r, _ = cv2.Rodrigues(axis)
    m = k @ r @ np.linalg.inv(k)
    c = m @ np.array([w / 2, h / 2, 1.0])
    shift = np.array([[1, 0, w / 2 - c[0] / c[2]], [0, 1, h / 2 - c[1] / c[2]], [0, 0, 1]])
    m = shift @ m
    return m / m[2, 2]


def apply(m: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map points (arrays of the same shape) by the homography `m`."""
    d = m[2, 0] * x + m[2, 1] * y + m[2, 2]
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2]) / d, (m[1, 0] * x + m[1, 1] * y + m[1, 2]) / d


def plane_grid(m_inv: np.ndarray, ys: slice, xs: slice) -> tuple[np.ndarray, np.ndarray]:
    """The plane points (plane px) that the pixel centres of an image window look at."""
    y, x = np.mgrid[ys, xs].astype(np.float64)
    px, py = apply(m_inv, x + 0.5, y + 0.5)
    return px.astype(np.float32), py.astype(np.float32)


def local_scale(m: np.ndarray, x: float, y: float) -> float:
    """Image px per plane px around a plane point: the square root of the Jacobian's determinant."""
    e = 0.5
    u, v = apply(m, np.array([x, x + e, x]), np.array([y, y, y + e]))
    jx, jy = (u[1] - u[0], v[1] - v[0]), (u[2] - u[0], v[2] - v[0])
    return float(np.sqrt(abs(jx[0] * jy[1] - jx[1] * jy[0]))) / e


def image_window(m: np.ndarray, cx: float, cy: float, r: float, size: tuple[int, int]):
    """The image window (rows, cols) that holds the plane disc of radius r at (cx, cy), or None."""
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    x, y = apply(m, cx + r * np.cos(ang) * 1.42, cy + r * np.sin(ang) * 1.42)
    w, h = size
    x0, x1 = max(int(np.floor(x.min())), 0), min(int(np.ceil(x.max())), w)
    y0, y1 = max(int(np.floor(y.min())), 0), min(int(np.ceil(y.max())), h)
    if x0 >= x1 or y0 >= y1:
        return None
    return slice(y0, y1), slice(x0, x1)


def motion_kernel(length: float, angle: float) -> np.ndarray:
    """A normalised line kernel: the smear of a camera moving `length` px along `angle`."""
    n = max(int(np.ceil(length)) | 1, 3)
    k = np.zeros((n, n), np.float32)
    c = n // 2
    d = np.array([np.cos(angle), np.sin(angle)]) * length / 2
    # Centred on the kernel's middle (filter2D's anchor), and made point-symmetric about it (an
    # anti-aliased line is not, to a third of a pixel): the smear must not move the image, or
    # every box and centre of the frame would be off by pixels.
    cv2.line(k, (int(round((c - d[0]) * 16)), int(round((c - d[1]) * 16))),
             (int(round((c + d[0]) * 16)), int(round((c + d[1]) * 16))), 1.0, 1, cv2.LINE_AA,
             shift=4)
    k += k[::-1, ::-1].copy()
    return k / k.sum()


def photo(rng: np.random.Generator, img: np.ndarray, look) -> np.ndarray:
    """A phone's rendering of the light field: white balance, exposure, vignetting, focus and
    motion blur, sensor noise -> uint8 (the JPEG quality is drawn by the caller)."""
    h, w = img.shape[:2]
    gain = (rng.uniform(*look.white_balance, 3) * rng.uniform(*look.exposure)).astype(np.float32)
    yy = ((np.arange(h, dtype=np.float32) - h / 2) / (h / 2)) ** 2
    xx = ((np.arange(w, dtype=np.float32) - w / 2) / (w / 2)) ** 2
    vig = 1 - np.float32(look.vignette * rng.uniform(0, 1) / 2) * (yy[:, None] + xx[None, :])
    img *= cv2.merge([vig * g for g in gain])
    img = cv2.GaussianBlur(img, (0, 0), rng.uniform(*look.focus_blur))
    if rng.random() < look.motion_blur_share:
        k = motion_kernel(rng.uniform(*look.motion_blur_px), rng.uniform(0, np.pi))
        img = cv2.filter2D(img, -1, k)
    # Shot noise grows with the signal, read noise does not: sigma^2 = read^2 + shot * level.
    level = np.clip(img[..., 1], 0, 255)
    sigma = np.sqrt(np.float32(rng.uniform(*look.noise) ** 2) + np.float32(look.shot_noise) * level)
    # Grain mostly in brightness (a phone denoises colour harder), colour grain coarser: both
    # also cost a third of full-size colour noise.
    luma = sigma * rng.standard_normal((h, w), dtype=np.float32)
    chroma = rng.standard_normal((h // 2, w // 2, 3), dtype=np.float32)
    chroma = cv2.resize(chroma, (w, h), interpolation=cv2.INTER_NEAREST)
    img += cv2.merge([luma] * 3) + 0.5 * cv2.merge([sigma] * 3) * chroma
    img += 0.5
    return np.clip(img, 0, 255, out=img).astype(np.uint8)
