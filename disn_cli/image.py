"""Input images: loading, object masks and the square model input (numpy, Pillow; scipy.ndimage for estimated masks).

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

import io
import math
import os
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageCms, ImageOps, UnidentifiedImageError

from disn_cli.conventions import BACKGROUND_RGB, IMAGE_SIZE_PX
from disn_cli.errors import InputError, UsageError

#: What :func:`load_image` reads (documentation string for help texts).
SUPPORTED = "PNG, JPEG, WebP, BMP, TIFF, GIF (first frame)"
_EXPECTED = "expected PNG, JPEG, WebP, BMP, TIFF or GIF"

#: Pillow format names that are tried; anything else (EPS, PSD, ICO, ...) is refused.  The JPEG
#: reader also opens the multi-picture JPEGs (MPO) that many cameras write.
PIL_FORMATS = ("PNG", "JPEG", "WEBP", "BMP", "TIFF", "GIF")

#: Largest accepted image, in pixels (width x height), checked from the header before decoding.
MAX_PIXELS = 64_000_000
#: Largest accepted file, in bytes (the file is read into memory once).
MAX_FILE_BYTES = 512 * 1024 * 1024
#: Smallest accepted image side, in pixels.
MIN_SIDE_PX = 16
#: Smallest object: the longer side of its bounding box, in pixels of the original image.
MIN_OBJECT_PX = 4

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

# Magic bytes of the supported formats, and of some image formats that are not supported (so
# that the message can say what the file is).
_MAGIC = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"GIF87a", "GIF"),
    (b"GIF89a", "GIF"),
    (b"BM", "BMP"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"II+\x00", "TIFF"),
    (b"MM\x00+", "TIFF"),
)
_UNSUPPORTED_MAGIC = (
    (b"%PDF", "PDF"),
    (b"8BPS", "Photoshop PSD"),
    (b"\x00\x00\x01\x00", "ICO"),
    (b"\x00\x00\x00\x0cjP  ", "JPEG 2000"),
    (b"\xff\x4f\xff\x51", "JPEG 2000"),
    (b"%!PS", "PostScript"),
)


@dataclass(eq=False)
class LoadedImage:
    """A decoded input image.

    name:  the file name used in messages (as given, or ``name=`` for bytes).
    rgb:   (H, W, 3) float32 in [0, 1], sRGB values, EXIF orientation applied; under fully
           transparent pixels the colour is whatever the file stored.
    alpha: (H, W) float32 in [0, 1] (straight, not premultiplied), or None when the file has no
           alpha channel or its alpha is fully opaque.
    """

    name: str
    rgb: np.ndarray
    alpha: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) in pixels."""
        return int(self.rgb.shape[0]), int(self.rgb.shape[1])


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
# Recognising and loading


def _sniff(head: bytes) -> str | None:
    """Supported format name from the first bytes of a file, or None."""
    for magic, fmt in _MAGIC:
        if head.startswith(magic):
            return fmt
    if len(head) >= 12 and head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return "WEBP"
    return None


def _sniff_unsupported(head: bytes) -> str | None:
    """Name of a known but unsupported image (or document) format, or None."""
    for magic, fmt in _UNSUPPORTED_MAGIC:
        if head.startswith(magic):
            return fmt
    if len(head) >= 12 and head[4:8] == b"ftyp":
        brand = head[8:12]
        if brand in (b"heic", b"heix", b"hevc", b"heim", b"heis", b"mif1", b"msf1"):
            return "HEIC"
        if brand in (b"avif", b"avis"):
            return "AVIF"
    if len(head) >= 3 and head[0:1] == b"P" and head[1:2] in b"1234567" and head[2:3].isspace():
        return "PPM/PGM"
    stripped = head.lstrip()
    if stripped.startswith(b"<svg") or (stripped.startswith(b"<?xml") and b"<svg" in head):
        return "SVG"
    return None


