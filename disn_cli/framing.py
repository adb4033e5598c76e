"""Framing: the square model input cut from the original image (crop, recentre, resize with
an antialiased Lanczos-3 filter onto the training background), and the map between the two
pixel frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from disn_cli.conventions import BACKGROUND_RGB, IMAGE_SIZE_PX
from disn_cli.errors import InputError, UsageError
from disn_cli.image_io import LoadedImage
from disn_cli.mask import foreground_mask

#: Smallest object: the longer side of its bounding box, in pixels of the original image.
MIN_OBJECT_PX = 4


@dataclass(eq=False)
class Framing:
    """How the square model image relates to the original image.

    Continuous pixel coordinates (u right, v down, pixel centres at +0.5) map as::

        original_uv = model_uv * scale + offset_px

    scale:            original pixels per model pixel.
    offset_px:        (2,) float64 (u, v): the original position of the model image's corner (0, 0).
    size:             side of the model image in pixels.
    source_shape:     (H, W) of the original image.
    crop_box:         (u0, v0, u1, v1) region of the original image the model image covers
                      (= offset_px + [0, size * scale]); it may extend past the image, where
                      the model image is background.
    object_box:       (u0, v0, u1, v1) bounding box of the object (mask > 0.5) in the original,
                      pixel edges, or None when the framing was kept (foreground_ratio None).
    foreground_ratio: the requested ratio, or None.
    """

    scale: float
    offset_px: np.ndarray
    size: int
    source_shape: tuple[int, int]
    crop_box: tuple[float, float, float, float]
    object_box: tuple[float, float, float, float] | None = None
    foreground_ratio: float | None = None

    def to_original(self, uv_model: np.ndarray) -> np.ndarray:
        """(..., 2) model-image (u, v) -> (..., 2) original-image (u, v), float64."""
        return np.asarray(uv_model, dtype=np.float64) * self.scale + self.offset_px

    def to_model(self, uv_original: np.ndarray) -> np.ndarray:
        """(..., 2) original-image (u, v) -> (..., 2) model-image (u, v), float64."""
        return (np.asarray(uv_original, dtype=np.float64) - self.offset_px) / self.scale


# --------------------------------------------------------------------------------------------
# Model input


def _lanczos3(x: np.ndarray) -> np.ndarray:
    x = np.abs(x)
    out = np.sinc(x) * np.sinc(x / 3.0)
    return np.where(x < 3.0, out, 0.0)


class _Taps:
    """Antialiased Lanczos-3 weights from source pixels lo..hi-1 to n_out outputs, banded:
    output k reads source pixels ``first[k] + t`` for t < taps with weight ``weights[k, t]``
    (0 outside [lo, hi)).  numpy only: scipy.sparse would cost ~0.1 s to import per process.

    Output pixel k has its centre at source coordinate ``(k + 0.5) * scale + offset``.  Weights
    are normalised over the filter's full support, so source pixels outside [lo, hi) act as 0.
    """

    def __init__(self, n_out: int, scale: float, offset: float, lo: int, hi: int):
        support = 3.0 * max(scale, 1.0)
        centres = (np.arange(n_out) + 0.5) * scale + offset
        first = np.floor(centres - support - 0.5).astype(np.int64)
        taps = int(math.ceil(2 * support)) + 2
        j = first[:, None] + np.arange(taps)[None, :]
        wts = _lanczos3((j + 0.5 - centres[:, None]) / max(scale, 1.0))
        total = wts.sum(axis=1, keepdims=True)
        wts = wts / np.where(total == 0.0, 1.0, total)
        inside = (j >= lo) & (j < hi)
        self.index = np.clip(j - lo, 0, hi - lo - 1)  # (n_out, taps) rows of the source window
        self.weights = np.where(inside, wts, 0.0).astype(np.float32)

    def apply(self, src: np.ndarray) -> np.ndarray:
        """(hi - lo, M) float32 -> (n_out, M) float32: the weighted sums, tap by tap."""
        out = np.zeros((self.index.shape[0], src.shape[1]), np.float32)
        for t in range(self.index.shape[1]):
            w = self.weights[:, t]
            if w.any():
                out += w[:, None] * src[self.index[:, t]]
        return out


def _resample(
    rgb: np.ndarray, m: np.ndarray, bg: np.ndarray, size: int, scale: float, offset: np.ndarray
) -> np.ndarray:
    """Composite minus background and mask -> (size, size, 4) on the framing grid.

    The planes ``(rgb - bg) * m`` and ``m`` are 0 outside the image, so padding is background.
    Only the source window the filter reaches is touched.
    """
    h, w = m.shape
    support = 3.0 * max(scale, 1.0) + 2.0
    u0 = max(0, int(math.floor(offset[0] - support)))
    u1 = min(w, int(math.ceil(offset[0] + size * scale + support)))
    v0 = max(0, int(math.floor(offset[1] - support)))
    v1 = min(h, int(math.ceil(offset[1] + size * scale + support)))
    if u1 <= u0 or v1 <= v0:
        return np.zeros((size, size, 4), np.float32)
    cw, ch = u1 - u0, v1 - v0
    # Planes laid out [u, v, c] so that the first product runs along u.
    mt = m[v0:v1, u0:u1].T
    planes = np.empty((cw, ch, 4), np.float32)
    planes[:, :, :3] = (rgb[v0:v1, u0:u1].transpose(1, 0, 2) - bg) * mt[:, :, None]
    planes[:, :, 3] = mt
    wx = _Taps(size, scale, float(offset[0]), u0, u1)
    wy = _Taps(size, scale, float(offset[1]), v0, v1)
    b = wx.apply(planes.reshape(cw, ch * 4)).reshape(size, ch, 4)  # [u_out, v_in, c]
    b = np.ascontiguousarray(b.transpose(1, 0, 2)).reshape(ch, size * 4)
    out = wy.apply(b).reshape(size, size, 4)  # [v_out, u_out, c]
    return np.asarray(out, dtype=np.float32)


def prepare_model_input(
    img: LoadedImage,
    mask: np.ndarray | None,
    foreground_ratio: float | None = 0.8,
    size: int = IMAGE_SIZE_PX,
) -> tuple[np.ndarray, np.ndarray, Framing]:
    """Square model input: the object composited over BACKGROUND_RGB and framed.

    img:  the loaded image; mask: (H, W) in [0, 1] (None: :func:`foreground_mask`).
    foreground_ratio: in (0, 1]: the object's bounding box (mask > 0.5) is centred and scaled so
        that its longer side is ``foreground_ratio * size`` model pixels.  None: the framing is
        kept; the image is padded to a centred square and resized (inputs rendered with a known
        camera).
    Returns rgb (size, size, 3) float32 in [0, 1], mask (size, size) float32 in [0, 1], and the
    :class:`Framing` (original_uv = model_uv * scale + offset_px).

    The colour is ``rgb * mask + background * (1 - mask)``, resampled with an antialiased
    Lanczos-3 filter (linear, so identical to resampling premultiplied colour); everything
    outside the original image is background (mask 0).  Raises InputError when the mask is empty
    or the object's longer side is below :data:`MIN_OBJECT_PX`.
    """
    h, w = img.shape
    if mask is None:
        mask = foreground_mask(img)
    m = np.clip(np.asarray(mask, dtype=np.float32), 0.0, 1.0)
    if m.shape != (h, w):
        raise InputError(f"{img.name}: the mask does not match the image ({w}x{h} px); give a mask of the same size")
    if int(size) < 1:
        raise UsageError(f"the model image size must be positive, got {size}")
    size = int(size)
    bg = np.asarray(BACKGROUND_RGB, dtype=np.float32)

    obj = m > 0.5
    object_box = None
    if foreground_ratio is None:
        side = float(max(h, w))
        scale = side / size
        offset = np.array([(w - side) / 2.0, (h - side) / 2.0])
    else:
        f = float(foreground_ratio)
        if not (0.0 < f <= 1.0):
            raise UsageError(f"--foreground-ratio must be in (0, 1], got {foreground_ratio}")
        if not obj.any():
            raise InputError(f"{img.name}: no object found (the mask is empty)")
        rows = np.flatnonzero(obj.any(axis=1))
        cols = np.flatnonzero(obj.any(axis=0))
        u0, u1 = float(cols[0]), float(cols[-1] + 1)
        v0, v1 = float(rows[0]), float(rows[-1] + 1)
        longer = max(u1 - u0, v1 - v0)
        if longer < MIN_OBJECT_PX:
            raise InputError(
                f"{img.name}: object too small ({int(u1 - u0)}x{int(v1 - v0)} px; "
                f"need at least {MIN_OBJECT_PX} px); use a larger image of the object"
            )
        object_box = (u0, v0, u1, v1)
        scale = longer / (f * size)
        centre = np.array([(u0 + u1) / 2.0, (v0 + v1) / 2.0])
        offset = centre - scale * size / 2.0

    out = _resample(img.rgb, m, bg, size, scale, offset)
    rgb = np.clip(out[:, :, :3] + bg, 0.0, 1.0).astype(np.float32)
    out_mask = np.clip(out[:, :, 3], 0.0, 1.0).astype(np.float32)
    crop_box = (
        float(offset[0]),
        float(offset[1]),
        float(offset[0] + size * scale),
        float(offset[1] + size * scale),
    )
    framing = Framing(
        scale=float(scale),
        offset_px=np.asarray(offset, dtype=np.float64),
        size=size,
        source_shape=(h, w),
        crop_box=crop_box,
        object_box=object_box,
        foreground_ratio=None if foreground_ratio is None else float(foreground_ratio),
    )
    return rgb, out_mask, framing
