"""Contact sheet of every photo and rendering in ../shared/data through the CLI.

    python scripts/contact_sheet.py --model disn_cli/weights -o docs/images/real_contact_sheet_v0.4.1.png

Each input (photos/, shapenet_renderings/ and view 00 of the 3D-R2N2 car in camera_convention/)
goes through ``disn reconstruct IMAGE -o MESH --preview PICTURE --resolution 128`` (the CLI's
defaults otherwise: estimated camera, re-crop); the preview's panels are the input, the mesh
from the estimated camera, the side and the back.  The previews are scaled and laid out in a
grid under the input's path, so the same sheet can be made for another model (``--model``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg"}
CAR_VIEW = "camera_convention/pixel2mesh_car_02958343_1a0bc9ab/rendering/00.png"
LABEL_HEIGHT = 16


def inputs(shared: Path) -> list[Path]:
    """Every image under photos/ and shapenet_renderings/, then the car's view 00."""
    found = []
    for folder in ("photos", "shapenet_renderings"):
        found += sorted(p for p in (shared / folder).rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    car = shared / CAR_VIEW
    if car.exists():
        found.append(car)
    return found


def reconstruct(image: Path, work: Path, index: int, model: Path | None, resolution: int) -> Path | None:
    """The CLI's preview picture of one input, or None when the CLI failed (reported)."""
    mesh, preview = work / f"{index:02d}.ply", work / f"{index:02d}_preview.png"
    command = [sys.executable, "-m", "disn_cli", "reconstruct", str(image), "-o", str(mesh)]
    command += ["--preview", str(preview), "--resolution", str(resolution), "--force", "--quiet"]
    if model is not None:
        command += ["--model", str(model)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0 or not preview.exists():
        print(f"{image}: the CLI failed ({done.returncode}): {done.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    return preview


def compose(items: list[tuple[str, Path | None]], columns: int, scale: float) -> Image.Image:
    """Grid of (label, preview) cells; a failed input gets a labelled empty cell."""
    pictures = [Image.open(p).convert("RGB") if p else None for _, p in items]
    ref = next(p for p in pictures if p is not None)
    w, h = round(ref.width * scale), round(ref.height * scale)
    rows = -(-len(items) // columns)
    sheet = Image.new("RGB", (columns * w, rows * (h + LABEL_HEIGHT)), "white")
    draw = ImageDraw.Draw(sheet)
    for i, ((label, _), picture) in enumerate(zip(items, pictures, strict=True)):
        x, y = (i % columns) * w, (i // columns) * (h + LABEL_HEIGHT)
        draw.text((x + 4, y + 2), label if picture else f"{label}: no mesh", fill=(0, 0, 160))
        if picture is not None:
            sheet.paste(picture.resize((w, h), Image.LANCZOS), (x, y + LABEL_HEIGHT))
    return sheet


def save_small(sheet: Image.Image, path: Path, max_bytes: int) -> None:
    """PNG; a 256-colour palette when the full-colour file is over ``max_bytes``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path, optimize=True)
    if path.stat().st_size > max_bytes:
        sheet.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, default=None, help="model folder (default: the shipped one)")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--shared", type=Path, default=SHARED)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--columns", type=int, default=2)
    parser.add_argument("--scale", type=float, default=0.6, help="of each 1024 px wide preview")
    parser.add_argument("--max-bytes", type=int, default=1_500_000)
    args = parser.parse_args(argv)
    images = inputs(args.shared)
    if not images:
        print(f"{args.shared}: no images found", file=sys.stderr)
        return 1
    items = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, image in enumerate(images):
            preview = reconstruct(image, Path(tmp), i, args.model, args.resolution)
            items.append((str(image.relative_to(args.shared)), preview))
            print(f"{i + 1}/{len(images)} {image.relative_to(args.shared)}", file=sys.stderr, flush=True)
        if not any(p for _, p in items):
            print("no input gave a mesh", file=sys.stderr)
            return 1
        sheet = compose(items, args.columns, args.scale)
    save_small(sheet, args.output, args.max_bytes)
    print(f"{args.output}: {len(images)} inputs, {sheet.width} x {sheet.height} px, {args.output.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