def is_image_file(path: str | os.PathLike) -> bool:
    """True when ``path`` is a regular file whose content is a supported image.

    Recognised by content (magic bytes, then Pillow reading the header), not by the extension.
    A truncated file with a valid header counts as an image (:func:`load_image` then reports
    it); a directory, a missing file or anything unreadable gives False.  Never raises.
    """
    try:
        p = Path(path)
        if not p.is_file():
            return False
        with open(p, "rb") as fh:
            head = fh.read(64)
            if _sniff(head) is None:
                return False
            fh.seek(0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    with Image.open(fh, formats=PIL_FORMATS) as im:
                        return im.width > 0 and im.height > 0
                except Image.DecompressionBombError:
                    return True  # an image, just too large to load
    except Exception:  # noqa: BLE001 - documented: never raises
        return False


def _header_size(data: bytes, name: str) -> tuple[int, int] | None:
    """(W, H) from the header when Pillow's own size limit refused to open the file."""
    Image.init()
    prefix = data[:16]
    for fmt in PIL_FORMATS:
        entry = Image.OPEN.get(fmt)
        if entry is None:
            continue
        factory, accept = entry
        try:
            ok = True if accept is None else accept(prefix)
            if isinstance(ok, str) or not ok:
                continue
            with factory(io.BytesIO(data), name) as im:
                return im.size
        except Exception:  # noqa: BLE001 - any failure means "size unknown"
            continue
    return None


def _too_large(name: str, size: tuple[int, int] | None) -> InputError:
    limit = f"{MAX_PIXELS / 1e6:.0f} MP"
    if size is None:
        return InputError(f"{name}: image is larger than the {limit} limit; downscale it before use")
    w, h = size
    mp = w * h / 1e6
    digits = 0  # as many decimals as it takes to show the size above the limit (64.01 MP, not 64)
    while digits < 6 and float(f"{mp:.{digits}f}") <= MAX_PIXELS / 1e6:
        digits += 1
    return InputError(
        f"{name}: image is {w}x{h} px ({mp:.{digits}f} MP), larger than the {limit} limit; downscale it before use"
    )


def _corrupt(name: str) -> InputError:
    return InputError(f"{name}: truncated or corrupt image data; re-export or re-download the file")


def read_stream(stream, name: str = "<stdin>") -> bytes:
    """Read an image from a binary stream (stdin) with the file limit applied while reading:
    never more than :data:`MAX_FILE_BYTES` + 1 bytes are held.  A stream whose first bytes are
    no supported image is not read further (:func:`load_image` then names what it is)."""
    if stream is None:
        raise InputError(f"{name}: standard input is closed; pipe an image into disn or give a file")
    chunks, total = [], 0
    try:
        while total < 64:
            chunk = stream.read(64 - total)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
            total += len(chunk)
        if _sniff(b"".join(chunks)) is None:
            return b"".join(chunks)
        while True:
            chunk = stream.read(1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > MAX_FILE_BYTES:
                raise InputError(
                    f"{name}: more than {MAX_FILE_BYTES / 2**20:.0f} MiB on standard input, larger than the "
                    f"{MAX_FILE_BYTES / 2**20:.0f} MiB limit; downscale or recompress it"
                )
    except OSError as exc:
        raise InputError(f"{name}: cannot read standard input ({exc.strerror or exc})") from None
    return b"".join(chunks)


#: Extensions of image formats that are not read, for the notes of a folder run.
UNSUPPORTED_SUFFIXES = {
    ".heic": "HEIC",
    ".heif": "HEIC",
    ".avif": "AVIF",
    ".psd": "Photoshop PSD",
    ".svg": "SVG",
    ".ico": "ICO",
    ".jp2": "JPEG 2000",
    ".ppm": "PPM/PGM",
    ".pgm": "PPM/PGM",
    ".eps": "PostScript",
}


def unsupported_kind(path: str | os.PathLike) -> str | None:
    """The name of a known image format that is not supported (HEIC, PSD, SVG, ...) when the
    regular file ``path`` holds one (by content, else by extension), else None.  Never raises."""
    try:
        p = Path(path)
        if not p.is_file():
            return None
        with open(p, "rb") as fh:
            head = fh.read(64)
        if _sniff(head) is not None:
            return None
        return _sniff_unsupported(head) or UNSUPPORTED_SUFFIXES.get(p.suffix.lower())
    except Exception:  # noqa: BLE001 - documented: never raises
        return None


def _read_source(source: str | os.PathLike | bytes, name: str | None) -> tuple[bytes, str]:
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source), name or "<image bytes>"
    path = Path(source)
    label = name or str(source)
    try:
        if path.is_dir():
            raise InputError(f"{label}: is a directory, not an image file")
        if path.exists() and not path.is_file():
            raise InputError(f"{label}: not a regular file; give an image file")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise InputError(
                f"{label}: file is {size / 2**20:.0f} MiB, larger than the "
                f"{MAX_FILE_BYTES / 2**20:.0f} MiB limit; downscale or recompress it"
            )
        return path.read_bytes(), label
    except FileNotFoundError:
        raise InputError(f"{label}: no such file; check the path") from None
    except PermissionError:
        raise InputError(f"{label}: cannot read the file (permission denied)") from None
    except IsADirectoryError:
        raise InputError(f"{label}: is a directory, not an image file") from None
    except OSError as exc:
        raise InputError(f"{label}: cannot read the file ({exc.strerror or exc})") from None


def _scale_integer(a: np.ndarray, mode: str) -> np.ndarray:
    """Single-channel integer or float pixels -> float32 in [0, 1].

    I;16*: / 65535.  I (32-bit int): / 255 when all values fit 8 bits, / 65535 when they fit
    16 bits (a 16-bit image decoded as I), else min-max.  F: as-is when within [0, 1], / max when
    non-negative, else min-max.
    """
    a = a.astype(np.float64)
    if mode.startswith("I;16"):
        return (a / 65535.0).astype(np.float32)
    finite = np.isfinite(a)
    if not finite.all():
        a = np.where(finite, a, 0.0)
    lo, hi = (float(a.min()), float(a.max())) if a.size else (0.0, 0.0)
    if mode == "F":
        if lo >= 0.0 and hi <= 1.0:
            out = a
        elif lo >= 0.0:
            out = a / hi
        else:
            out = (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
    else:  # "I"
        if lo >= 0 and hi <= 255:
            out = a / 255.0
        elif lo >= 0 and hi <= 65535:
            out = a / 65535.0
        else:
            out = (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def _to_srgb(im: Image.Image) -> Image.Image:
    """Apply an embedded ICC profile (CMYK, RGB) so the result is sRGB; unchanged on failure."""
    icc = im.info.get("icc_profile")
    if not icc or im.mode not in ("CMYK", "RGB"):
        return im
    try:
        src = ImageCms.ImageCmsProfile(io.BytesIO(icc))
        dst = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB"))
        out = ImageCms.profileToProfile(im, src, dst, outputMode="RGB")
        return out if out is not None else im
    except (ImageCms.PyCMSError, OSError, ValueError, TypeError):
        return im


def _decode(im: Image.Image, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Loaded PIL image of any mode -> (rgb (H, W, 3), alpha (H, W) or None), float32 in [0, 1]."""
    mode = im.mode
    has_trns = "transparency" in im.info
    if mode in ("I", "F") or mode.startswith("I;16"):
        g = _scale_integer(np.asarray(im), mode)
        return np.repeat(g[:, :, None], 3, axis=2), None
    if mode == "1":
        g = np.asarray(im.convert("L"), dtype=np.float32) / 255.0
        return np.repeat(g[:, :, None], 3, axis=2), None
    if mode == "CMYK":
        im = _to_srgb(im)
        if im.mode != "RGB":
            im = im.convert("RGB")
        return np.asarray(im, dtype=np.float32) / 255.0, None
    if mode in ("LA", "La", "PA", "RGBA", "RGBa") or (has_trns and mode in ("P", "L", "RGB")):
        im = im.convert("RGBA")
        a = np.asarray(im, dtype=np.float32) / 255.0
        return np.ascontiguousarray(a[:, :, :3]), np.ascontiguousarray(a[:, :, 3])
    if mode == "RGB":
        im = _to_srgb(im)
    try:
        if im.mode != "RGB":
            im = im.convert("RGB")
    except (ValueError, OSError):
        raise InputError(f"{name}: unsupported pixel format {mode!r}; convert it to 8-bit RGB PNG or JPEG") from None
    return np.asarray(im, dtype=np.float32) / 255.0, None


def load_image(source: str | os.PathLike | bytes, name: str | None = None) -> LoadedImage:
    """Decode an image file (or its bytes) into a :class:`LoadedImage`.

    Formats: see :data:`SUPPORTED`; animated GIF/WebP/PNG and multi-page TIFF give their first
    frame.  Modes: 1, L, LA, P (with or without tRNS transparency), RGB, RGBA, CMYK (through the
    embedded ICC profile when there is one), I;16 (/ 65535), I and F (see ``_scale_integer``).
    16-bit RGB PNGs are reduced to 8 bits by Pillow.  EXIF orientation is applied.

    The size is checked from the header before any pixel is decoded (:data:`MAX_PIXELS`,
    :data:`MIN_SIDE_PX`).  Raises InputError for a missing, empty, unreadable, unsupported,
    truncated or corrupt file, a too small or too large image.
    """
    data, label = _read_source(source, name)
    if not data:
        raise InputError(f"{label}: file is empty")
    head = data[:64]
    if _sniff(head) is None:
        other = _sniff_unsupported(head)
        if other is not None:
            raise InputError(f"{label}: {other} images are not supported ({_EXPECTED})")
        raise InputError(f"{label}: not an image file ({_EXPECTED})")

    with warnings.catch_warnings():
        # Pillow's own bomb limit (~89 MP warns, ~179 MP raises) is above MAX_PIXELS; turn its
        # warning into an error so that it can never be just printed.
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        # Pillow's notes on odd but readable files (malformed EXIF, MPO) are not for users.
        warnings.filterwarnings("ignore", category=UserWarning, module=r"PIL\.")
        try:
            im = Image.open(io.BytesIO(data), formats=PIL_FORMATS)
        except (Image.DecompressionBombError, Image.DecompressionBombWarning):
            raise _too_large(label, _header_size(data, label)) from None
        except UnidentifiedImageError:
            raise _corrupt(label) from None
        except (OSError, SyntaxError, ValueError, struct.error, IndexError, TypeError):
            raise _corrupt(label) from None

        with im:
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise _too_large(label, (w, h))
            if w < MIN_SIDE_PX or h < MIN_SIDE_PX:
                raise InputError(
                    f"{label}: image is {w}x{h} px, too small (need at least {MIN_SIDE_PX} px on each side)"
                )
            try:
                im.seek(0)
                im.load()
            except (Image.DecompressionBombError, Image.DecompressionBombWarning):
                raise _too_large(label, (w, h)) from None
            except (OSError, SyntaxError, ValueError, struct.error, IndexError, EOFError):
                raise _corrupt(label) from None
            try:
                oriented = ImageOps.exif_transpose(im)
            except (OSError, SyntaxError, ValueError, struct.error, KeyError, TypeError):
                oriented = im  # unreadable EXIF: keep the stored orientation
            rgb, alpha = _decode(oriented, label)

    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    if alpha is not None and float(alpha.min()) >= 1.0 - 0.5 / 255.0:
        alpha = None
    return LoadedImage(name=label, rgb=rgb, alpha=alpha)


def load_mask(path: str | os.PathLike, shape: tuple[int, int]) -> np.ndarray:
    """Read a mask image (white = object) -> (H, W) float32 in [0, 1] for ``shape`` = (H, W).

    Any mode is accepted: with an alpha channel (a cut-out), the alpha is the mask; otherwise the
    mean of R, G, B.  A mask of a different size but the same aspect ratio (within 1 %) is
    resized (bilinear, antialiased); another aspect ratio, or a mask with nothing above 0.5,
    raises InputError.
    """
    m_img = load_image(path)
    if m_img.alpha is not None:
        m = m_img.alpha
    else:
        m = m_img.rgb.mean(axis=2)
    h, w = int(shape[0]), int(shape[1])
    mh, mw = m.shape
    if (mh, mw) != (h, w):
        if abs(mw / mh - w / h) > 0.01 * (w / h):
            raise InputError(
                f"{m_img.name}: mask is {mw}x{mh} px but the image is {w}x{h} px; give a mask of the same size"
            )
        m = np.asarray(
            Image.fromarray(m.astype(np.float32)).resize((w, h), Image.Resampling.BILINEAR),
            dtype=np.float32,
        )
    m = np.clip(m, 0.0, 1.0).astype(np.float32)
    if not (m > 0.5).any():
        raise InputError(f"{m_img.name}: the mask is empty (no pixel above 50 %); white marks the object")
    return m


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


def png_from_array(array: np.ndarray) -> bytes:
    """(H, W), (H, W, 3) or (H, W, 4) float values in [0, 1] -> 8-bit PNG bytes.

    Values are clipped and rounded; NaN becomes 0."""
    from disn_cli.output import png_bytes

    a = np.asarray(array, dtype=np.float64)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] in (3, 4))):
        raise ValueError(f"expected (H, W), (H, W, 3) or (H, W, 4), got {a.shape}")
    u8 = np.round(np.clip(np.nan_to_num(a), 0.0, 1.0) * 255.0).astype(np.uint8)
    return png_bytes(Image.fromarray(u8))


def save_image(array: np.ndarray, path: str | os.PathLike, force: bool = True) -> None:
    """Write an array as an 8-bit PNG (:func:`png_from_array`) atomically
    (:mod:`disn_cli.output`).  Raises OutputError when the file cannot be written."""
    from disn_cli.output import write_atomic

    write_atomic(path, png_from_array(array), "image", force=force)
