"""Object masks: the alpha channel, a mask file, or an estimate from a plain background, and
the judgement of an estimated mask before anything is reconstructed from it.
"""

from __future__ import annotations

import numpy as np

from disn_cli.errors import InputError, UsageError
from disn_cli.image_io import LoadedImage

#: Default colour distance (max over R, G, B of |pixel - background|, values in [0, 1]) above
#: which a pixel is object when the mask is estimated from a plain background.
DEFAULT_THRESHOLD = 0.1
#: Fraction of the border pixels that must be within the threshold of the background colour.
MIN_BORDER_UNIFORM = 0.5
#: Connected object parts smaller than this fraction of the largest one are dropped as specks.
KEEP_COMPONENT_FRACTION = 0.02
#: Enclosed background-like regions smaller than this fraction of the object area are filled.
SMALL_HOLE_FRACTION = 0.003
#: An enclosed region whose median distance to the background is above this fraction of the
#: threshold is object of a colour close to the background (a white seat on white), not a
#: see-through hole, and is filled whatever its size.
HOLE_COLOUR_FRACTION = 0.25


# --------------------------------------------------------------------------------------------
# Object mask


def _closing(binary: np.ndarray, iterations: int = 1) -> np.ndarray:
    """Binary closing that does not eat pixels at the image border (scipy pads with 0)."""
    from scipy import ndimage  # here, not at the top: ~0.16 s, needed only without alpha or mask

    p = iterations + 1
    padded = np.pad(binary, p, mode="edge")
    closed = ndimage.binary_closing(padded, structure=np.ones((3, 3), bool), iterations=iterations)
    return closed[p:-p, p:-p]


def _border_pixels(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) pixels of a band along the four image edges."""
    h, w = rgb.shape[:2]
    b = max(2, min(h, w) // 100)
    parts = [rgb[:b].reshape(-1, 3), rgb[-b:].reshape(-1, 3)]
    parts += [rgb[b:-b, :b].reshape(-1, 3), rgb[b:-b, -b:].reshape(-1, 3)]
    return np.concatenate(parts, axis=0)


def _background_colour(border: np.ndarray, tol: float) -> np.ndarray:
    """(3,) most common colour of (N, 3) border pixels: the fullest colour bin of side ``tol``,
    refined to the median of the pixels within ``tol`` of it (robust to an object covering up
    to half the border, unlike a plain median)."""
    n_bins = int(1.0 / tol) + 2
    q = np.clip(np.floor(border / tol).astype(np.int64), 0, n_bins - 1)
    key = (q[:, 0] * n_bins + q[:, 1]) * n_bins + q[:, 2]
    values, counts = np.unique(key, return_counts=True)
    seed = np.median(border[key == values[counts.argmax()]], axis=0)
    near = np.abs(border - seed).max(axis=1) <= tol
    return np.median(border[near], axis=0)


def _estimate_mask(img: LoadedImage, threshold: float) -> np.ndarray:
    from scipy import ndimage

    rgb = img.rgb
    h, w = rgb.shape[:2]
    border = _border_pixels(rgb)
    bg = _background_colour(border, threshold)
    border_dist = np.abs(border - bg).max(axis=1)
    uniform = float((border_dist <= threshold).mean())
    bg32 = bg.astype(np.float32)
    dist = np.abs(rgb[:, :, 0] - bg32[0])
    for c in (1, 2):
        np.maximum(dist, np.abs(rgb[:, :, c] - bg32[c]), out=dist)
    if float(dist.max()) <= threshold:
        raise InputError(
            f"{img.name}: no object found (the image is empty / uniform); "
            "give a photo of one object on a plain background"
        )
    if uniform < MIN_BORDER_UNIFORM:
        raise InputError(
            f"{img.name}: cannot find the object: the background is not uniform; "
            "pass --mask FILE or an image with transparency"
        )

    raw = dist > threshold
    closed = _closing(raw)
    labels, n = ndimage.label(closed, structure=np.ones((3, 3), bool))
    if n == 0:
        raise InputError(f"{img.name}: no object found (the image is empty / uniform)")
    areas = np.bincount(labels[closed], minlength=n + 1)[1:]
    min_area = max(4.0, KEEP_COMPONENT_FRACTION * float(areas.max()), 2e-5 * h * w)
    keep = np.zeros(n + 1, bool)
    keep[1:] = areas >= min_area
    core = keep[labels]
    if not core.any():
        raise InputError(f"{img.name}: no object found (only specks differ from the background)")

    # Enclosed regions: fill the small ones and those that are not background-coloured.
    holes = ndimage.binary_fill_holes(core) & ~core
    if holes.any():
        hl, hn = ndimage.label(holes)
        h_area = np.bincount(hl[holes], minlength=hn + 1)[1:]
        h_med = np.asarray(ndimage.median(dist[holes], hl[holes], np.arange(1, hn + 1)), dtype=np.float64)
        fill = (h_area < SMALL_HOLE_FRACTION * core.sum()) | (h_med > HOLE_COLOUR_FRACTION * threshold)
        lut = np.zeros(hn + 1, bool)
        lut[1:] = fill
        core = core | lut[hl]

    # Soft edge: 0 at half the threshold, 0.5 at the threshold, 1 at 1.5 x.
    soft = np.clip((dist - 0.5 * threshold) / threshold, 0.0, 1.0)
    # Soft values only on the outline: 1 inside, the colour ramp on the object's outer ring and
    # the ring around it, 0 elsewhere.
    ring = np.ones((3, 3), bool)
    near = ndimage.binary_dilation(core, structure=ring)
    inner = ndimage.binary_erosion(np.pad(core, 1, mode="edge"), structure=ring)[1:-1, 1:-1]
    mask = np.where(near, soft, 0.0)
    mask[inner | (core & ~raw)] = 1.0
    return mask.astype(np.float32)


#: A plain-background mask is implausible (exit 3) when more than this fraction of the object's
#: hull (:func:`_span_hull`) was called background although its colour is at least half the threshold away
#: from the background: an object close to the background colour (white on white) of which
#: only the outline or the shading was found.  Doubtful (a warning) above MASK_DOUBTFUL.
MASK_IMPLAUSIBLE = 0.25
MASK_DOUBTFUL = 0.10


def _span_hull(obj: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels between the first and last object pixel of their row or of their
    column (what the object's outline encloses, open sides included: numpy only, no
    scikit-image import per run)."""
    h, w = obj.shape
    rows, cols = obj.any(axis=1), obj.any(axis=0)
    left = np.where(rows, obj.argmax(axis=1), w)
    right = np.where(rows, w - 1 - obj[:, ::-1].argmax(axis=1), -1)
    top = np.where(cols, obj.argmax(axis=0), h)
    bottom = np.where(cols, h - 1 - obj[::-1].argmax(axis=0), -1)
    u, v = np.arange(w)[None, :], np.arange(h)[:, None]
    return ((u >= left[:, None]) & (u <= right[:, None])) | ((v >= top[None, :]) & (v <= bottom[None, :]))


