"""The data set: generation from procedural shapes, import of meshes / ShapeNet, and preview.

On-disk layout (docs/DATA.md describes it in full)::

    DATA/
      dataset.json                 how it was made: source, seed, regime, size, views, counts
      splits.json                  {"train": [shape ids], "val": [...], "test": [...]}
      <category>/<shape_id>/
        mesh.ply                   normalised watertight mesh (object frame), per-face colours
        samples.npz                points (N, 3) float32, sdf (N,) float32, scheme
        eval.npz                   surface_points/normals, occupancy_points/occupancy
        views.json                 per view: file names, K, RT, azimuth, elevation, ratio, shift
        views/00.png ..            RGBA (transparent background), size x size
        views/00_depth.png         uint16, camera z in units of 1/DEPTH_UNITS_PER_OBJECT, 0 = empty
        views/00_normal.png        camera-frame normal, (n + 1) / 2 * 255
        views/00_albedo.png        unshaded colour

A shape folder appears only complete: it is written to a hidden temp folder then renamed, so a
killed run leaves nothing half-written, and a rerun skips finished shapes and resumes.

Commands::

    python -m models.data generate --out DIR --per-category N --views V --size 137 --regime easy --seed S
    python -m models.data import-meshes MESH_DIR --out DIR --category chair --views V
    python -m models.data import-shapenet SHAPENET_DIR --renderings R2N2_DIR --out DIR
    python -m models.data preview DIR -o sheet.png
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv

DATASET_VERSION = 1
DEPTH_UNITS_PER_OBJECT = 10000.0
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.1, "test": 0.1}


def split_of(seed: int) -> str:
    """Split of a procedural shape, by its seed: test if seed % 10 == 9, val if 8, else train."""
    return {9: "test", 8: "val"}.get(seed % 10, "train")


def shape_rng(*keys) -> np.random.Generator:
    """A generator seeded from strings/ints (stable across runs and machines)."""
    words = [zlib.crc32(str(k).encode()) for k in keys]
    return np.random.default_rng(words)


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


def _save_png(array: np.ndarray, path: Path, bits16: bool = False) -> None:
    if bits16:
        Image.fromarray(array.astype(np.uint16)).save(path)
    else:
        Image.fromarray(array).save(path, compress_level=1)


def write_aux_images(images: dict, views_dir: Path, name: str) -> dict:
    """Write a view's depth / normal / albedo PNGs (layout above); returns their file names."""
    depth = np.round(images["depth"] * DEPTH_UNITS_PER_OBJECT).clip(0, 65535)
    _save_png(depth, views_dir / f"{name}_depth.png", bits16=True)
    normal = np.round((images["normal"] + 1) * 127.5).clip(0, 255).astype(np.uint8)
    normal[images["rgba"][..., 3] == 0] = 0
    _save_png(normal, views_dir / f"{name}_normal.png")
    _save_png(np.round(images["albedo"] * 255).astype(np.uint8), views_dir / f"{name}_albedo.png")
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
        _save_png(images["rgba"], out_dir / "views" / f"{name}.png")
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


