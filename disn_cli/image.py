"""Input images: loading (:mod:`disn_cli.image_io`), object masks (:mod:`disn_cli.mask`) and
the square model input (:mod:`disn_cli.framing`); this module gathers their names.

Pixel frame (the same as :mod:`disn_cli.conventions`): an image array is indexed ``[v, u]``
(row, column) with u to the right and v down; continuous pixel coordinates put the centre of
pixel ``[i, j]`` at ``(u, v) = (j + 0.5, i + 0.5)``, so a W x H image spans ``[0, W] x [0, H]``.

Value conventions: colours are float32 in [0, 1] (sRGB values as stored, not linearised);
alpha and masks are float32 in [0, 1] with 1 = object.

Flow::

    img = load_image("chair.jpg")       # rgb (H, W, 3), alpha (H, W) or None
    mask = foreground_mask(img)         # (H, W): alpha, or estimated from a plain background
    rgb, m, framing = prepare_model_input(img, mask)  # (137, 137, 3), (137, 137), Framing

Every failure a user can cause raises :class:`disn_cli.errors.InputError` (or ``OutputError``
for :func:`save_image`) with a one-line message that starts with the file name.
"""

from __future__ import annotations

from disn_cli.framing import (
    MIN_OBJECT_PX,
    Framing,
    prepare_model_input,
)
from disn_cli.image_io import (
    _EXPECTED,
    MAX_FILE_BYTES,
    MAX_PIXELS,
    MIN_SIDE_PX,
    PIL_FORMATS,
    SUPPORTED,
    UNSUPPORTED_SUFFIXES,
    LoadedImage,
    _sniff,
    _sniff_unsupported,
    is_image_file,
    load_image,
    load_mask,
    png_from_array,
    read_stream,
    save_image,
    unsupported_kind,
)
from disn_cli.mask import (
    DEFAULT_THRESHOLD,
    HOLE_COLOUR_FRACTION,
    KEEP_COMPONENT_FRACTION,
    MASK_DOUBTFUL,
    MASK_IMPLAUSIBLE,
    MIN_BORDER_UNIFORM,
    SMALL_HOLE_FRACTION,
    _background_colour,
    _border_pixels,
    foreground_mask,
    judge_estimated_mask,
)

__all__ = [
    "DEFAULT_THRESHOLD",
    "HOLE_COLOUR_FRACTION",
    "KEEP_COMPONENT_FRACTION",
    "MASK_DOUBTFUL",
    "MASK_IMPLAUSIBLE",
    "MAX_FILE_BYTES",
    "MAX_PIXELS",
    "MIN_BORDER_UNIFORM",
    "MIN_OBJECT_PX",
    "MIN_SIDE_PX",
    "PIL_FORMATS",
    "SMALL_HOLE_FRACTION",
    "SUPPORTED",
    "UNSUPPORTED_SUFFIXES",
    "_EXPECTED",
    "Framing",
    "LoadedImage",
    "_background_colour",
    "_border_pixels",
    "_sniff",
    "_sniff_unsupported",
    "foreground_mask",
    "is_image_file",
    "judge_estimated_mask",
    "load_image",
    "load_mask",
    "png_from_array",
    "prepare_model_input",
    "read_stream",
    "save_image",
    "unsupported_kind",
]
