"""Regenerate the bundled examples/ from the project's own procedural shapes (held-out seeds,
never in any generated training set: seeds >= 1000 with seed % 10 == 9, the test rule).

    python -m models.examples --out examples
Writes <name>.png (RGBA, transparent background) or .jpg (on white, like a product photo),
<name>_gt.ply (the normalised ground-truth mesh) and <name>_camera.json (K, RT of the image).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv
from models.render import Lighting, Renderer, composite
from models.shapes import make_shape

EXAMPLES = [  # name, category, seed, azimuth, elevation, ratio, size px, format
    ("chair", "chair", 1009, 35.0, 25.0, 0.8, 256, "png"),
    ("table", "table", 1019, 60.0, 28.0, 0.85, 256, "png"),
    ("airplane", "airplane", 1029, 140.0, 22.0, 0.8, 256, "png"),
    ("lamp", "lamp", 1039, 20.0, 24.0, 0.8, 256, "png"),
    ("sofa", "sofa", 1049, 30.0, 25.0, 0.85, 320, "jpg"),
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m models.examples")
    parser.add_argument("--out", type=Path, default=Path("examples"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, category, seed, az, el, ratio, size, fmt in EXAMPLES:
        mesh = make_shape(category, seed, extended=False)  # the shapes the bundled examples were made of
        K, RT = camera.from_r2n2(az, el, 0.0, ratio, image_size=size, object_scale=cv.VIEW_SCALE)
        rgba = Renderer(mesh).render(K, RT, size, Lighting.default())["rgba"]
        if fmt == "png":
            Image.fromarray(rgba).save(args.out / f"{name}.png")
        else:
            rgb = (composite(rgba) * 255).round().astype(np.uint8)
            Image.fromarray(rgb).save(args.out / f"{name}.jpg", quality=92)
        mesh.export(args.out / f"{name}_gt.ply")
        (args.out / f"{name}_camera.json").write_text(json.dumps({"K": K.tolist(), "RT": RT.tolist()}) + "\n")
        print(args.out / f"{name}.{fmt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
