"""Reading input images: recognising a file by content, decoding any supported format and
mode into float planes, masks given as files, standard input with the file limit, and the model
input written back as PNG.  Pixel and value conventions: :mod:`disn_cli.image`.
"""

from __future__ import annotations

import io
import os
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageCms, ImageOps, UnidentifiedImageError

from disn_cli.errors import InputError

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