def judge_estimated_mask(img: LoadedImage, mask: np.ndarray, threshold: float = DEFAULT_THRESHOLD) -> list[str]:
    """Judge a mask estimated from a plain background before anything is reconstructed from it.

    Raises InputError (with the ``--mask`` hint) when it is implausible (see
    :data:`MASK_IMPLAUSIBLE`); returns warnings when it is merely doubtful (an off-background
    share above :data:`MASK_DOUBTFUL`, or an object that touches three or four sides of the
    frame, so that it is probably cut off or the background was not found)."""
    obj = np.asarray(mask) > 0.5
    if not obj.any():
        return []
    bg = _background_colour(_border_pixels(img.rgb), threshold).astype(np.float32)
    dist = np.abs(img.rgb[:, :, 0] - bg[0])
    for c in (1, 2):
        np.maximum(dist, np.abs(img.rgb[:, :, c] - bg[c]), out=dist)
    hull = _span_hull(obj)
    faint = float((hull & ~obj & (dist > 0.5 * threshold)).sum()) / max(1.0, float(hull.sum()))
    warnings_ = []
    if faint > MASK_IMPLAUSIBLE:
        raise InputError(
            f"{img.name}: the object could not be told from the background ({faint:.0%} of its outline's area "
            "has a colour close to the background); pass --mask FILE or an image with transparency"
        )
    if faint > MASK_DOUBTFUL:
        warnings_.append(
            f"{img.name}: the mask may be incomplete ({faint:.0%} of the object's area is close to the "
            "background colour); check the preview, or pass --mask FILE"
        )
    sides = int(obj[0].any()) + int(obj[-1].any()) + int(obj[:, 0].any()) + int(obj[:, -1].any())
    if sides >= 3:
        warnings_.append(
            f"{img.name}: the object touches {sides} sides of the frame; it may be cut off or the background "
            "not found (pass --mask FILE)"
        )
    return warnings_


def foreground_mask(
    img: LoadedImage, mask: np.ndarray | None = None, threshold: float = DEFAULT_THRESHOLD
) -> np.ndarray:
    """(H, W) float32 object mask in [0, 1] (1 = object) for ``img``.

    Sources, in order:

    1. ``mask`` when given (e.g. from :func:`load_mask`): (H, W), clipped to [0, 1].
    2. The image's alpha, when it has one with some transparent (< 0.5) pixel.
    3. Estimated from a plain background: the background colour is the most common colour of a
       band along the image border (see ``_background_colour``), which must be uniform (at
       least :data:`MIN_BORDER_UNIFORM` of it within ``threshold``); pixels whose colour
       distance (max over R, G, B, in [0, 1]) exceeds ``threshold`` are object.  Gaps of 1 px
       are closed, parts smaller than :data:`KEEP_COMPONENT_FRACTION` of the largest are
       dropped (specks; thin legs survive, unlike a morphological opening), and enclosed
       regions are filled only when tiny or not background-coloured (a chair back's opening
       stays open).  The interior is 1; the outline (1 px either side) is soft, 0.5 at the
       threshold.  Weak on objects whose colour is close to the background (white on white)
       and on cast shadows, which count as object when dark enough.

    Raises InputError when there is no object (empty, uniform or fully transparent image),
    when the background is not uniform, or when ``mask`` has the wrong shape or is empty.
    """
    h, w = img.shape
    if mask is not None:
        m = np.asarray(mask, dtype=np.float32)
        if m.shape != (h, w):
            raise InputError(
                f"{img.name}: the mask is {m.shape[1] if m.ndim > 1 else '?'}x{m.shape[0]} px "
                f"but the image is {w}x{h} px; give a mask of the same size"
            )
        m = np.clip(np.nan_to_num(m), 0.0, 1.0)
        if not (m > 0.5).any():
            raise InputError(f"{img.name}: the mask is empty; white marks the object")
        return m
    if img.alpha is not None and (img.alpha < 0.5).any():
        a = np.clip(img.alpha, 0.0, 1.0).astype(np.float32)
        if not (a > 0.5).any():
            raise InputError(f"{img.name}: no object found (the image is fully transparent)")
        return a
    if not (0.0 < threshold < 1.0):
        raise UsageError(f"the mask threshold must be in (0, 1), got {threshold}")
    return _estimate_mask(img, threshold)
