"""Reliability and security (docs/RELIABILITY.md): hostile inputs, output safety, interruption,
model integrity, determinism, load, training-side resume, and property-based checks.

Everything that touches the CLI runs it as a user does (a subprocess, ``python -m disn_cli``)
on the analytic ONNX models of export/analytic.py, with timeouts so that a hang fails the test
instead of stalling the suite.  The bad inputs are generated here, byte by byte where Pillow
cannot write them (16-bit RGB PNG, huge headers, decompression bombs).
"""

from __future__ import annotations

import io
import json
import os
import re
import resource
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image, ImageDraw

from disn_cli import conventions as cv
from disn_cli import mesh as mesh_mod
from disn_cli import octree
from tests.conftest import REPO, all_files, disn_env, run_disn_cmd, temp_files

RES = 48  # grid cells per axis of the CLI runs here (fast; the analytic sphere needs no more)
TIMEOUT = 120  # seconds: any CLI run longer than this is a hang
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


# ------------------------------------------------------------------------------ helpers


@pytest.fixture(scope="session")
def disn_models(models) -> dict[str, Path]:
    """The analytic model folders of conftest (sphere, torus, plate)."""
    return models


def disn(*args, **kw):
    kw.setdefault("timeout", TIMEOUT)
    return run_disn_cmd(*args, **kw)


def text(data: bytes) -> str:
    return data.decode("utf-8", "replace")


def shown(name: str) -> str:
    """A file name as the CLI prints it in a one-line message (control characters escaped)."""
    return "".join(c.encode("unicode_escape").decode("ascii") if ord(c) < 32 or ord(c) == 127 else c for c in name)


def error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("disn: error: ")]


def assert_one_error(proc, code: int, name: str | None = None) -> str:
    """Exit ``code``; stderr is ONE line 'disn: error: ...' naming ``name``; no traceback, no
    stdout."""
    err = text(proc.stderr)
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err, err
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1 and lines[0].startswith("disn: error: "), err
    if name is not None:
        assert shown(name) in lines[0], (name, lines[0])
    assert proc.stdout == b"", proc.stdout[:200]
    return lines[0]


def assert_valid_mesh(path: Path) -> trimesh.Trimesh:
    m = trimesh.load(path, force="mesh")  # process=True merges STL's per-face corners
    assert len(m.faces) > 100, path
    assert m.is_watertight, path
    assert m.volume > 0, path
    return m


# ------------------------------------------------------------------- image file builders


def png_chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def png_file(width: int, height: int, bit_depth: int, colour_type: int, idat: bytes, extra: bytes = b"") -> bytes:
    """A PNG from parts (Pillow cannot write 16-bit RGB or lie about the size)."""
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + extra + png_chunk(b"IDAT", idat) + png_chunk(b"IEND", b"")


def png16_rgb(rgb16: np.ndarray) -> bytes:
    """(H, W, 3) uint16 -> a 16-bit-per-channel RGB PNG (colour type 2, bit depth 16)."""
    h, w, _ = rgb16.shape
    rows = np.ascontiguousarray(rgb16.astype(">u2")).reshape(h, w * 3).view(np.uint8)
    raw = b"".join(b"\x00" + rows[i].tobytes() for i in range(h))
    return png_file(w, h, 16, 2, zlib.compress(raw, 6))


