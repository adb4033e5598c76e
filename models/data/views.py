"""Views of a shape: camera sampling for a view regime, rendering, and the view image files.

Frames and units: :mod:`disn_cli.conventions`; file layout: docs/DATA.md.  A view's depth PNG is
uint16 camera z in units of 1 / ``DEPTH_UNITS_PER_OBJECT``, 0 where the background shows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv

DEPTH_UNITS_PER_OBJECT = 10000.0


def sample_views(rng: np.random.Generator, count: int, regime: str) -> list[dict]:
    """Camera parameters for ``count`` views: azimuth stratified all around, the regime's ranges."""
    spec = cv.VIEW_REGIMES[regime]
    views = []
    for i in range(count):
        views.append(
            {
                "azimuth_deg": float((i + rng.uniform()) * 360.0 / count),
                "elevation_deg": float(rng.uniform(*spec["elevation_deg"])),
                "inplane_deg": 0.0,
                "distance_ratio": float(rng.uniform(*spec["distance_ratio"])),
                "shift": [float(x) for x in rng.uniform(-spec["shift"], spec["shift"], 3)],
            }
        )
    return views


def view_camera(params: dict, size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, RT) of a stored view's parameters for the normalised object (VIEW_SCALE applied)."""
    return camera.from_r2n2(
        params["azimuth_deg"],
        params["elevation_deg"],
        params["inplane_deg"],
        params["distance_ratio"],
        image_size=size_px,
        shift=np.asarray(params["shift"]),
        object_scale=params.get("object_scale", cv.VIEW_SCALE),
    )


def save_png(array: np.ndarray, path: Path, bits16: bool = False) -> None:
    """(H, W[, C]) uint8 array, or a uint16 image with ``bits16``, as a PNG (fast compression)."""
    if bits16:
        Image.fromarray(array.astype(np.uint16)).save(path)
    else:
        Image.fromarray(array).save(path, compress_level=1)


def write_aux_images(images: dict, views_dir: Path, name: str) -> dict:
    """Write a view's depth / normal / albedo PNGs (layout above); returns their file names."""
    depth = np.round(images["depth"] * DEPTH_UNITS_PER_OBJECT).clip(0, 65535)
    save_png(depth, views_dir / f"{name}_depth.png", bits16=True)
    normal = np.round((images["normal"] + 1) * 127.5).clip(0, 255).astype(np.uint8)
    normal[images["rgba"][..., 3] == 0] = 0
    save_png(normal, views_dir / f"{name}_normal.png")
    save_png(np.round(images["albedo"] * 255).astype(np.uint8), views_dir / f"{name}_albedo.png")
    return {
        "depth": f"views/{name}_depth.png",
        "normal": f"views/{name}_normal.png",
        "albedo": f"views/{name}_albedo.png",
    }


def render_views(
    mesh: trimesh.Trimesh, out_dir: Path, rng, count: int, size_px: int, regime: str, aux: bool = True
) -> list[dict]:
    """Render ``count`` views into out_dir/views; re-draw a view whose object touches the border."""
    from models.render import Lighting, Renderer, touches_border

    renderer = Renderer(mesh)
    (out_dir / "views").mkdir(parents=True, exist_ok=True)
    records = []
    for i, params in enumerate(sample_views(rng, count, regime)):
        for _attempt in range(30):
            K, RT = view_camera(params, size_px)
            images = renderer.render(K, RT, size_px, Lighting.random(rng))
            if not touches_border(images["rgba"][..., 3], margin_px=2):
                break
            # redraw: keep the azimuth, move further away and shrink the shift
            params = dict(params)
            params["distance_ratio"] = min(1.0, params["distance_ratio"] + 0.03)
            params["shift"] = [0.8 * x for x in params["shift"]]
            params["elevation_deg"] = float(rng.uniform(*cv.VIEW_REGIMES[regime]["elevation_deg"]))
        else:
            raise RuntimeError("could not frame the object inside the image")
        name = f"{i:02d}"
        save_png(images["rgba"], out_dir / "views" / f"{name}.png")
        files = {"rgba": f"views/{name}.png"}
        if aux:
            files.update(write_aux_images(images, out_dir / "views", name))
        records.append(
            {
                **params,
                "files": files,
                "image_size": size_px,
                "object_scale": cv.VIEW_SCALE,
                "K": K.tolist(),
                "RT": RT.tolist(),
            }
        )
    return records
