"""disn_cli.image on real image files written by the tests (Pillow), no mocks."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw

from disn_cli import image as im
from disn_cli.conventions import IMAGE_SIZE_PX
from disn_cli.errors import InputError, OutputError

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "photos"

RED = (220, 30, 40)
BLUE = (30, 60, 210)


def two_colour(w: int = 48, h: int = 40) -> Image.Image:
    """Left half RED, right half BLUE."""
    a = np.zeros((h, w, 3), np.uint8)
    a[:, : w // 2] = RED
    a[:, w // 2 :] = BLUE
    return Image.fromarray(a)


def check_two_colour(img: im.LoadedImage, tol: float) -> None:
    h, w = img.shape
    assert img.rgb.dtype == np.float32 and img.rgb.shape == (h, w, 3)
    assert 0.0 <= img.rgb.min() and img.rgb.max() <= 1.0
    np.testing.assert_allclose(img.rgb[h // 2, w // 4], np.array(RED) / 255, atol=tol)
    np.testing.assert_allclose(img.rgb[h // 2, 3 * w // 4], np.array(BLUE) / 255, atol=tol)


def file_info(path: Path) -> tuple[str, int]:
    """(Pillow mode, number of frames) of the file, closing it."""
    with Image.open(path) as f:
        return f.mode, getattr(f, "n_frames", 1)


def expect_error(path: Path, *words: str) -> str:
    with pytest.raises(InputError) as info:
        im.load_image(path)
    msg = str(info.value)
    assert path.name in msg and "\n" not in msg, msg
    for word in words:
        assert word in msg, msg
    assert info.value.exit_code == 3
    return msg


def png_with_header(w: int, h: int) -> bytes:
    """A small PNG whose IHDR claims w x h (1-bit grey) with a token IDAT."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", w, h, 1, 0, 0, 0, 0)
    idat = zlib.compress(b"\x00" * 1000)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1) pixel edges of mask > 0.5."""
    rows = np.flatnonzero((mask > 0.5).any(axis=1))
    cols = np.flatnonzero((mask > 0.5).any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1] + 1), int(rows[-1] + 1)


# ------------------------------------------------------------------------------------------
# Formats and modes


@pytest.mark.parametrize(
    "fmt,suffix,tol",
    [
        ("PNG", ".png", 1e-6),
        ("JPEG", ".jpg", 0.06),
        ("WEBP", ".webp", 0.08),
        ("BMP", ".bmp", 1e-6),
        ("TIFF", ".tif", 1e-6),
        ("GIF", ".gif", 0.03),
    ],
)
def test_formats_rgb(tmp_path: Path, fmt: str, suffix: str, tol: float) -> None:
    p = tmp_path / f"colours{suffix}"
    two_colour().save(p, fmt)
    img = im.load_image(p)
    check_two_colour(img, tol)
    assert img.alpha is None
    assert img.name == str(p)


def test_rgba_alpha_and_opaque_alpha_is_none(tmp_path: Path) -> None:
    a = np.zeros((40, 48, 4), np.uint8)
    a[..., :3] = RED
    a[..., 3] = 255
    a[:, :10, 3] = 0
    a[:, 10:20, 3] = 128
    Image.fromarray(a).save(tmp_path / "a.png")
    img = im.load_image(tmp_path / "a.png")
    assert img.alpha is not None and img.alpha.dtype == np.float32 and img.alpha.shape == (40, 48)
    assert img.alpha[5, 5] == 0.0 and abs(img.alpha[5, 15] - 128 / 255) < 1e-6
    assert img.alpha[5, 40] == 1.0
    np.testing.assert_allclose(img.rgb[5, 40], np.array(RED) / 255, atol=1e-6)

    a[..., 3] = 255
    Image.fromarray(a).save(tmp_path / "opaque.png")
    assert im.load_image(tmp_path / "opaque.png").alpha is None


def test_la_l_and_1bit(tmp_path: Path) -> None:
    g = np.tile(np.linspace(0, 255, 48).astype(np.uint8), (40, 1))
    la = np.stack([g, np.full_like(g, 255)], axis=2)
    la[:20, :, 1] = 0
    Image.fromarray(la, "LA").save(tmp_path / "la.png")
    img = im.load_image(tmp_path / "la.png")
    assert img.alpha is not None and img.alpha[0, 0] == 0 and img.alpha[39, 0] == 1
    np.testing.assert_allclose(img.rgb[30, :, 0], g[30] / 255, atol=1e-6)
    np.testing.assert_allclose(img.rgb[..., 0], img.rgb[..., 2])

    Image.fromarray(g).save(tmp_path / "l.png")
    img = im.load_image(tmp_path / "l.png")
    assert img.alpha is None
    np.testing.assert_allclose(img.rgb[10, :, 1], g[10] / 255, atol=1e-6)

    Image.fromarray(g > 128).convert("1").save(tmp_path / "bits.png")
    img = im.load_image(tmp_path / "bits.png")
    assert set(np.unique(img.rgb)) == {0.0, 1.0}
    assert img.rgb[0, 0, 0] == 0.0 and img.rgb[0, 47, 0] == 1.0


def test_palette_with_and_without_transparency(tmp_path: Path) -> None:
    p = two_colour().convert("P", palette=Image.Palette.ADAPTIVE, colors=4)
    p.save(tmp_path / "p.png")
    img = im.load_image(tmp_path / "p.png")
    assert img.alpha is None
    check_two_colour(img, 0.02)

    red_index = p.getpixel((2, 2))
    p.save(tmp_path / "p_trns.png", transparency=red_index)
    img = im.load_image(tmp_path / "p_trns.png")
    assert img.alpha is not None
    assert img.alpha[20, 5] == 0.0 and img.alpha[20, 40] == 1.0


@pytest.mark.parametrize("suffix", [".png", ".tif"])
def test_16bit_keeps_relative_intensities(tmp_path: Path, suffix: str) -> None:
    values = np.array([0, 1000, 30000, 65535], np.uint16)
    a = np.repeat(np.repeat(values[None, :], 40, axis=0), 12, axis=1)  # 40 x 48
    p = tmp_path / f"deep{suffix}"
    Image.fromarray(a).save(p)
    assert file_info(p)[0].startswith("I")
    img = im.load_image(p)
    got = img.rgb[20, 6::12, 0]
    np.testing.assert_allclose(got, values / 65535.0, atol=1e-6)
    assert got[1] > 0.0 and got[2] < 1.0  # neither clipped to 8-bit range nor saturated


def test_int32_and_float_tiff(tmp_path: Path) -> None:
    a = np.tile(np.linspace(0, 60000, 48), (40, 1)).astype(np.int32)
    Image.fromarray(a).save(tmp_path / "i32.tif")
    img = im.load_image(tmp_path / "i32.tif")
    np.testing.assert_allclose(img.rgb[0, :, 0], a[0] / 65535, atol=1e-5)

    f = np.tile(np.linspace(0, 1, 48), (40, 1)).astype(np.float32)
    Image.fromarray(f).save(tmp_path / "f.tif")
    img = im.load_image(tmp_path / "f.tif")
    np.testing.assert_allclose(img.rgb[0, :, 2], f[0], atol=1e-6)


def test_cmyk_jpeg(tmp_path: Path) -> None:
    a = np.zeros((40, 96, 3), np.uint8)
    a[:, :32] = (255, 0, 0)
    a[:, 32:64] = (0, 255, 0)
    a[:, 64:] = (0, 0, 255)
    cmyk = Image.fromarray(a).convert("CMYK")
    cmyk.save(tmp_path / "cmyk.jpg", quality=95)
    assert file_info(tmp_path / "cmyk.jpg")[0] == "CMYK"
    img = im.load_image(tmp_path / "cmyk.jpg")
    for col, want in ((16, (1, 0, 0)), (48, (0, 1, 0)), (80, (0, 0, 1))):
        np.testing.assert_allclose(img.rgb[20, col], want, atol=0.06)


@pytest.mark.parametrize("orientation", [6, 8])
def test_exif_orientation(tmp_path: Path, orientation: int) -> None:
    # Stored 60 wide x 40 high, grey with a red block in the stored top-left corner.
    a = np.full((40, 60, 3), 128, np.uint8)
    a[:10, :10] = (255, 0, 0)
    exif = Image.Exif()
    exif[0x0112] = orientation
    p = tmp_path / f"rot{orientation}.jpg"
    Image.fromarray(a).save(p, quality=95, exif=exif)
    img = im.load_image(p)
    assert img.shape == (60, 40)  # displayed upright: portrait
    red = (img.rgb[..., 0] > 0.8) & (img.rgb[..., 1] < 0.3)
    v, u = np.argwhere(red).mean(axis=0)
    if orientation == 6:  # rotate 90 clockwise: stored top-left -> displayed top-right
        assert v < 10 and u > 30
    else:  # rotate 90 counter-clockwise: stored top-left -> displayed bottom-left
        assert v > 50 and u < 10


@pytest.mark.parametrize("fmt,suffix", [("GIF", ".gif"), ("WEBP", ".webp"), ("PNG", ".png")])
def test_animated_first_frame(tmp_path: Path, fmt: str, suffix: str) -> None:
    frames = [Image.new("RGB", (32, 32), RED), Image.new("RGB", (32, 32), BLUE)]
    p = tmp_path / f"anim{suffix}"
    frames[0].save(p, fmt, save_all=True, append_images=frames[1:], duration=100, loop=0)
    assert file_info(p)[1] == 2
    img = im.load_image(p)
    np.testing.assert_allclose(img.rgb[16, 16], np.array(RED) / 255, atol=0.06)


def test_bytes_source_and_name(tmp_path: Path) -> None:
    buf = io.BytesIO()
    two_colour().save(buf, "PNG")
    img = im.load_image(buf.getvalue(), name="upload.png")
    assert img.name == "upload.png"
    check_two_colour(img, 1e-6)
    with pytest.raises(InputError, match="upload.png: file is empty"):
        im.load_image(b"", name="upload.png")


# ------------------------------------------------------------------------------------------
# Bad files


def test_empty_file(tmp_path: Path) -> None:
    p = tmp_path / "x.png"
    p.write_bytes(b"")
    assert expect_error(p).endswith("x.png: file is empty")


def test_text_named_png(tmp_path: Path) -> None:
    p = tmp_path / "chair.png"
    p.write_text("this is not an image\n")
    expect_error(p, "not an image file", "PNG, JPEG")


def test_unsupported_image_format(tmp_path: Path) -> None:
    p = tmp_path / "chair.ppm"
    two_colour().save(p, "PPM")
    expect_error(p, "not supported")


def test_missing_file_and_directory(tmp_path: Path) -> None:
    expect_error(tmp_path / "nope.png", "no such file")
    d = tmp_path / "folder.png"
    d.mkdir()
    expect_error(d, "directory")


@pytest.mark.parametrize("fmt,suffix", [("PNG", ".png"), ("JPEG", ".jpg")])
def test_truncated(tmp_path: Path, fmt: str, suffix: str) -> None:
    rng = np.random.default_rng(0)
    a = rng.integers(0, 256, (128, 128, 3), dtype=np.uint8)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, fmt)
    data = buf.getvalue()
    p = tmp_path / f"cut{suffix}"
    p.write_bytes(data[: len(data) // 2])
    expect_error(p, "truncated or corrupt")
    assert im.is_image_file(p)  # recognised by its header; loading reports the damage


def test_too_small(tmp_path: Path) -> None:
    p = tmp_path / "x.png"
    Image.new("RGB", (1, 1)).save(p)
    msg = expect_error(p, "1x1 px", "too small", "16 px")
    assert msg == f"{p}: image is 1x1 px, too small (need at least 16 px on each side)"


@pytest.mark.parametrize("w,h", [(20000, 20000), (10000, 10000), (9000, 8000)])
def test_decompression_bomb_rejected_before_decoding(tmp_path: Path, w: int, h: int) -> None:
    # 400 MP: Pillow refuses to open it; 100 MP: Pillow only warns; 72 MP: only our limit.  The
    # file holds a few bytes of pixel data: decoding it would report a truncated file, so the
    # size message shows the header was judged before any decoding (speed: bench/, not here).
    p = tmp_path / "x.png"
    p.write_bytes(png_with_header(w, h))
    assert p.stat().st_size < 1000
    msg = expect_error(p, f"{w}x{h} px", f"{w * h / 1e6:.0f} MP", "64 MP limit")
    assert "larger than" in msg
    assert im.is_image_file(p)


@pytest.mark.parametrize("colour", [(255, 255, 255), (0, 0, 0), (90, 140, 200)], ids=["white", "black", "blue"])
def test_uniform_images_have_no_object(tmp_path: Path, colour: tuple[int, int, int]) -> None:
    p = tmp_path / "plain.jpg"
    Image.new("RGB", (64, 48), colour).save(p)
    img = im.load_image(p)
    with pytest.raises(InputError, match=r"plain\.jpg: no object found") as info:
        im.foreground_mask(img)
    assert "\n" not in str(info.value)


def test_fully_transparent_has_no_object(tmp_path: Path) -> None:
    p = tmp_path / "ghost.png"
    Image.new("RGBA", (64, 48), (200, 10, 10, 0)).save(p)
    img = im.load_image(p)
    assert img.alpha is not None and img.alpha.max() == 0
    with pytest.raises(InputError, match=r"ghost\.png: no object found.*transparent"):
        im.foreground_mask(img)


def test_busy_background_is_refused(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    p = tmp_path / "street.png"
    Image.fromarray(rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)).save(p)
    with pytest.raises(InputError, match=r"street\.png: cannot find the object.*--mask FILE"):
        im.foreground_mask(im.load_image(p))


# ------------------------------------------------------------------------------------------
# is_image_file


def test_is_image_file_by_content(tmp_path: Path) -> None:
    two_colour().save(tmp_path / "picture.dat", "PNG")
    assert im.is_image_file(tmp_path / "picture.dat")
    two_colour().save(tmp_path / "photo", "JPEG")
    assert im.is_image_file(str(tmp_path / "photo"))
    two_colour().save(tmp_path / "w.webp", "WEBP")
    assert im.is_image_file(tmp_path / "w.webp")
    (tmp_path / "notes.png").write_text("hello")
    assert not im.is_image_file(tmp_path / "notes.png")
    (tmp_path / "empty.png").write_bytes(b"")
    assert not im.is_image_file(tmp_path / "empty.png")
    assert not im.is_image_file(tmp_path)
    assert not im.is_image_file(tmp_path / "missing.png")
    assert not im.is_image_file(None)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------
# Masks


def draw_chair(w: int = 240, h: int = 260) -> tuple[Image.Image, np.ndarray, tuple]:
    """A dark chair on white: back frame with an opening, seat, four legs.  (image, truth, hole)."""
    truth = Image.new("L", (w, h), 0)
    d = ImageDraw.Draw(truth)
    d.rectangle((60, 20, 180, 130), fill=255)  # back
    hole = (80, 40, 160, 110)
    d.rectangle(hole, fill=0)  # opening in the back (real background)
    d.rectangle((50, 130, 190, 160), fill=255)  # seat
    for x in (55, 90, 150, 180):
        d.rectangle((x, 160, x + 5, 240), fill=255)  # legs 6 px wide
    t = np.asarray(truth) > 127
    rng = np.random.default_rng(2)
    a = np.full((h, w, 3), 255.0)
    a[t] = (70, 45, 30) + rng.normal(0, 6, (int(t.sum()), 3))  # textured dark wood
    a += rng.normal(0, 1.5, a.shape)  # sensor noise everywhere
    return Image.fromarray(np.clip(a, 0, 255).astype(np.uint8)), t, hole


def test_product_photo_mask_keeps_the_opening(tmp_path: Path) -> None:
    photo, truth, hole = draw_chair()
    p = tmp_path / "chair.jpg"
    photo.save(p, quality=80)
    img = im.load_image(p)
    m = im.foreground_mask(img)
    assert m.dtype == np.float32 and m.shape == truth.shape
    assert 0.0 <= m.min() and m.max() <= 1.0
    assert iou(m > 0.5, truth) > 0.95
    x0, y0, x1, y1 = hole
    assert (m[y0 + 3 : y1 - 2, x0 + 3 : x1 - 2] < 0.5).all()  # the opening stays open
    assert (m[200:235, 57:59] > 0.5).all()  # thin legs survive


def test_light_enclosed_part_is_filled_but_background_hole_is_not(tmp_path: Path) -> None:
    a = np.full((200, 300, 3), 255, np.uint8)
    for x0, inside in ((20, 240), (170, 255)):  # two frames: light-grey panel / see-through
        a[40:160, x0 : x0 + 110] = (40, 40, 40)
        a[55:145, x0 + 15 : x0 + 95] = inside
    p = tmp_path / "frames.png"
    Image.fromarray(a).save(p)
    m = im.foreground_mask(im.load_image(p))
    assert (m[60:140, 40:110] > 0.5).all()  # 240 grey: an object part close to the background
    assert (m[60:140, 190:260] < 0.5).all()  # 255 white: real background seen through


def test_specks_are_dropped(tmp_path: Path) -> None:
    a = np.full((200, 200, 3), 255, np.uint8)
    a[60:140, 60:140] = (20, 90, 160)
    a[10, 10] = a[180, 20] = a[15, 185] = (0, 0, 0)  # dust
    p = tmp_path / "dusty.png"
    Image.fromarray(a).save(p)
    m = im.foreground_mask(im.load_image(p))
    assert bbox(m) == (60, 60, 140, 140)


def test_object_touching_the_border(tmp_path: Path) -> None:
    a = np.full((120, 160, 3), 250, np.uint8)
    a[50:, 100:] = (120, 20, 20)  # runs off the right and bottom edges
    p = tmp_path / "edge.jpg"
    Image.fromarray(a).save(p, quality=90)
    img = im.load_image(p)
    m = im.foreground_mask(img)
    truth = np.zeros((120, 160), bool)
    truth[50:, 100:] = True
    assert iou(m > 0.5, truth) > 0.97
    assert (m[-1, 101:] > 0.5).all() and (m[51:, -1] > 0.5).all()  # border pixels kept
    rgb, mm, fr = im.prepare_model_input(img, m, foreground_ratio=0.8)
    u0, v0, u1, v1 = bbox(mm)
    assert abs(max(u1 - u0, v1 - v0) - 0.8 * IMAGE_SIZE_PX) <= 2
    assert fr.object_box == (100.0, 50.0, 160.0, 120.0)


def test_object_covering_half_the_border(tmp_path: Path) -> None:
    # A tightly cropped sofa: runs off the left, right and bottom edges (47 % of the border).
    a = np.full((100, 200, 3), 255, np.uint8)
    a[60:] = (60, 70, 110)
    a[30:60, 20:180] = (60, 70, 110)  # backrest
    p = tmp_path / "sofa.png"
    Image.fromarray(a).save(p)
    m = im.foreground_mask(im.load_image(p))
    truth = a[..., 0] < 128
    assert iou(m > 0.5, truth) > 0.98


def test_alpha_is_the_mask_and_explicit_mask_wins(tmp_path: Path) -> None:
    a = np.zeros((64, 64, 4), np.uint8)
    a[16:48, 16:48] = (10, 200, 10, 255)
    Image.fromarray(a).save(tmp_path / "cut.png")
    img = im.load_image(tmp_path / "cut.png")
    m = im.foreground_mask(img)
    np.testing.assert_array_equal(m, a[..., 3] / 255.0)
    explicit = np.zeros((64, 64), np.float32)
    explicit[:8, :8] = 1
    np.testing.assert_array_equal(im.foreground_mask(img, explicit), explicit)
    with pytest.raises(InputError, match="cut.png: the mask is empty"):
        im.foreground_mask(img, np.zeros((64, 64)))
    with pytest.raises(InputError, match="same size"):
        im.foreground_mask(img, np.ones((10, 10)))


def test_load_mask(tmp_path: Path) -> None:
    m = np.zeros((40, 60), np.uint8)
    m[10:30, 20:40] = 255
    Image.fromarray(m).save(tmp_path / "m.png")
    got = im.load_mask(tmp_path / "m.png", (40, 60))
    assert got.dtype == np.float32 and got.shape == (40, 60)
    np.testing.assert_array_equal(got, m / 255.0)

    Image.fromarray(m).convert("RGB").save(tmp_path / "m_rgb.jpg", quality=95)
    got = im.load_mask(tmp_path / "m_rgb.jpg", (80, 120))  # half-size mask: resized
    assert got.shape == (80, 120)
    assert got[40, 60] > 0.9 and got[5, 5] < 0.1

    cut = np.zeros((40, 60, 4), np.uint8)
    cut[10:30, 20:40] = (90, 30, 30, 255)  # a cut-out: dark object, alpha = mask
    Image.fromarray(cut).save(tmp_path / "cut.png")
    got = im.load_mask(tmp_path / "cut.png", (40, 60))
    assert got[20, 30] == 1.0 and got[0, 0] == 0.0

    with pytest.raises(InputError, match=r"m\.png: mask is 60x40 px but the image is 40x40"):
        im.load_mask(tmp_path / "m.png", (40, 40))
    Image.new("L", (60, 40), 0).save(tmp_path / "black.png")
    with pytest.raises(InputError, match=r"black\.png: the mask is empty"):
        im.load_mask(tmp_path / "black.png", (40, 60))
    (tmp_path / "bad.png").write_text("nope")
    with pytest.raises(InputError, match=r"bad\.png: not an image file"):
        im.load_mask(tmp_path / "bad.png", (40, 60))


# ------------------------------------------------------------------------------------------
# Model input


def test_tiny_object_in_a_corner_is_recentred(tmp_path: Path) -> None:
    a = np.full((300, 400, 3), 255, np.uint8)
    a[2:8, 3:13] = (0, 0, 0)  # 10 x 6 px near the top-left corner
    p = tmp_path / "speck.png"
    Image.fromarray(a).save(p)
    img = im.load_image(p)
    m = im.foreground_mask(img)
    assert bbox(m) == (3, 2, 13, 8)
    rgb, mm, fr = im.prepare_model_input(img, m, foreground_ratio=0.8)
    assert rgb.shape == (IMAGE_SIZE_PX, IMAGE_SIZE_PX, 3) and rgb.dtype == np.float32
    assert mm.shape == (IMAGE_SIZE_PX, IMAGE_SIZE_PX) and mm.dtype == np.float32
    u0, v0, u1, v1 = bbox(mm)
    assert abs((u1 - u0) - 0.8 * IMAGE_SIZE_PX) <= 2  # longer side at the ratio
    assert abs((v1 - v0) - 0.8 * IMAGE_SIZE_PX * 0.6) <= 2
    assert abs((u0 + u1) / 2 - IMAGE_SIZE_PX / 2) <= 1
    assert abs((v0 + v1) / 2 - IMAGE_SIZE_PX / 2) <= 1
    dark = rgb.mean(axis=2) < 0.5
    assert iou(dark, mm > 0.5) > 0.95
    assert (rgb[:5] > 0.99).all()  # padding beyond the original image is white background
    # Framing: the object's corners map onto the output box.
    corners = fr.to_model(np.array([[3.0, 2.0], [13.0, 8.0]]))
    np.testing.assert_allclose(corners, [[u0, v0], [u1, v1]], atol=1.5)
    np.testing.assert_allclose(fr.to_original(fr.to_model([[7.0, 9.0]])), [[7.0, 9.0]])
    assert fr.scale == pytest.approx(10 / (0.8 * IMAGE_SIZE_PX))


def test_object_too_small(tmp_path: Path) -> None:
    a = np.full((64, 64, 3), 255, np.uint8)
    a[30:32, 30:33] = 0
    p = tmp_path / "dot.png"
    Image.fromarray(a).save(p)
    img = im.load_image(p)
    m = np.zeros((64, 64), np.float32)
    m[30:32, 30:33] = 1
    with pytest.raises(InputError, match=r"dot\.png: object too small \(3x2 px"):
        im.prepare_model_input(img, m)


def test_framing_maps_a_marker(tmp_path: Path) -> None:
    a = np.full((180, 260, 3), 255, np.uint8)
    a[40:150, 60:200] = (90, 90, 90)
    a[70:74, 150:154] = (255, 0, 0)  # red marker centred at (u, v) = (152, 72)
    p = tmp_path / "marked.png"
    Image.fromarray(a).save(p)
    img = im.load_image(p)
    for ratio in (0.8, 0.5, None):
        rgb, mm, fr = im.prepare_model_input(img, im.foreground_mask(img), foreground_ratio=ratio)
        redness = np.clip(rgb[..., 0] - rgb[..., 1], 0, None)
        v, u = np.argwhere(redness > 0.3).mean(axis=0) + 0.5  # pixel centres at +0.5
        np.testing.assert_allclose(fr.to_original([u, v]), [152.0, 72.0], atol=0.6)


def test_keep_framing_pads_to_a_centred_square(tmp_path: Path) -> None:
    a = np.full((100, 274, 3), 255, np.uint8)
    a[:, :137] = (0, 0, 0)  # left half black, image twice as wide as high (after 274 -> 137)
    p = tmp_path / "wide.png"
    Image.fromarray(a).save(p)
    img = im.load_image(p)
    m = np.ones((100, 274), np.float32)
    rgb, mm, fr = im.prepare_model_input(img, m, foreground_ratio=None)
    assert fr.scale == pytest.approx(2.0) and fr.object_box is None
    np.testing.assert_allclose(fr.offset_px, [0.0, -87.0])
    np.testing.assert_allclose(fr.crop_box, (0.0, -87.0, 274.0, 187.0))
    # Image rows 0..99 map to model rows 43.5 .. 93.5; outside is background, mask 0.
    assert mm[68, 68] > 0.99 and mm[10, 68] == 0.0 and mm[130, 68] == 0.0
    assert rgb[68, 20].max() < 0.01 and rgb[68, 120].min() > 0.99 and rgb[10, 20].min() > 0.99


def test_composite_over_white_ignores_hidden_colour(tmp_path: Path) -> None:
    a = np.zeros((120, 120, 4), np.uint8)
    a[..., :3] = (0, 255, 0)  # green under the transparent background
    a[30:90, 30:90] = (200, 40, 40, 255)
    Image.fromarray(a).save(tmp_path / "green.png")
    img = im.load_image(tmp_path / "green.png")
    rgb, mm, _ = im.prepare_model_input(img, im.foreground_mask(img))
    green = rgb[..., 1] - np.maximum(rgb[..., 0], rgb[..., 2])
    assert green.max() < 0.02  # no green fringe anywhere
    assert (rgb[:8] > 0.99).all()
    centre = rgb[IMAGE_SIZE_PX // 2, IMAGE_SIZE_PX // 2]
    np.testing.assert_allclose(centre, np.array([200, 40, 40]) / 255, atol=0.02)


def test_save_image_round_trip(tmp_path: Path) -> None:
    rgb = np.random.default_rng(3).random((20, 30, 3)).astype(np.float32)
    im.save_image(rgb, tmp_path / "in.png")
    with Image.open(tmp_path / "in.png") as f:
        back = np.asarray(f, np.float32) / 255
    assert back.shape == (20, 30, 3) and np.abs(back - rgb).max() <= 0.5 / 255 + 1e-6
    rgba = np.concatenate([rgb, np.full((20, 30, 1), 0.5, np.float32)], axis=2)
    im.save_image(rgba, tmp_path / "in_rgba.png")
    assert file_info(tmp_path / "in_rgba.png")[0] == "RGBA"
    with pytest.raises(OutputError, match="missing does not exist"):  # the mesh writer's words
        im.save_image(rgb, tmp_path / "missing" / "x.png")


# ------------------------------------------------------------------------------------------
# Real photos (third-party, read in place; skipped when absent)


def _photo_files() -> list[Path]:
    if not PHOTOS.is_dir():
        return []
    return sorted(p for p in PHOTOS.rglob("*") if p.is_file() and im.is_image_file(p))


@pytest.mark.skipif(not PHOTOS.is_dir(), reason="shared/data/photos not present")
def test_real_photos() -> None:
    files = _photo_files()
    assert files, "no photos found"
    for p in files:
        img = im.load_image(p)
        m = im.foreground_mask(img)
        obj = m > 0.5
        coverage = float(obj.mean())
        u0, v0, u1, v1 = bbox(m)
        box_fraction = (u1 - u0) * (v1 - v0) / obj.size
        assert 0.05 < coverage < 0.9, (p.name, coverage)
        assert 0.2 < box_fraction <= 1.0, (p.name, box_fraction)
        rgb, mm, _ = im.prepare_model_input(img, m)
        bu0, bv0, bu1, bv1 = bbox(mm)
        assert abs(max(bu1 - bu0, bv1 - bv0) - 0.8 * IMAGE_SIZE_PX) <= 3, p.name
