"""The workspace: frame scaling (paper eq. 1-2), pixel <-> centimetre (eq. 10-12), rectification."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pickplace.paper import PX_PER_CM_96DPI  # the scale; the paper's typo of it is noted there


def _round_half_up(x: float) -> int:
    return int(np.floor(x + 0.5))  # MATLAB round for the positive sizes here


def _points(points, name: str) -> tuple[np.ndarray, bool]:
    p = np.asarray(points, dtype=np.float64)
    single = p.shape == (2,)
    p = p.reshape(1, 2) if single else p
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name}: want points of shape (N, 2) or (2,), got {np.shape(points)}")
    return p, single


def _apply_h(h: np.ndarray, p: np.ndarray) -> np.ndarray:
    q = p @ h[:, :2].T + h[:, 2]
    return q[:, :2] / q[:, 2:3]


def homography_from_points(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The 3x3 H (h33 = 1) taking 4 src points exactly to 4 dst points, solved in float64.

    Same system as `cv2.getPerspectiveTransform`, which insists on float32 input points.
    """
    src = np.asarray(src, np.float64).reshape(4, 2)
    dst = np.asarray(dst, np.float64).reshape(4, 2)
    a = np.zeros((8, 8))
    b = np.zeros(8)
    for i, ((x, y), (u, v)) in enumerate(zip(src, dst, strict=True)):
        a[2 * i] = [x, y, 1, 0, 0, 0, -u * x, -u * y]
        a[2 * i + 1] = [0, 0, 0, x, y, 1, -v * x, -v * y]
        b[2 * i], b[2 * i + 1] = u, v
    try:
        h = np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        raise ValueError(f"homography: degenerate corners (3 in a line?): {src.tolist()}") from None
    return np.append(h, 1.0).reshape(3, 3)


@dataclass(frozen=True, eq=False)
class Workspace:
    """A w x h cm work surface seen by the camera.

    Without a homography the whole frame is the workspace and is scaled to it (eq. 1-2); with
    one (image px -> workspace cm, e.g. from 4 marked corners) the frame is rectified instead.
    `px_to_cm` takes pixels of the frame as the camera gave it in the homography case, and of
    the fitted frame otherwise (for the fitted, rectified frame divide by px_per_cm yourself).
    """

    size_cm: tuple[float, float]  # (width, height)
    px_per_cm: float = PX_PER_CM_96DPI
    homography: np.ndarray | None = None

    def __post_init__(self) -> None:
        w, h = (float(v) for v in self.size_cm)
        if not (w > 0 and h > 0):
            raise ValueError(f"Workspace: size_cm must be positive, got {self.size_cm}")
        if not self.px_per_cm > 0:
            raise ValueError(f"Workspace: px_per_cm must be positive, got {self.px_per_cm}")
        object.__setattr__(self, "size_cm", (w, h))
        if self.homography is not None:
            hm = np.array(self.homography, dtype=np.float64)
            if hm.shape != (3, 3) or not np.all(np.isfinite(hm)) or abs(np.linalg.det(hm)) < 1e-12:
                raise ValueError("Workspace: homography must be a finite invertible 3x3 matrix")
            hm.setflags(write=False)
            object.__setattr__(self, "homography", hm)

    @property
    def size_px(self) -> tuple[int, int]:
        """(width, height) in pixels, eq. 1-2: round(px_per_cm * cm)."""
        w, h = self.size_cm
        return _round_half_up(self.px_per_cm * w), _round_half_up(self.px_per_cm * h)

    def fit(self, image: np.ndarray) -> np.ndarray:
        """The frame as a size_px image of the workspace: rectified, or resized (eq. 1-2).

        Shrinking uses INTER_AREA (no aliasing), enlarging bicubic. Rectified areas outside the
        camera's view are white, the paper's background, so they add no edges.
        """
        image = np.asarray(image)
        if image.ndim not in (2, 3) or image.size == 0:
            raise ValueError(f"Workspace.fit: want an HxW or HxWxC image, got {image.shape}")
        w, h = self.size_px
        if self.homography is not None:
            to_px = np.diag([self.px_per_cm, self.px_per_cm, 1.0]) @ self.homography
            white = (255,) * (image.shape[2] if image.ndim == 3 else 1)
            return cv2.warpPerspective(image, to_px, (w, h), flags=cv2.INTER_LINEAR,
                                       borderMode=cv2.BORDER_CONSTANT, borderValue=white)
        ih, iw = image.shape[:2]
        if (iw, ih) == (w, h):
            return image.copy()
        interp = cv2.INTER_AREA if w * h < iw * ih else cv2.INTER_CUBIC
        return cv2.resize(image, (w, h), interpolation=interp)

    def px_to_cm(self, points) -> np.ndarray:
        """(N, 2) or (2,) pixel (x, y) -> centimetres, eq. 12 (or through the homography)."""
        p, single = _points(points, "px_to_cm")
        q = _apply_h(self.homography, p) if self.homography is not None else p / self.px_per_cm
        return q[0] if single else q

    def cm_to_px(self, points) -> np.ndarray:
        """Inverse of px_to_cm."""
        p, single = _points(points, "cm_to_px")
        if self.homography is not None:
            q = _apply_h(np.linalg.inv(self.homography), p)
        else:
            q = p * self.px_per_cm
        return q[0] if single else q

    @classmethod
    def from_corners(cls, corners_px, size_cm: tuple[float, float],
                     px_per_cm: float = PX_PER_CM_96DPI) -> Workspace:
        """Workspace whose corners TL, TR, BR, BL sit at these 4 image points (x, y)."""
        w, h = (float(v) for v in size_cm)
        corners = np.asarray(corners_px, dtype=np.float64)
        if corners.shape != (4, 2):
            raise ValueError(f"from_corners: want 4x2 corners TL, TR, BR, BL; got {corners.shape}")
        hm = homography_from_points(corners, [(0, 0), (w, 0), (w, h), (0, h)])
        return cls((w, h), px_per_cm, hm)

    @staticmethod
    def bbox_center(bbox) -> tuple[float, float]:
        """Eq. 10-11: (xmin + width/2, ymin + height/2)."""
        x, y, w, h = bbox
        return (x + w / 2.0, y + h / 2.0)