def png_bomb(side: int) -> bytes:
    """A real 1-bit grayscale PNG of side x side px, all black: a tiny file, a huge image."""
    row = b"\x00" * (1 + (side + 7) // 8)
    comp = zlib.compressobj(9)
    parts = [comp.compress(row * 1000) for _ in range(side // 1000)]
    parts.append(comp.compress(row * (side % 1000)))
    parts.append(comp.flush())
    return png_file(side, side, 1, 0, b"".join(parts))


def object_image(size=(160, 128), box=None, colour=(200, 40, 40), mode="RGB", background="white") -> Image.Image:
    """An ellipse on a plain background (the analytic models ignore what it is)."""
    w, h = size
    im = Image.new("RGB", size, background)
    box = box or (w // 4, h // 5, 3 * w // 4, 4 * h // 5)
    ImageDraw.Draw(im).ellipse(box, fill=colour, outline=(90, 20, 20), width=2)
    return im.convert(mode) if mode != "RGB" else im


def rgba_object(size=(128, 128)) -> Image.Image:
    im = Image.new("RGBA", size, (0, 0, 0, 0))
    ImageDraw.Draw(im).rectangle((30, 20, 100, 108), fill=(30, 90, 200, 255))
    return im


def _save(im: Image.Image, path: Path, fmt: str, **kw) -> None:
    im.save(path, format=fmt, **kw)


def _png_bytes(im: Image.Image) -> bytes:
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()


def _jpeg_bytes(im: Image.Image, **kw) -> bytes:
    buf = io.BytesIO()
    im.save(buf, format="JPEG", quality=90, **kw)
    return buf.getvalue()


def make_zero_byte(p):
    p.write_bytes(b"")


def make_text_png(p):
    p.write_text("just some text, renamed to look like a picture\n")


def make_truncated_png(p):
    p.write_bytes(_png_bytes(object_image())[:400])


def make_truncated_jpeg(p):
    p.write_bytes(_jpeg_bytes(object_image())[:700])


def make_png_named_jpg(p):
    p.write_bytes(_png_bytes(object_image()))


def make_jpeg_named_png(p):
    p.write_bytes(_jpeg_bytes(object_image()))


def make_one_pixel(p):
    Image.new("RGB", (1, 1), "red").save(p, format="PNG")


def make_huge_header(p):
    # IHDR says 20000 x 20000 (400 MP); the data is a few bytes
    p.write_bytes(png_file(20000, 20000, 8, 2, zlib.compress(b"\x00" * 64)))


def make_bomb(p):
    p.write_bytes(png_bomb(12000))  # 144 MP, ~20 KB


def make_sparse_giant(p):
    # a 600 MiB file that takes no disk: a PNG header then a hole
    with open(p, "wb") as f:
        f.write(_png_bytes(object_image()))
        f.truncate(600 * 2**20)


def make_all_white(p):
    Image.new("RGB", (128, 128), "white").save(p, format="PNG")


def make_all_black(p):
    Image.new("RGB", (128, 128), "black").save(p, format="PNG")


def make_all_transparent(p):
    Image.new("RGBA", (128, 128), (200, 40, 40, 0)).save(p, format="PNG")


def make_tiny_corner(p):
    im = Image.new("RGB", (200, 200), "white")
    ImageDraw.Draw(im).rectangle((6, 6, 13, 13), fill=(200, 40, 40))  # 8 x 8 px near a corner
    im.save(p, format="PNG")


def make_touching_border(p):
    object_image((160, 128), box=(70, 20, 200, 110)).save(p, format="PNG")  # cut by the right edge


def make_png16_rgb(p):
    a = np.asarray(object_image(), dtype=np.uint16) * 257
    p.write_bytes(png16_rgb(a))


def make_png16_gray(p):
    g = np.asarray(object_image().convert("L"), dtype=np.uint16) * 257
    Image.fromarray(g).save(p, format="PNG")  # uint16 -> mode I;16


def make_cmyk_jpeg(p):
    object_image(mode="CMYK").save(p, format="JPEG", quality=90)


def make_palette_transparency(p):
    im = rgba_object().convert("P", palette=Image.Palette.ADAPTIVE, colors=8)
    # index of the transparent background colour
    a = np.asarray(rgba_object())[..., 3]
    idx = int(np.asarray(im)[a == 0][0])
    im.save(p, format="PNG", transparency=idx)


def make_animated_gif(p):
    frames = [object_image(colour=c) for c in ((200, 40, 40), (40, 160, 60), (30, 90, 200))]
    frames[0].save(p, format="GIF", save_all=True, append_images=frames[1:], duration=100, loop=0)


def make_exif_rotated(p):
    exif = Image.Exif()
    exif[0x0112] = 6  # orientation: rotate 90 degrees clockwise to display
    object_image((160, 96)).save(p, format="JPEG", quality=90, exif=exif.tobytes())


def make_grayscale(p):
    object_image(mode="L").save(p, format="PNG")


def make_one_bit(p):
    object_image(mode="1").save(p, format="PNG")


def make_bmp(p):
    object_image().save(p, format="BMP")


def make_tiff(p):
    object_image().save(p, format="TIFF", compression="tiff_deflate")


def make_webp(p):
    object_image().save(p, format="WEBP", quality=90)


def make_rgba_render(p):
    rgba_object().save(p, format="PNG")


def make_pdf(p):
    p.write_bytes(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n1 0 obj <<>> endobj\ntrailer <<>>\n%%EOF\n")


def make_garbage_after_magic(p):
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + os.urandom(2000))


def make_bad_exif(p):
    # an EXIF block that claims far more entries than it holds
    bogus = b"Exif\x00\x00MM\x00*\x00\x00\x00\x08\xff\xff" + b"\x00" * 8
    data = _jpeg_bytes(object_image())
    app1 = b"\xff\xe1" + struct.pack(">H", len(bogus) + 2) + bogus
    p.write_bytes(data[:2] + app1 + data[2:])


def make_fifo(p):
    os.mkfifo(p)


def make_dir_named_png(p):
    p.mkdir()  # an empty folder named like an image


def make_dangling_symlink(p):
    p.symlink_to(p.parent / "this_file_was_deleted.png")


def make_self_loop(p):
    p.symlink_to(p.name)  # loop.png -> loop.png


def make_unreadable(p):
    object_image().save(p, format="PNG")
    p.chmod(0)


# kind: (file name, builder, expected exit code in a single-file run; 0 = a valid mesh)
CORPUS = {
    "zero-byte file": ("zero.png", make_zero_byte, 3),
    "text renamed .png": ("text.png", make_text_png, 3),
    "truncated PNG": ("truncated.png", make_truncated_png, 3),
    "truncated JPEG": ("truncated.jpg", make_truncated_jpeg, 3),
    "garbage after PNG magic": ("garbage.png", make_garbage_after_magic, 3),
    "PDF named .png": ("document.png", make_pdf, 3),
    "PNG named .jpg": ("png_inside.jpg", make_png_named_jpg, 0),
    "JPEG named .png": ("jpeg_inside.png", make_jpeg_named_png, 0),
    "1x1 image": ("one_pixel.png", make_one_pixel, 3),
    "20000x20000 header": ("huge_header.png", make_huge_header, 3),
    "decompression bomb 12000^2": ("bomb.png", make_bomb, 3),
    "600 MiB sparse file": ("giant.png", make_sparse_giant, 3),
    "all white": ("white.png", make_all_white, 3),
    "all black": ("black.png", make_all_black, 3),
    "all transparent": ("transparent.png", make_all_transparent, 3),
    "tiny object in a corner": ("tiny_corner.png", make_tiny_corner, 0),
    "object touching the border": ("border.png", make_touching_border, 0),
    "16-bit RGB PNG": ("rgb16.png", make_png16_rgb, 0),
    "16-bit grayscale PNG": ("gray16.png", make_png16_gray, 0),
    "CMYK JPEG": ("cmyk.jpg", make_cmyk_jpeg, 0),
    "palette with transparency": ("palette.png", make_palette_transparency, 0),
    "animated GIF": ("animated.gif", make_animated_gif, 0),
    "EXIF-rotated JPEG": ("rotated.jpg", make_exif_rotated, 0),
    "malformed EXIF": ("bad_exif.jpg", make_bad_exif, 0),
    "grayscale": ("gray.png", make_grayscale, 0),
    "1-bit": ("one_bit.png", make_one_bit, 0),
    "RGBA render": ("render.png", make_rgba_render, 0),
    "BMP": ("bitmap.bmp", make_bmp, 0),
    "TIFF": ("tagged.tiff", make_tiff, 0),
    "WebP": ("web.webp", make_webp, 0),
    "name with spaces": ("a name with spaces.png", make_png_named_jpg, 0),
    "unicode name": ("stühl 椅子 ✓.png", make_png_named_jpg, 0),
    "newline in name": ("new\nline.png", make_png_named_jpg, 0),
    "broken file, newline in name": ("bad\nname.png", make_text_png, 3),
    "broken file, rich markup in name": ("[bold]markup.png", make_text_png, 3),
    "directory named x.png": ("folder.png", make_dir_named_png, 3),
    "FIFO named .png": ("pipe.png", make_fifo, 3),
    "dangling symlink (deleted file)": ("gone.png", make_dangling_symlink, 3),
    "symlink loop": ("loop.png", make_self_loop, 3),
    "unreadable (mode 000)": ("locked.png", make_unreadable, 3),
}

NEEDS_NON_ROOT = {"unreadable (mode 000)"}

# kind: the words docs/RELIABILITY.md promises in its error line
MESSAGES = {
    "zero-byte file": "file is empty",
    "text renamed .png": "not an image file (expected PNG, JPEG",
    "truncated PNG": "truncated or corrupt image data",
    "truncated JPEG": "truncated or corrupt image data",
    "garbage after PNG magic": "truncated or corrupt image data",
    "PDF named .png": "PDF images are not supported",
    "1x1 image": "image is 1x1 px, too small",
    "20000x20000 header": "image is 20000x20000 px (400 MP), larger than the 64 MP limit",
    "decompression bomb 12000^2": "larger than the 64 MP limit",
    "600 MiB sparse file": "file is 600 MiB, larger than the 512 MiB limit",
    "all white": "no object found (the image is empty / uniform)",
    "all black": "no object found (the image is empty / uniform)",
    "all transparent": "no object found (the image is fully transparent)",
    "broken file, newline in name": "not an image file",
    "broken file, rich markup in name": "not an image file",
    "directory named x.png": "folder holds no image files",
    "FIFO named .png": "not a regular file",
    "dangling symlink (deleted file)": "no such file; check the path",
    "symlink loop": "Too many levels of symbolic links",
    "unreadable (mode 000)": "permission denied",
}


def build(kind: str, folder: Path) -> Path:
    name, make, _ = CORPUS[kind]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    make(path)
    return path


def runnable(kind: str) -> None:
    if kind in NEEDS_NON_ROOT and IS_ROOT:
        pytest.skip("root reads files whatever their permission bits")


# =============================================================== 1. broken and hostile inputs


@pytest.mark.parametrize("kind", list(CORPUS))
def test_hostile_input_single_file(disn_models, tmp_path, kind):
    """Each kind alone: a valid mesh (exit 0), or ONE 'disn: error:' line naming the file with
    its documented exit code; never a traceback, a hang or a partial output."""
    runnable(kind)
    name, _, code = CORPUS[kind]
    path = build(kind, tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    proc = disn("reconstruct", path, "-o", out / "mesh.obj", "--model", disn_models["sphere"], "--resolution", RES)
    if code == 0:
        assert proc.returncode == 0, text(proc.stderr)
        assert proc.stdout == b"" and b"Traceback" not in proc.stderr
        assert all_files(out) == ["mesh.obj"]
        assert_valid_mesh(out / "mesh.obj")
    else:
        message = assert_one_error(proc, code, name)
        assert MESSAGES[kind] in message, message
        assert all_files(out) == [], all_files(out)  # nothing, not even a temporary file


def test_hostile_folder_run_continues_and_reports(disn_models, tmp_path):
    """All the kinds in one folder (plus a symlink loop to the folder itself): the good ones are
    reconstructed, each bad one gets one error line, the run ends with exit 1 and a summary."""
    src = tmp_path / "in"
    kinds = [k for k in CORPUS if not (k in NEEDS_NON_ROOT and IS_ROOT)]
    for kind in kinds:
        build(kind, src)
    (src / "sub").mkdir()
    build("JPEG named .png", src / "sub")
    (src / "sub" / "loop_to_parent").symlink_to("..")  # a directory loop: not followed
    (src / "sub" / "notes.txt").write_text("not an image and not named like one\n")
    out = tmp_path / "out"
    proc = disn(
        "reconstruct",
        src,
        "-o",
        out,
        "--format",
        "ply",
        "--model",
        disn_models["sphere"],
        "--resolution",
        RES,
        "--json",
    )
    err = text(proc.stderr)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    recs = {Path(r["input"]).relative_to(src).as_posix(): r for r in map(json.loads, text(proc.stdout).splitlines())}
    expected_good, expected_bad = ["sub/jpeg_inside.png"], {}
    for kind in kinds:
        name, _, code = CORPUS[kind]
        if kind == "directory named x.png":
            continue  # a folder inside the folder: walked (empty), not an input
        if code == 0:
            expected_good.append(name)
        else:
            expected_bad[name] = code
    assert sorted(recs) == sorted(expected_good + list(expected_bad)), sorted(recs)
    for name in expected_good:
        assert recs[name]["status"] == "done", (name, recs[name])
    bad_lines = error_lines(err)
    assert len(bad_lines) == len(expected_bad), bad_lines
    for name, code in expected_bad.items():
        assert recs[name]["status"] == "failed" and recs[name]["exit_code"] == code, recs[name]
        assert sum(shown(name) in ln for ln in bad_lines) == 1, (name, bad_lines)
    # the summary: counts only; each failure was reported once, on its own error line
    assert "disn reconstruct" in err
    assert f"{len(expected_good)} │" in err and f"{len(expected_bad)} │" in err
    for name in expected_bad:
        assert err.count(shown(name)) == 1, (name, err)
    # exactly the good ones written, complete, nothing else (no temp file, no partial mesh)
    written = all_files(out)
    assert written == sorted(str(Path(n).with_suffix(".ply").as_posix()) for n in expected_good)
    for f in written:
        assert_valid_mesh(out / f)


@pytest.mark.parametrize(
    "kind", ["zero-byte file", "text renamed .png", "truncated JPEG", "decompression bomb 12000^2", "PNG named .jpg"]
)
def test_hostile_input_on_stdin(disn_models, tmp_path, kind):
    name, _, code = CORPUS[kind]
    data = build(kind, tmp_path / "in").read_bytes()
    proc = disn(
        "reconstruct",
        "-",
        "-o",
        "-",
        "--format",
        "ply",
        "--model",
        disn_models["sphere"],
        "--resolution",
        RES,
        input=data,
    )
    if code == 0:
        assert proc.returncode == 0, text(proc.stderr)
        assert proc.stdout.startswith(b"ply\n") and proc.stderr == b""
    else:
        assert_one_error(proc, code, "<stdin>")


@pytest.mark.parametrize("kind", ["text renamed .png", "truncated PNG", "all white", "1x1 image"])
def test_hostile_mask_file(disn_models, tmp_path, kind):
    name, _, _ = CORPUS[kind]
    mask = build(kind, tmp_path / "masks")
    img = build("PNG named .jpg", tmp_path / "in")
    out = tmp_path / "out"
    proc = disn(
        "reconstruct", img, "-o", out / "m.obj", "--mask", mask, "--model", disn_models["sphere"], "--resolution", RES
    )
    assert_one_error(proc, 3, name)
    assert not out.exists() or all_files(out) == []


def test_file_deleted_while_the_run_is_going(disn_models, tmp_path):
    """A file listed at the start and deleted before its turn: reported, the rest written."""
    src = tmp_path / "in"
    for i in range(8):
        build("PNG named .jpg", src)
        (src / CORPUS["PNG named .jpg"][0]).rename(src / f"im{i}.png")
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "disn_cli",
        "reconstruct",
        str(src),
        "-o",
        str(out),
        "--format",
        "ply",
        "--model",
        str(disn_models["sphere"]),
        "--resolution",
        "96",
        "--dense",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, env=disn_env()
    )
    deleted = threading.Event()

    def delete_last():
        deadline = time.monotonic() + TIMEOUT
        while not list(out.glob("*.ply")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        if proc.poll() is None and not (out / "im7.ply").exists():
            (src / "im7.png").unlink()
            deleted.set()

    t = threading.Thread(target=delete_last)
    t.start()
    try:
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        t.join()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if not deleted.is_set():
        pytest.skip("the run finished before the file could be deleted")
    err = text(err)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    (line,) = error_lines(err)
    assert "im7.png" in line and "no such file" in line
    assert all_files(out) == [f"im{i}.ply" for i in range(7)]
    for f in all_files(out):
        assert_valid_mesh(out / f)


# ============================================================================ 2. output safety


def test_existing_outputs_and_planted_symlinks_untouched_without_force(disn_models, tmp_path):
    src = tmp_path / "in"
    for n in ("a", "b", "c", "d"):
        build("PNG named .jpg", src)
        (src / CORPUS["PNG named .jpg"][0]).rename(src / f"{n}.png")
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.obj"
    victim.write_bytes(b"precious, outside the output folder\n")
    (out / "a.obj").write_bytes(b"an existing result\n")
    (out / "b.obj").symlink_to(victim)  # an output that is a symlink to a file elsewhere
    (out / "c.obj").symlink_to(outside / "created_through_a_link.obj")  # dangling link
    before = {f: os.lstat(out / f).st_mtime_ns for f in all_files(out)}
    args = ["reconstruct", src, "-o", out, "--format", "obj", "--model", disn_models["sphere"], "--resolution", RES]

    proc = disn(*args)
    err = text(proc.stderr)
    assert proc.returncode == 1, err
    lines = error_lines(err)
    assert len(lines) == 3 and all("already exists" in ln and "--force" in ln for ln in lines), err
    assert (out / "a.obj").read_bytes() == b"an existing result\n"
    assert victim.read_bytes() == b"precious, outside the output folder\n"
    assert sorted(os.listdir(outside)) == ["victim.obj"]  # nothing created through the link
    assert {f: os.lstat(out / f).st_mtime_ns for f in ["a.obj", "b.obj", "c.obj"]} == before
    assert_valid_mesh(out / "d.obj")
    assert not temp_files(out)

    # single-file mode on an existing output: exit 4, untouched
    assert_one_error(
        disn("reconstruct", src / "a.png", "-o", out / "b.obj", "--model", disn_models["sphere"], "--resolution", RES),
        4,
        "b.obj",
    )
    assert victim.read_bytes() == b"precious, outside the output folder\n"

    # --force replaces the links themselves, never what they point to
    proc = disn(*args, "--force")
    assert proc.returncode == 0, text(proc.stderr)
    assert victim.read_bytes() == b"precious, outside the output folder\n"
    assert sorted(os.listdir(outside)) == ["victim.obj"]
    for f in ("a.obj", "b.obj", "c.obj", "d.obj"):
        assert not (out / f).is_symlink()
        assert_valid_mesh(out / f)
    assert not temp_files(out)


def tree_snapshot(root: Path, skip: Path) -> dict:
    """{relative path: (size, mtime)} of everything under root except the ``skip`` subtree."""
    snap = {}
    for dirpath, dirs, files in os.walk(root):
        if Path(dirpath) == skip or skip in Path(dirpath).parents:
            continue
        for f in dirs + files:
            p = Path(dirpath) / f
            if p == skip:
                continue
            st = os.lstat(p)
            snap[p.relative_to(root).as_posix()] = (st.st_size if not p.is_dir() else 0, st.st_mtime_ns)
    return snap


def test_output_names_never_escape_the_output_folder(disn_models, tmp_path):
    src = tmp_path / "work" / "in"
    names = ["..png", "...png", ".png", "a..png", "..\\..\\evil.png", "-o.png", "--force.png"]
    for n in names:
        build("PNG named .jpg", src)
        (src / CORPUS["PNG named .jpg"][0]).rename(src / n)
    (src / "sub").mkdir()
    build("JPEG named .png", src / "sub")
    out = tmp_path / "work" / "out"
    out.mkdir()
    before = tree_snapshot(tmp_path, out)
    # a folder with odd names, and files given with '..' components and as absolute paths
    dotted = src / "sub" / ".." / "sub" / "jpeg_inside.png"
    absolute = (src / "a..png").resolve()
    for inputs in ([src], [dotted, absolute, src / "..png"]):
        proc = disn(
            "reconstruct",
            *inputs,
            "-o",
            out,
            "--format",
            "ply",
            "--model",
            disn_models["sphere"],
            "--resolution",
            RES,
            "--force",
            cwd=src,
        )
        assert proc.returncode == 0, text(proc.stderr)
    assert tree_snapshot(tmp_path, out) == before  # nothing written outside out/
    written = all_files(out)
    assert written, written
    for f in written:
        p = (out / f).resolve()
        assert out.resolve() in p.parents, f
        assert_valid_mesh(out / f)
    assert "sub/jpeg_inside.ply" in written and "jpeg_inside.ply" in written
    assert "..\\..\\evil.ply" in written  # a backslash is an ordinary character here
    assert not [f for f in written if f.endswith(".tmp")]


def test_symlinked_subfolder_in_the_output_cannot_redirect_writes(disn_models, tmp_path):
    src = tmp_path / "in"
    build("PNG named .jpg", src / "sub")
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "sub").symlink_to(elsewhere, target_is_directory=True)
    msg = assert_one_error(
        disn("reconstruct", src, "-o", out, "--model", disn_models["sphere"], "--resolution", RES), 4
    )
    assert "escape" in msg
    assert os.listdir(elsewhere) == []


def test_same_stem_twice_never_shares_an_output(disn_models, tmp_path):
    """x_2.png, a/x.png and b/x.png (and their previews) get three different outputs, even with
    --force, which would otherwise let one input of the run overwrite another's mesh."""
    paths = []
    for rel, kind in (
        ("x_2.png", "PNG named .jpg"),
        ("a/x.png", "CMYK JPEG"),
        ("b/x.png", "16-bit RGB PNG"),
        ("c/x_1.jpg", "EXIF-rotated JPEG"),
    ):
        p = build(kind, tmp_path / "in" / Path(rel).parent)
        p = p.rename(tmp_path / "in" / rel)
        paths.append(p)
    out = tmp_path / "out"
    proc = disn(
        "reconstruct",
        *paths,
        "-o",
        out,
        "--format",
        "ply",
        "--model",
        disn_models["sphere"],
        "--resolution",
        RES,
        "--force",
        "--json",
        "-q",
        "--preview",
        tmp_path / "previews",
    )
    assert proc.returncode == 0, text(proc.stderr)
    recs = [json.loads(ln) for ln in text(proc.stdout).splitlines()]
    outputs = [r["output"] for r in recs]
    assert len(set(outputs)) == 4, outputs
    assert len(all_files(out)) == 4 and len(all_files(tmp_path / "previews")) == 4


@pytest.mark.skipif(IS_ROOT, reason="root writes into read-only folders")
def test_read_only_output_folder(disn_models, tmp_path):
    build("PNG named .jpg", tmp_path / "in")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:  # refused before any image is reconstructed: one line, exit 4
        msg = assert_one_error(
            disn("reconstruct", tmp_path / "in", "-o", ro, "--model", disn_models["sphere"], "--resolution", RES, "-q"),
            4,
        )
    finally:
        ro.chmod(0o755)
    assert "permission denied" in msg and os.listdir(ro) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_destination_where_no_file_can_be_created(disn_models, tmp_path):
    """Root-proof unwritable destinations: /proc takes no new files, whatever the user."""
    img = build("PNG named .jpg", tmp_path / "in")
    msg = assert_one_error(
        disn(
            "reconstruct",
            img,
            "-o",
            f"/proc/disn-test-{os.getpid()}.obj",
            "--model",
            disn_models["sphere"],
            "--resolution",
            RES,
        ),
        4,
    )
    assert "cannot create files in /proc" in msg
    msg = assert_one_error(
        disn(
            "reconstruct",
            img,
            "-o",
            f"/proc/disn-test-{os.getpid()}/a.obj",
            "--model",
            disn_models["sphere"],
            "--resolution",
            RES,
        ),
        4,
    )


def _file_size_limit(limit: int):
    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


@pytest.mark.parametrize("mode", ["file", "folder"])
def test_full_disk_gives_exit_4_and_no_temp_file(disn_models, tmp_path, mode):
    """RLIMIT_FSIZE makes write() fail half way through the mesh, as a full disk does."""
    src = tmp_path / "in"
    for i in range(3):
        build("PNG named .jpg", src)
        (src / CORPUS["PNG named .jpg"][0]).rename(src / f"im{i}.png")
    out = tmp_path / "out"
    out.mkdir()
    (out / "existing.obj").write_bytes(b"old\n")
    target = out / "im0.obj" if mode == "file" else out
    cmd = [
        sys.executable,
        "-m",
        "disn_cli",
        "reconstruct",
        str(src / "im0.png" if mode == "file" else src),
        "-o",
        str(target),
        "--model",
        str(disn_models["sphere"]),
        "--resolution",
        str(RES),
    ]
    env = dict(disn_env(), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run(
        cmd, capture_output=True, env=env, timeout=TIMEOUT, stdin=subprocess.DEVNULL, preexec_fn=_file_size_limit(8192)
    )
    err = text(proc.stderr)
    if mode == "file":
        msg = assert_one_error(proc, 4, "im0.obj")
        assert "file too large" in msg
    else:
        assert proc.returncode == 1, err
        assert "Traceback" not in err
        lines = error_lines(err)
        assert len(lines) == 3 and all("file too large" in ln for ln in lines), err
    assert all_files(out) == ["existing.obj"]  # no partial mesh, no temporary file
    assert (out / "existing.obj").read_bytes() == b"old\n"


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_stdout_on_a_full_device(disn_models, tmp_path):
    img = build("PNG named .jpg", tmp_path / "in")
    with open("/dev/full", "wb") as full:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "disn_cli",
                "reconstruct",
                str(img),
                "-o",
                "-",
                "--format",
                "ply",
                "--model",
                str(disn_models["sphere"]),
                "--resolution",
                str(RES),
            ],
            stdout=full,
            stderr=subprocess.PIPE,
            env=disn_env(),
            timeout=TIMEOUT,
            stdin=subprocess.DEVNULL,
        )
    proc.stdout = b""
    msg = assert_one_error(proc, 4)
    assert "stdout" in msg and "No space left" in msg


def test_stdout_mode_writes_only_the_mesh(disn_models, tmp_path):
    """With a terminal on stderr (progress bars on), side files and warnings-prone inputs,
    stdout holds exactly the mesh bytes a file run writes."""
    import pty

    img = build("CMYK JPEG", tmp_path / "in")  # goes through the ICC / colour-conversion paths
    ref = tmp_path / "ref.glb"
    assert disn("reconstruct", img, "-o", ref, "--model", disn_models["sphere"], "--resolution", RES).returncode == 0
    master, slave = pty.openpty()
    chunks = []
    reader = threading.Thread(target=lambda: _drain(master, chunks))
    reader.start()
    try:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "disn_cli",
                "reconstruct",
                str(img),
                "-o",
                "-",
                "--format",
                "glb",
                "--model",
                str(disn_models["sphere"]),
                "--resolution",
                str(RES),
                "--preview",
                str(tmp_path / "p.png"),
                "--save-input",
                str(tmp_path / "i.png"),
            ],
            stdout=subprocess.PIPE,
            stderr=slave,
            stdin=subprocess.DEVNULL,
            env={k: v for k, v in disn_env().items() if k != "NO_COLOR"},
            timeout=TIMEOUT,
        )
    finally:
        os.close(slave)
        reader.join(timeout=10)
        os.close(master)
    assert proc.returncode == 0, b"".join(chunks)
    assert proc.stdout == ref.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["i.png", "in", "p.png", "ref.glb"]
    # a failing input in stdout mode: nothing at all on stdout
    assert_one_error(
        disn(
            "reconstruct",
            build("all white", tmp_path / "in"),
            "-o",
            "-",
            "--format",
            "ply",
            "--model",
            disn_models["sphere"],
        ),
        3,
        "white.png",
    )


def _drain(fd: int, chunks: list) -> None:
    while True:
        try:
            data = os.read(fd, 65536)
        except OSError:
            return
        if not data:
            return
        chunks.append(data)


# ============================================================================ 3. interruption


@pytest.mark.parametrize(
    "sig,jobs,group",
    [(signal.SIGINT, 1, False), (signal.SIGTERM, 1, False), (signal.SIGINT, 2, True), (signal.SIGTERM, 2, False)],
    ids=["SIGINT", "SIGTERM", "SIGINT-jobs2-group", "SIGTERM-jobs2"],
)
def test_interrupted_folder_run_stops_cleanly_and_resumes(disn_models, tmp_path, sig, jobs, group):
    src = tmp_path / "in"
    for i in range(8):
        build("PNG named .jpg", src)
        (src / CORPUS["PNG named .jpg"][0]).rename(src / f"im{i}.png")
    out, saved = tmp_path / "out", tmp_path / "inputs"
    args = [
        str(src),
        "-o",
        str(out),
        "--format",
        "ply",
        "--model",
        str(disn_models["sphere"]),
        "--resolution",
        "96",
        "--dense",
        "--jobs",
        str(jobs),
        "--save-input",
        str(saved),
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "disn_cli", "reconstruct", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        env=disn_env(),
        start_new_session=group,
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while not list(out.glob("*.ply")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, "finished before it could be interrupted"
        t0 = time.monotonic()
        if group:  # Ctrl-C in a terminal: the whole process group gets the signal
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        stop_seconds = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = text(err)
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "Traceback" not in err and "Exception" not in err, err
    assert "interrupted" in err and "disn reconstruct" in err  # the summary so far
    done = all_files(out)
    assert not temp_files(out), done
    assert 1 <= len(done) < 8, done  # stopped, not run to the end
    assert stop_seconds < 30
    for f in done:
        assert_valid_mesh(out / f)
    assert not temp_files(saved)
    for f in all_files(saved):  # side files are complete too
        with Image.open(saved / f) as im:
            im.load()
    kept = {f: (out / f).stat().st_mtime_ns for f in done}

    proc = disn("reconstruct", *args, "--skip-existing", "--json")
    assert proc.returncode == 0, text(proc.stderr)
    recs = [json.loads(ln) for ln in text(proc.stdout).splitlines()]
    assert sorted(r["status"] for r in recs) == sorted(["skipped"] * len(done) + ["done"] * (8 - len(done)))
    assert all_files(out) == [f"im{i}.ply" for i in range(8)]
    assert {f: (out / f).stat().st_mtime_ns for f in done} == kept
    blobs = {(out / f).read_bytes() for f in all_files(out)}
    assert len(blobs) == 1  # same image, same flags: the resumed files equal the first ones
    assert_valid_mesh(out / "im7.ply")


# ========================================================================= 4. model integrity


def _copy_model(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _manifest(d: Path) -> dict:
    return json.loads((d / "manifest.json").read_text())


def _write_manifest(d: Path, m: dict) -> None:
    (d / "manifest.json").write_text(json.dumps(m))


def _refresh_checksum(d: Path, name: str) -> None:
    """Make the manifest agree with the file again (so only a later check can catch it)."""
    from disn_cli.runtime import manifest_entry

    m = _manifest(d)
    m["files"][name] = manifest_entry(d / name)
    _write_manifest(d, m)


def _set_onnx_metadata(d: Path, name: str, key: str, value: str | None) -> None:
    onnx = pytest.importorskip("onnx")  # the training side's package; the CLI never needs it

    model = onnx.load(str(d / name))
    props = {p.key: p.value for p in model.metadata_props}
    if value is None:
        props.pop(key, None)
    else:
        props[key] = value
    del model.metadata_props[:]
    for k, v in props.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(model, str(d / name))
    _refresh_checksum(d, name)


def _truncate(d, name, keep=100):
    p = d / name
    p.write_bytes(p.read_bytes()[:keep])


def _flip_byte(d, name):
    p = d / name
    b = bytearray(p.read_bytes())
    b[len(b) // 2] ^= 0x01
    p.write_bytes(bytes(b))


MODEL_FAULTS = {
    # fault: (apply(dir), words expected in the message)
    "model file missing": (lambda d: (d / "pose.onnx").unlink(), "model file missing"),
    "model file is a folder": (lambda d: ((d / "pose.onnx").unlink(), (d / "pose.onnx").mkdir()), "missing"),
    "truncated file": (lambda d: _truncate(d, "sdf_image.onnx"), "checksum"),
    "one byte altered": (lambda d: _flip_byte(d, "sdf_points.onnx"), "checksum"),
    "truncated, checksum refreshed": (
        lambda d: (_truncate(d, "sdf_image.onnx"), _refresh_checksum(d, "sdf_image.onnx")),
        "cannot load",
    ),
    "manifest missing": (lambda d: (d / "manifest.json").unlink(), "manifest missing"),
    "manifest garbage bytes": (lambda d: (d / "manifest.json").write_bytes(b"\x00\xff{{ garbage"), "not valid JSON"),
    "manifest empty": (lambda d: (d / "manifest.json").write_bytes(b""), "not valid JSON"),
    "manifest is a JSON list": (lambda d: (d / "manifest.json").write_text("[1, 2]"), "not valid JSON"),
    "manifest omits a file": (
        lambda d: _write_manifest(
            d, {**_manifest(d), "files": {k: v for k, v in _manifest(d)["files"].items() if k != "pose.onnx"}}
        ),
        "does not list",
    ),
    "manifest names a path outside the folder": (
        lambda d: _write_manifest(
            d, {**_manifest(d), "files": {**_manifest(d)["files"], "../pose.onnx": _manifest(d)["files"]["pose.onnx"]}}
        ),
        "not a file name",
    ),
    "optional int8 part listed but missing": (
        lambda d: _write_manifest(
            d,
            {
                **_manifest(d),
                "files": {**_manifest(d)["files"], "sdf_points_int8.onnx": _manifest(d)["files"]["sdf_points.onnx"]},
            },
        ),
        "model file missing",
    ),
    "manifest size is a string": (
        lambda d: _write_manifest(
            d,
            {
                **_manifest(d),
                "files": {**_manifest(d)["files"], "pose.onnx": {**_manifest(d)["files"]["pose.onnx"], "bytes": "12"}},
            },
        ),
        "checksum",
    ),
    "conventions_version in the manifest": (
        lambda d: _write_manifest(d, {**_manifest(d), "conventions_version": "999"}),
        "conventions version",
    ),
    "conventions_version in the ONNX metadata": (
        lambda d: _set_onnx_metadata(d, "sdf_points.onnx", "conventions_version", "999"),
        "conventions metadata",
    ),
    "model folder is a file": (None, "model directory not found"),
    "model folder missing": (None, "model directory not found"),
}


def _faulty_model(disn_models, tmp_path, fault) -> Path:
    apply, _ = MODEL_FAULTS[fault]
    if fault == "model folder is a file":
        p = tmp_path / "model_file"
        p.write_text("not a folder\n")
        return p
    if fault == "model folder missing":
        return tmp_path / "no_such_model"
    d = _copy_model(disn_models["sphere"], tmp_path / "model")
    apply(d)
    return d


@pytest.mark.parametrize("fault", list(MODEL_FAULTS))
def test_model_integrity(disn_models, tmp_path, fault):
    """Every command that loads a model (reconstruct, camera, info) refuses a damaged one with
    exit 5 and one line that says what is wrong; nothing is written."""
    d = _faulty_model(disn_models, tmp_path, fault)
    words = MODEL_FAULTS[fault][1]
    img = build("PNG named .jpg", tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    commands = [["reconstruct", img, "-o", out / "m.obj", "--resolution", RES], ["info"]]
    if fault in ("one byte altered", "conventions_version in the ONNX metadata", "manifest missing"):
        commands += [["reconstruct", tmp_path / "in", "-o", out, "--resolution", RES], ["camera", img]]
    for args in commands:
        msg = assert_one_error(disn(*args, "--model", d), 5)
        assert words in msg, (args[0], msg)
    assert all_files(out) == []


def test_default_model_folder_is_validated_the_same_way(disn_models, tmp_path):
    """Without --model the shipped folder (disn_cli/weights) goes through the same checks; in a
    checkout without exported weights that is a clear exit 5, not a crash."""
    from disn_cli.runtime import DEFAULT_MODEL_DIR

    if (DEFAULT_MODEL_DIR / "manifest.json").exists():
        proc = disn("info")
        assert proc.returncode == 0, text(proc.stderr)
    else:
        msg = assert_one_error(disn("info"), 5)
        assert "manifest missing" in msg and str(DEFAULT_MODEL_DIR) in msg


GAPS = {
    # metadata and interface faults that only the load-time checks of disn_cli/runtime.py catch (exit 5)
    "manifest entry not a table": lambda d: _write_manifest(
        d, {**_manifest(d), "files": {**_manifest(d)["files"], "pose.onnx": "abc"}}
    ),
    "manifest entry without sha256": lambda d: _write_manifest(
        d,
        {**_manifest(d), "files": {**_manifest(d)["files"], "pose.onnx": {"bytes": (d / "pose.onnx").stat().st_size}}},
    ),
    "conventions_version in pose.onnx metadata": lambda d: _set_onnx_metadata(
        d, "pose.onnx", "conventions_version", "999"
    ),
    "intrinsics metadata missing": lambda d: _set_onnx_metadata(d, "sdf_points.onnx", "intrinsics", None),
    "intrinsics metadata garbage": lambda d: _set_onnx_metadata(d, "sdf_points.onnx", "intrinsics", "garbage"),
    "graph with another interface, checksum refreshed": lambda d: (
        shutil.copy(d / "pose.onnx", d / "sdf_points.onnx"),
        _refresh_checksum(d, "sdf_points.onnx"),
    ),
}


@pytest.mark.parametrize("fault", list(GAPS))
def test_model_integrity_metadata_and_interface_faults(disn_models, tmp_path, fault):
    d = _copy_model(disn_models["sphere"], tmp_path / "model")
    GAPS[fault](d)
    img = build("PNG named .jpg", tmp_path / "in")
    proc = disn("reconstruct", img, "-o", tmp_path / "m.obj", "--model", d, "--resolution", RES)
    assert_one_error(proc, 5)


# ============================================================================== 5. determinism

DETERMINISM_KINDS = ["PNG named .jpg", "CMYK JPEG", "EXIF-rotated JPEG", "16-bit RGB PNG", "palette with transparency"]


@pytest.mark.parametrize("fmt", sorted(mesh_mod.EXPORTERS))
def test_byte_identical_across_runs_and_jobs(disn_models, tmp_path, fmt):
    src = tmp_path / "in"
    for kind in DETERMINISM_KINDS:
        build(kind, src)
    blobs = []
    for run, jobs in enumerate((1, 1, 2)):
        out = tmp_path / f"out{run}"
        proc = disn(
            "reconstruct",
            src,
            "-o",
            out,
            "--format",
            fmt,
            "--model",
            disn_models["torus"],
            "--resolution",
            RES,
            "--jobs",
            jobs,
            "-q",
            "--min-part-ratio",
            "0.3",
            "--faces",
            "600",
        )
        assert proc.returncode == 0, text(proc.stderr)
        blobs.append({f: (out / f).read_bytes() for f in all_files(out)})
    assert len(blobs[0]) == len(DETERMINISM_KINDS)
    assert blobs[0] == blobs[1] == blobs[2]


# ===================================================================================== 6. load


def _rss_kb(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _fd_count(pid: int) -> int | None:
    try:
        return len(os.listdir(f"/proc/{pid}/fd"))
    except OSError:
        return None


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
def test_500_images_bounded_memory_no_leaks(disn_models, tmp_path):
    n_images = 500
    src = tmp_path / "in"
    src.mkdir()
    rng = np.random.default_rng(0)
    for i in range(n_images):
        w, h = (int(x) for x in rng.integers(32, 65, 2))
        im = Image.new("RGB", (w, h), "white")
        colour = tuple(int(c) for c in rng.integers(0, 200, 3))
        ImageDraw.Draw(im).ellipse((w // 5, h // 5, 4 * w // 5, 4 * h // 5), fill=colour)
        im.save(src / f"im{i:03d}.png")
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "disn_cli",
            "reconstruct",
            str(src),
            "-o",
            str(out),
            "--format",
            "ply",
            "--model",
            str(disn_models["sphere"]),
            "--resolution",
            "16",
            "-q",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        env=disn_env(),
    )
    samples = []  # (images written, rss kB, open fds)
    err = b""
    try:
        deadline = time.monotonic() + 900
        while proc.poll() is None and time.monotonic() < deadline:
            done = sum(1 for e in os.scandir(out) if not e.name.startswith("."))
            rss, fds = _rss_kb(proc.pid), _fd_count(proc.pid)
            if rss is not None and fds is not None and proc.poll() is None:
                samples.append((done, rss, fds))
            time.sleep(0.05)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, text(err)
    written = all_files(out)
    assert len(written) == n_images and not temp_files(out)
    early = [s for s in samples if 10 <= s[0] <= 40]
    late = [s for s in samples if s[0] >= n_images - 40]
    assert early and late, samples[:5] + samples[-5:]
    growth_mb = (max(s[1] for s in late) - early[0][1]) / 1024
    print(
        f"500 images: {len(samples)} samples; at image {early[0][0]}: RSS {early[0][1] / 1024:.1f} MB, "
        f"{early[0][2]} fds; at image {late[-1][0]}: RSS {late[-1][1] / 1024:.1f} MB, {late[-1][2]} fds; "
        f"growth {growth_mb:.1f} MB"
    )
    assert growth_mb < 50, (growth_mb, early[0], late[-1])
    assert max(s[2] for s in late) <= early[0][2] + 2, (early[0], late[-1])  # no leaked fds
    for f in written[:: n_images // 10]:
        assert_valid_mesh(out / f)


# ============================================================================ 7. training side


def _generate_cmd(out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "models.data",
        "generate",
        "--out",
        str(out),
        "--per-category",
        "3",
        "--views",
        "2",
        "--size",
        "64",
        "--categories",
        "chair",
        "--jobs",
        "1",
        "--no-aux",
        "--seed",
        "0",
    ]


def test_killed_data_generation_resumes_to_the_same_data(tmp_path):
    """SIGTERM to `python -m models.data generate` (its process group, as a terminal or a job
    scheduler does) while a shape is half written; the rerun completes, the index lists no
    temp folder, and every views.json equals an uninterrupted run's."""
    pytest.importorskip("manifold3d")
    env = disn_env()
    ref, run = tmp_path / "reference", tmp_path / "interrupted"
    done = subprocess.run(_generate_cmd(ref), capture_output=True, env=env, cwd=REPO, timeout=600)
    assert done.returncode == 0, text(done.stderr)[-2000:]

    proc = subprocess.Popen(
        _generate_cmd(run),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        env=env,
        cwd=REPO,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 300
        while (
            proc.poll() is None
            and time.monotonic() < deadline
            and not (list(run.glob("chair/*/views.json")) and list(run.glob("chair/.*/mesh.ply")))
        ):
            time.sleep(0.005)
        if proc.poll() is not None:
            pytest.skip("generation finished before it could be interrupted")
        os.killpg(proc.pid, signal.SIGTERM)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode != 0
    assert not (run / "splits.json").exists()  # the index is written at the end only

    again = subprocess.run(_generate_cmd(run), capture_output=True, env=env, cwd=REPO, timeout=600)
    assert again.returncode == 0, text(again.stderr)[-2000:]
    assert "Traceback" not in text(again.stderr)
    splits = json.loads((run / "splits.json").read_text())
    listed = sorted(s for ids in splits.values() for s in ids)
    assert listed == ["chair/chair_00000", "chair/chair_00001", "chair/chair_00002"]
    assert not [s for s in listed if "/." in s or ".tmp" in s]
    assert (
        json.loads((run / "dataset.json").read_text())["counts"]
        == json.loads((ref / "dataset.json").read_text())["counts"]
    )
    for shape in listed:
        assert (run / shape / "views.json").read_text() == (ref / shape / "views.json").read_text()
        assert (run / shape / "mesh.ply").read_bytes() == (ref / shape / "mesh.ply").read_bytes()
    # What a kill can leave on disk: only the hidden temp folder of the shape being written
    # (a worker killed by SIGTERM runs no cleanup; the rerun writes a new one and does not
    # remove the old).  It is never listed, and nothing else is left.
    hidden = [p.relative_to(run).as_posix() for p in run.glob("*/.*")]
    assert all(re.fullmatch(r"chair/\.chair_0000[0-2]\.tmp\d+", h) for h in hidden), hidden
    assert not [p for p in run.rglob("*") if p.name.startswith(".") and p.parent.parent != run]


def test_export_of_a_corrupt_checkpoint_is_one_clear_line(tmp_path):
    """The export tool on a garbage / truncated / missing checkpoint: exit 1, one line, no
    traceback (load_checkpoint's own test is tests/test_training.py)."""
    pytest.importorskip("torch")
    bad = tmp_path / "checkpoint.pt"
    bad.write_bytes(b"PK\x03\x04 this is not a torch checkpoint" + os.urandom(256))
    for ckpt in (bad, tmp_path / "missing.pt"):
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "export.onnx_export",
                "--checkpoint",
                str(ckpt),
                "--out",
                str(tmp_path / "exported"),
            ],
            capture_output=True,
            env=disn_env(),
            cwd=REPO,
            timeout=300,
        )
        err = text(proc.stderr)
        assert proc.returncode == 1, err
        assert "Traceback" not in err
        assert err.strip().splitlines() == [err.strip()] and "cannot read checkpoint" in err, err
        assert not (tmp_path / "exported").exists() or not any((tmp_path / "exported").iterdir())


# ============================================================== 8. property-based (hypothesis)

#: Few examples by default (the suite stays fast); DISN_HYPOTHESIS_EXAMPLES=200 for a deeper search.
PROPERTY = settings(
    max_examples=int(os.environ.get("DISN_HYPOTHESIS_EXAMPLES", "15")),
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

_coord = st.floats(-0.8, 0.8, allow_nan=False)
_sphere = st.tuples(st.just("sphere"), st.tuples(_coord, _coord, _coord), st.floats(0.02, 0.5))
_box = st.tuples(
    st.just("box"),
    st.tuples(_coord, _coord, _coord),
    st.tuples(st.floats(0.01, 0.4), st.floats(0.01, 0.4), st.floats(0.01, 0.4)),
)


def union_sdf(parts):
    """Exact-SDF spheres and boxes, united by min (1-Lipschitz), numpy float64 -> float32."""

    def f(points):
        p = np.asarray(points, dtype=np.float64)
        best = np.full(len(p), np.inf)
        for kind, centre, size in parts:
            q = p - np.asarray(centre)
            if kind == "sphere":
                d = np.linalg.norm(q, axis=1) - size
            else:
                e = np.abs(q) - np.asarray(size)
                d = np.linalg.norm(np.maximum(e, 0.0), axis=1) + np.minimum(e.max(axis=1), 0.0)
            best = np.minimum(best, d)
        return best.astype(np.float32)

    return f


@PROPERTY
@given(
    parts=st.lists(st.one_of(_sphere, _box), min_size=1, max_size=6),
    resolution=st.sampled_from([32, 48, 64]),
    base=st.sampled_from([4, 8, 16]),
    level=st.sampled_from([0.0, 0.0, 0.02, -0.01]),
)
def test_octree_signs_equal_dense_on_random_unions(parts, resolution, base, level):
    """The lipschitz bound's guarantee: exact SDFs (1-Lipschitz) give dense's signs and mesh."""
    f = union_sdf(parts)
    base = min(base, resolution)
    grid, stats = octree.evaluate_grid(
        f, resolution, base_resolution=base, batch_points=4096, level=level, bound="lipschitz"
    )
    dense, _ = octree.evaluate_dense(f, resolution, batch_points=4096)
    assert grid.shape == dense.shape == (resolution + 1,) * 3
    np.testing.assert_array_equal(grid > level, dense > level)
    np.testing.assert_array_equal(grid < level, dense < level)
    assert stats.evaluated_points <= stats.dense_points
    if (dense < level).any() and (dense > level).any():
        a = mesh_mod.extract_surface(grid, level)
        b = mesh_mod.extract_surface(dense, level)
        np.testing.assert_array_equal(a.faces, b.faces)
        np.testing.assert_array_equal(a.vertices, b.vertices)


@PROPERTY
@given(
    parts=st.lists(st.one_of(_sphere, _box), min_size=1, max_size=6),
    resolution=st.sampled_from([32, 48, 64]),
    base=st.sampled_from([8, 16]),
    level=st.sampled_from([0.0, 0.0, 0.02, -0.01]),
)
def test_local_bound_loses_only_sub_cell_parts_on_random_unions(parts, resolution, base, level):
    """The default (local) bound is measured, not proved: on exact SDFs it may lose a part
    thinner than one fine cell (which the dense grid itself samples only where a node happens
    to fall inside it), nothing else, and it never invents inside nodes (unions of solids have
    no voids; a void thinner than one fine cell can be filled, the mirror image of a lost part;
    bench/bench_octree.py measures the bound's evaluations against dense)."""
    f = union_sdf(parts)
    base = min(base, resolution)
    grid, stats = octree.evaluate_grid(f, resolution, base_resolution=base, batch_points=4096, level=level)
    dense, _ = octree.evaluate_dense(f, resolution, batch_points=4096)
    assert not ((grid < level) & (dense >= level)).any()
    lost = np.argwhere((grid >= level) & (dense < level))
    if lost.size:
        h = cv.grid_spacing(resolution + 1)
        points = cv.grid_to_object(lost.astype(np.float64), resolution + 1)
        thin = [p for p in parts if 2 * (p[2] if p[0] == "sphere" else min(p[2])) + 2 * level < h]
        assert thin, "a node of a part at least one cell thick was lost"
        assert (union_sdf(thin)(points) < level).all()
    assert stats.evaluated_points <= stats.dense_points


_PRIMITIVES = {
    "box": lambda r: trimesh.creation.box(extents=r.uniform(0.2, 1.5, 3)),
    "icosphere": lambda r: trimesh.creation.icosphere(subdivisions=int(r.integers(1, 3)), radius=r.uniform(0.2, 1.0)),
    "cylinder": lambda r: trimesh.creation.cylinder(
        radius=r.uniform(0.1, 0.6), height=r.uniform(0.2, 1.5), sections=int(r.integers(6, 24))
    ),
    "capsule": lambda r: trimesh.creation.capsule(height=r.uniform(0.2, 1.0), radius=r.uniform(0.1, 0.4), count=[8, 8]),
    "cone": lambda r: trimesh.creation.cone(
        radius=r.uniform(0.1, 0.6), height=r.uniform(0.2, 1.2), sections=int(r.integers(6, 24))
    ),
    "annulus": lambda r: trimesh.creation.annulus(
        r_min=0.2, r_max=r.uniform(0.3, 0.8), height=r.uniform(0.1, 0.8), sections=16
    ),
}


@PROPERTY
@given(
    kinds=st.lists(st.sampled_from(sorted(_PRIMITIVES)), min_size=1, max_size=3),
    seed=st.integers(0, 2**31 - 1),
    scale=st.sampled_from([1e-3, 1.0, 37.0]),
)
def test_exporters_round_trip_random_meshes(kinds, seed, scale):
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    parts = []
    for kind in kinds:
        part = _PRIMITIVES[kind](rng)
        transform = trimesh.transformations.random_rotation_matrix(rng.random(3))
        transform[:3, 3] = rng.uniform(-2, 2, 3)
        part.apply_transform(transform)
        parts.append(part)
    tm = trimesh.util.concatenate(parts)
    tm.apply_scale(scale)
    tm.merge_vertices()  # one vertex per position, so that colours are per position
    colours = np.concatenate(
        [rng.integers(0, 256, (len(tm.vertices), 3)), np.full((len(tm.vertices), 1), 255)], axis=1
    ).astype(np.uint8)
    m = mesh_mod.Mesh(tm.vertices, tm.faces, colours)
    extent = float(np.abs(m.vertices).max())
    with tempfile.TemporaryDirectory() as tmp:
        for ext, exporter in mesh_mod.EXPORTERS.items():
            path = Path(tmp) / f"random.{ext}"
            size = mesh_mod.write_mesh_atomic(m, path)
            assert size == path.stat().st_size
            assert sorted(os.listdir(tmp)) == sorted(
                f"random.{e}" for e in mesh_mod.EXPORTERS if (Path(tmp) / f"random.{e}").exists()
            )
            back = trimesh.load(path, force="mesh")
            assert len(back.faces) == m.n_faces, ext
            assert len(back.vertices) == m.n_vertices, ext
            dist, idx = cKDTree(m.vertices.astype(np.float64)).query(back.vertices)
            assert dist.max() <= 1e-6 * max(extent, 1.0), (ext, dist.max())
            assert abs(back.volume - tm.volume) <= 1e-4 * abs(tm.volume) + 1e-9, ext
            if exporter.supports_color:
                got = np.asarray(back.visual.vertex_colors)[:, :3]
                np.testing.assert_array_equal(got, colours[idx, :3], err_msg=ext)