@contextmanager
def atomic_shape_dir(shape_dir: Path):
    """Yield a hidden temp folder that becomes ``shape_dir`` only if the block completes."""
    tmp = shape_dir.parent / f".{shape_dir.name}.tmp{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / "views").mkdir(parents=True)
    try:
        yield tmp
        if shape_dir.exists():
            shutil.rmtree(shape_dir)
        os.replace(tmp, shape_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_mesh_and_samples(
    mesh: trimesh.Trimesh, folder: Path, rng, sdf_method: str = "watertight", scheme: str = "bands"
) -> None:
    """mesh.ply, samples.npz and eval.npz of one shape into ``folder``."""
    from models import sdf

    mesh.export(folder / "mesh.ply")
    points, values = sdf.SAMPLERS[scheme](mesh, rng, method=sdf_method)
    np.savez(folder / "samples.npz", points=points, sdf=values, scheme=scheme)
    np.savez(folder / "eval.npz", **sdf.evaluation_targets(mesh, rng, method=sdf_method))


def write_shape(
    mesh: trimesh.Trimesh,
    shape_dir: Path,
    rng,
    views: int,
    size_px: int,
    regime: str,
    sdf_method: str = "watertight",
    scheme: str = "bands",
    aux: bool = True,
) -> None:
    """Write one complete shape folder atomically (temp folder + rename)."""
    with atomic_shape_dir(shape_dir) as tmp:
        write_mesh_and_samples(mesh, tmp, rng, sdf_method, scheme)
        records = render_views(mesh, tmp, rng, views, size_px, regime, aux=aux)
        (tmp / "views.json").write_text(json.dumps({"views": records}, indent=1))


def _generate_one(job) -> tuple[str, float]:
    root, category, seed, views, size_px, regime, scheme, aux = job
    from models.shapes import make_shape

    t0 = time.perf_counter()
    shape_id = f"{category}_{seed:05d}"
    shape_dir = Path(root) / category / shape_id
    if (shape_dir / "views.json").exists():
        return shape_id, 0.0
    mesh = make_shape(category, seed)
    write_shape(
        mesh, shape_dir, shape_rng("views", category, seed, regime), views, size_px, regime, scheme=scheme, aux=aux
    )
    return shape_id, time.perf_counter() - t0


def write_index(root: Path, meta: dict) -> dict:
    """(Re)write dataset.json and splits.json from the finished shape folders."""
    splits = {name: [] for name in SPLIT_FRACTIONS}
    for views_file in sorted(root.glob("*/*/views.json")):
        shape_dir = views_file.parent
        if shape_dir.name.startswith("."):  # a temp folder of a killed run
            continue
        seed = int(shape_dir.name.rsplit("_", 1)[1])
        splits[split_of(seed)].append(f"{shape_dir.parent.name}/{shape_dir.name}")
    (root / "splits.json").write_text(json.dumps(splits, indent=1))
    meta = {
        **meta,
        "version": DATASET_VERSION,
        "conventions_version": cv.CONVENTIONS_VERSION,
        "counts": {k: len(v) for k, v in splits.items()},
    }
    (root / "dataset.json").write_text(json.dumps(meta, indent=1))
    return meta


def generate(
    out: Path,
    per_category: int,
    views: int,
    size_px: int,
    regime: str,
    seed: int,
    categories: list[str] | None = None,
    jobs: int = 2,
    scheme: str = "bands",
    aux: bool = True,
) -> dict:
    """Generate (or resume) a procedural data set; returns the dataset.json contents."""
    from rich.progress import Progress

    from models.shapes import CATEGORIES

    categories = list(categories or CATEGORIES)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob("*/.*.tmp*"):  # temp folders of a killed earlier run
        shutil.rmtree(stale, ignore_errors=True)
    work = [
        (str(out), c, seed + i, views, size_px, regime, scheme, aux) for i in range(per_category) for c in categories
    ]
    t0 = time.perf_counter()
    with Progress(transient=False) as progress, ProcessPoolExecutor(jobs) as pool:
        task = progress.add_task("shapes", total=len(work))
        for _ in pool.map(_generate_one, work, chunksize=1):
            progress.advance(task)
    seconds = time.perf_counter() - t0
    meta = {
        "source": "procedural",
        "seed": seed,
        "per_category": per_category,
        "views": views,
        "image_size": size_px,
        "regime": regime,
        "scheme": scheme,
        "categories": categories,
        "generation_seconds_last_run": round(seconds, 1),
    }
    return write_index(out, meta)


def preview(root: Path, output: Path, per_category: int = 6, view: int = 0) -> None:
    """Contact sheet: one row per category, the first ``per_category`` shapes' view ``view``."""
    rows = []
    for category_dir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        tiles = []
        shapes = sorted(p for p in category_dir.iterdir() if not p.name.startswith("."))
        for shape_dir in shapes[:per_category]:
            f = shape_dir / "views" / f"{view:02d}.png"
            if f.exists():
                im = Image.open(f).convert("RGBA")
                bg = Image.new("RGBA", im.size, (255, 255, 255, 255))
                tiles.append(Image.alpha_composite(bg, im).convert("RGB"))
        if tiles:
            rows.append((category_dir.name, tiles))
    if not rows:
        raise SystemExit(f"{root}: no rendered shapes found")
    tile = rows[0][1][0].size[0]
    label_w = 110
    sheet = Image.new("RGB", (label_w + tile * per_category, tile * len(rows)), "white")
    from PIL import ImageDraw

    draw = ImageDraw.Draw(sheet)
    for r, (name, tiles) in enumerate(rows):
        draw.text((5, r * tile + tile // 2), name, fill="black")
        for c, im in enumerate(tiles):
            sheet.paste(im, (label_w + c * tile, r * tile))
    sheet.save(output)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m models.data", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="generate or resume a procedural data set")
    g.add_argument("--out", type=Path, required=True)
    g.add_argument("--per-category", type=int, default=20)
    g.add_argument("--views", type=int, default=24)
    g.add_argument("--size", type=int, default=cv.IMAGE_SIZE_PX, help="image side in px")
    g.add_argument("--regime", choices=sorted(cv.VIEW_REGIMES), default="easy")
    g.add_argument("--seed", type=int, default=0, help="first shape seed")
    g.add_argument("--categories", nargs="*", default=None)
    g.add_argument("--jobs", type=int, default=2)
    g.add_argument("--scheme", choices=["bands", "gaussian"], default="bands")
    g.add_argument("--no-aux", action="store_true", help="skip depth/normal/albedo images")
    p = sub.add_parser("preview", help="contact sheet PNG of a data set")
    p.add_argument("root", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--per-category", type=int, default=6)
    from models import importers

    importers.add_commands(sub)
    args = parser.parse_args(argv)
    if args.command == "generate":
        meta = generate(
            args.out,
            args.per_category,
            args.views,
            args.size,
            args.regime,
            args.seed,
            args.categories,
            args.jobs,
            args.scheme,
            not args.no_aux,
        )
        print(json.dumps(meta["counts"]), f"in {meta['generation_seconds_last_run']} s")
    elif args.command == "preview":
        preview(args.root, args.output, args.per_category)
        print(args.output)
    else:
        return importers.run_command(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
