"""Contact sheet of the sub-types of one of the generator's extension tiers.

    python scripts/extension_sheet.py --tier 2 -o docs/images/second_extension_sheet.png
    python scripts/extension_sheet.py --tier 3 -o docs/images/third_extension_sheet.png

One row per sub-type: its first four shapes from the tier's first seed on (300, 400), each rendered by the project's
renderer (models.render) from a 3D-R2N2 camera at azimuth 30, 55, 80, 105 deg, elevation 20 deg,
labelled with category, seed and variant.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # models/ is not installed: the repo root

from disn_cli import camera
from disn_cli import conventions as cv
from models.render import Renderer, composite
from models.shapes.registry import SECOND_EXTENDED_SEED, THIRD_EXTENDED_SEED, make_shape

#: The (category, variant prefix) of every row of a tier's sheet, in order.
SECOND_TIER_ROWS = (
    ("chair", "shell/"),
    ("chair", "rocking/"),
    ("chair", "stool/block"),
    ("chair", "club/"),
    ("chair", "wing/"),
    ("cabinet", "hutch/"),
    ("table", "side/"),
    ("bench", "upholstered/"),
    ("bench", "beam/"),
    ("bench", "garden/"),
    ("lamp", "chandelier/"),
    ("lamp", "desk/banker"),
    ("lamp", "floor/pole"),
    ("airplane", "biplane/"),
    ("airplane", "highwing/"),
    ("airplane", "glider"),
    ("airplane", "twinboom/"),
)
THIRD_TIER_ROWS = (
    ("lamp", "floor/tree/"),
    ("lamp", "table/globe/"),
    ("lamp", "floor/track/"),
    ("table", "waterfall/"),
    ("table", "ctable/"),
    ("table", "tiered/"),
    ("table", "sawhorse"),
)
#: Per tier: its first seed and its rows.
TIERS = {2: (SECOND_EXTENDED_SEED, SECOND_TIER_ROWS), 3: (THIRD_EXTENDED_SEED, THIRD_TIER_ROWS)}
CELL_PX = 160
PER_ROW = 4
MAX_SEEDS = 400  # per row: a sub-type drawn 25-44 % of the time shows up well before this


def cell(mesh, azimuth_deg: float) -> Image.Image:
    """One rendering of ``mesh`` (aligned frame), CELL_PX square, composited on white."""
    K, RT = camera.from_r2n2(azimuth_deg, 20, 0, 0.8, CELL_PX, object_scale=cv.VIEW_SCALE)
    rgb = composite(Renderer(mesh).render(K, RT, CELL_PX)["rgba"])
    if rgb.dtype != np.uint8:
        rgb = (np.clip(rgb, 0, 1) * 255).astype(np.uint8)
    return Image.fromarray(rgb)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tier", type=int, choices=sorted(TIERS), required=True, help="extension tier")
    parser.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    args = parser.parse_args()
    first_seed, rows = TIERS[args.tier]
    sheet = Image.new("RGB", (CELL_PX * PER_ROW, CELL_PX * len(rows)), "white")
    for row, (category, prefix) in enumerate(rows):
        found = 0
        for seed in range(first_seed, first_seed + MAX_SEEDS):
            mesh = make_shape(category, seed)
            variant = mesh.metadata["variant"]
            if not variant.startswith(prefix):
                continue
            im = cell(mesh, 30 + 25 * found)
            ImageDraw.Draw(im).text((3, 3), f"{category} {seed} {variant}", fill=(0, 0, 0))
            sheet.paste(im, (CELL_PX * found, CELL_PX * row))
            found += 1
            if found == PER_ROW:
                break
        if found < PER_ROW:
            raise SystemExit(f"{category} {prefix}: {found} of {PER_ROW} shapes in {MAX_SEEDS} seeds")
    sheet.save(args.out, optimize=True)
    print(f"wrote {args.out} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
