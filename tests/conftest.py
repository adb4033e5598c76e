"""Shared fixtures: analytic model directories, real test images, and a runner for the ``disn``
command as a user runs it (a subprocess: ``python -m disn_cli ...``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image, ImageDraw

REPO = Path(__file__).resolve().parents[1]

#: Colours of the drawn test objects (RGB 0..255).
DISC_RGB = (200, 40, 40)
SQUARE_RGB = (30, 90, 200)
TRIANGLE_RGB = (40, 160, 60)


@pytest.fixture(scope="session")
def models(tmp_path_factory) -> dict[str, Path]:
    """{shape: model dir} for the analytic sphere, torus and plate (real ONNX graphs).

    Copies of the committed tests/data/analytic/ folders (export/analytic.py builds them; a test
    there checks they equal a fresh build), so the CLI's tests need no onnx and may tamper with
    their copy."""
    from export.analytic import COMMITTED_DIR

    root = tmp_path_factory.mktemp("models")
    return {shape: Path(shutil.copytree(COMMITTED_DIR / shape, root / shape)) for shape in ("sphere", "torus", "plate")}


def _disc_image(size=(200, 160)) -> Image.Image:
    im = Image.new("RGB", size, "white")
    d = ImageDraw.Draw(im)
    d.ellipse((50, 30, 150, 130), fill=DISC_RGB, outline=(120, 20, 20), width=3)
    return im


@pytest.fixture(scope="session")
def images(tmp_path_factory) -> dict[str, Path]:
    """Real image files: objects on white (PNG, JPEG), an RGBA render with transparency, and
    bad inputs (uniform, truncated, text named .png)."""
    root = tmp_path_factory.mktemp("images")
    paths = {}

    paths["disc_png"] = root / "disc.png"
    _disc_image().save(paths["disc_png"])

    paths["disc_jpg"] = root / "disc.jpg"
    _disc_image().save(paths["disc_jpg"], quality=92)

    # an RGBA render: opaque object, fully transparent background, a soft (half-alpha) rim
    rgba = Image.new("RGBA", (128, 128), (0, 0, 0, 0))
    d = ImageDraw.Draw(rgba)
    d.rectangle((28, 18, 102, 110), fill=SQUARE_RGB + (128,))
    d.rectangle((30, 20, 100, 108), fill=SQUARE_RGB + (255,))
    paths["rgba_png"] = root / "render.png"
    rgba.save(paths["rgba_png"])

    tri = Image.new("RGB", (150, 150), "white")
    ImageDraw.Draw(tri).polygon([(20, 130), (130, 130), (75, 25)], fill=TRIANGLE_RGB)
    paths["triangle_png"] = root / "triangle.png"
    tri.save(paths["triangle_png"])

    paths["blank_png"] = root / "blank.png"
    Image.new("RGB", (120, 120), "white").save(paths["blank_png"])

    data = paths["disc_png"].read_bytes()
    paths["truncated_png"] = root / "truncated.png"
    paths["truncated_png"].write_bytes(data[: len(data) // 2])

    paths["text_png"] = root / "not_an_image.png"
    paths["text_png"].write_text("this is a text file, not a picture\n")
    return paths


def all_files(folder: Path) -> list[str]:
    """Every non-directory entry under ``folder`` (hidden ones, symlinks and dangling symlinks
    included; symlinked folders not followed), as sorted relative posix paths."""
    out = []
    for root, _dirs, files in os.walk(folder):
        for f in files:
            out.append((Path(root) / f).relative_to(folder).as_posix())
    return sorted(out)


def temp_files(folder: Path) -> list[str]:
    """Entries under ``folder`` that look like temporary files: a hidden name anywhere in the
    path, or ``.tmp`` in it."""
    return [f for f in all_files(folder) if ".tmp" in f or "/." in f"/{f}"]


def disn_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    env["COLUMNS"] = "200"  # rich: no wrapped summary lines
    env.pop("FORCE_COLOR", None)
    env["NO_COLOR"] = "1"
    return env


def run_disn_cmd(*args, input: bytes | None = None, cwd=None, timeout: float = 120):
    """``python -m disn_cli ARGS`` -> CompletedProcess with bytes stdout / stderr."""
    cmd = [sys.executable, "-m", "disn_cli", *map(str, args)]
    return subprocess.run(
        cmd,
        input=input,
        capture_output=True,
        cwd=cwd,
        env=disn_env(),
        timeout=timeout,
        stdin=None if input is not None else subprocess.DEVNULL,
    )


@pytest.fixture(scope="session")
def disn():
    """Runner for the CLI as a subprocess: ``disn("reconstruct", img, "-o", out, ...)``."""
    return run_disn_cmd
