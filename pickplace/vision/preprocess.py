"""Crops -> classifier input: MATLAB imresize bicubic, Model 1 (resize) and Model 2 (centre).

Paper section VI: Model 1 resizes every crop to 20x20; Model 2 keeps the pixels, pasting the
crop at the centre of a white 20x20 sheet, and resizes only a dimension that exceeds 20.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pickplace.vision.grayscale import rgb2gray


def _cubic(x: np.ndarray) -> np.ndarray:
    """Keys' cubic with a = -0.5, imresize.m's `cubic`."""
    ax = np.abs(x)
    ax2, ax3 = ax**2, ax**3
    return ((1.5 * ax3 - 2.5 * ax2 + 1) * (ax <= 1)
            + (-0.5 * ax3 + 2.5 * ax2 - 4 * ax + 2) * ((ax > 1) & (ax <= 2)))


@lru_cache(maxsize=4096)  # crops repeat their sizes: the weights are computed once per size pair
def contributions(in_len: int, out_len: int, scale: float, antialias: bool = True,
                  border: str = "clamp") -> tuple[np.ndarray, np.ndarray]:
    """imresize.m `contributions` for the bicubic kernel -> (weights, 0-based indices), out x P.

    Shrinking with antialiasing widens the kernel to h(x*scale)*scale over 4/scale taps. The
    weights are normalised over all P taps before out-of-range taps are folded back in, so at
    the borders MATLAB re-uses edge pixels where PIL and torch drop the taps and renormalise.
    border="clamp" is R2012b's `min(max(1, indices), in_length)` (the copies of imresize.m from
    that era all clamp); "mirror" is the `aux = [1:in_length, in_length:-1:1]` rule of later
    releases.
    """
    if scale < 1 and antialias:
        def kernel(x):
            return scale * _cubic(scale * x)
        width = 4.0 / scale
    else:
        kernel, width = _cubic, 4.0
    x = np.arange(1, out_len + 1, dtype=np.float64)
    u = x / scale + 0.5 * (1 - 1 / scale)
    left = np.floor(u - width / 2)
    p = int(np.ceil(width)) + 2
    ind = left[:, None] + np.arange(p)
    w = kernel(u[:, None] - ind)
    w /= w.sum(axis=1, keepdims=True)
    ind = ind.astype(np.intp)
    if border == "clamp":
        ind = np.clip(ind, 1, in_len)
    elif border == "mirror":
        aux = np.concatenate([np.arange(1, in_len + 1), np.arange(in_len, 0, -1)])
        ind = aux[np.mod(ind - 1, aux.size)]
    else:
        raise ValueError(f"imresize: unknown border {border!r} (want 'clamp' or 'mirror')")
    ind = ind - 1
    w.setflags(write=False)  # shared through the cache
    ind.setflags(write=False)
    return w, ind


def imresize_bicubic(img: np.ndarray, out_shape: tuple[int, int], antialias: bool = True,
                     border: str = "clamp") -> np.ndarray:
    """MATLAB `imresize(img, [rows cols])` (bicubic, antialiased) on a 2-D uint8 or float image.

    Like MATLAB it resizes the dimension with the smaller scale first, and a uint8 image stays
    uint8 after each of the two passes (imresizemex returns the input class: rounded half away
    from zero and saturated). Float input gives float64, unclipped.
    """
    img = np.asarray(img)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"imresize: want a non-empty 2-D image, got shape {img.shape}")
    if img.dtype != np.uint8 and not np.issubdtype(img.dtype, np.floating):
        raise ValueError(f"imresize: unsupported dtype {img.dtype} (want uint8 or float)")
    rows, cols = (int(v) for v in out_shape)
    if rows < 1 or cols < 1:
        raise ValueError(f"imresize: output size must be positive, got {out_shape}")
    is_u8 = img.dtype == np.uint8
    out = img.astype(np.float64)
    scales = (rows / img.shape[0], cols / img.shape[1])
    for dim in np.argsort(scales, kind="stable"):  # MATLAB: [~, order] = sort(scale)
        n_out = (rows, cols)[dim]
        w, ind = contributions(out.shape[dim], n_out, scales[dim], antialias, border)
        src = out.T if dim else out  # the dimension resized first (2-D: a transpose, which
        # np.moveaxis also gives, at ~4 us of axis checks a call, 4 calls a crop)
        # Tap by tap, as the mex sums them: numpy reduces a middle axis in order, one tap after
        # the other (pairwise summation is for the innermost axis only), so this one-call form
        # is bit for bit the loop `acc += w[:, k, None] * src[ind[:, k]]`, 1.5x faster.
        acc = np.add.reduce(w[:, :, None] * src[ind], axis=1)
        out = acc.T if dim else acc
        if is_u8:
            out = np.clip(np.floor(out + 0.5), 0, 255)
    return out.astype(np.uint8) if is_u8 else out


def _gray(crop: np.ndarray) -> np.ndarray:
    crop = np.asarray(crop)
    if crop.size == 0:
        raise ValueError(f"preprocess: empty crop (shape {crop.shape})")
    if crop.ndim == 3 and crop.shape[2] == 3:
        return rgb2gray(crop)  # the paper converts each crop to gray before resizing
    if crop.ndim != 2:
        raise ValueError(f"preprocess: want a 2-D gray (or HxWx3 BGR) crop, got {crop.shape}")
    return crop


def _unit(img: np.ndarray, was_u8: bool) -> np.ndarray:
    out = img.astype(np.float32) / np.float32(255) if was_u8 else img.astype(np.float32)
    return np.clip(out, 0.0, 1.0)


def resize_model1(gray_crop: np.ndarray, size: int = 20) -> np.ndarray:
    """Model 1: the crop resized to size x size (imresize bicubic) -> float32 in [0, 1]."""
    g = _gray(gray_crop)
    return _unit(imresize_bicubic(g, (size, size)), g.dtype == np.uint8)


def center_model2(gray_crop: np.ndarray, size: int = 20, background: int = 255,
                  keep_aspect: bool = False) -> np.ndarray:
    """Model 2: the crop at the centre of a `background` size x size sheet -> float32 in [0, 1].

    keep_aspect=False is the paper's rule: only a dimension over `size` is resized, to `size`,
    the other kept (35 wide x 18 high -> 20 x 18, distorted). keep_aspect=True scales both by
    size / longest side when that side is over `size` (35 x 18 -> 20 x 10). An odd leftover
    margin puts the extra pixel below and to the right. `background` is in 0-255 units.
    """
    g = _gray(gray_crop)
    h, w = g.shape
    if keep_aspect and max(h, w) > size:
        s = size / max(h, w)
        nh, nw = (max(1, int(np.floor(v * s + 0.5))) for v in (h, w))
    else:
        nh, nw = min(h, size), min(w, size)
    content = g if (nh, nw) == (h, w) else imresize_bicubic(g, (nh, nw))
    was_u8 = g.dtype == np.uint8
    canvas = np.full((size, size), background if was_u8 else background / 255.0,
                     dtype=np.float64)
    top, left = (size - nh) // 2, (size - nw) // 2
    canvas[top:top + nh, left:left + nw] = content
    return _unit(canvas, was_u8)


def preprocess(gray_crop: np.ndarray, method: str = "resize", size: int = 20) -> np.ndarray:
    """The classifier input for one crop: method "resize" (Model 1) or "center" (Model 2)."""
    if method == "resize":
        return resize_model1(gray_crop, size)
    if method == "center":
        return center_model2(gray_crop, size)
    raise ValueError(f"preprocess: unknown method {method!r} (want 'resize' or 'center')")
