"""The data set: generation from procedural shapes, import of meshes / ShapeNet, and preview.

On-disk layout (docs/DATA.md describes it in full)::

    DATA/
      dataset.json                 how it was made: source, seed, regime, size, views, counts
      splits.json                  {"train": [shape ids], "val": [...], "test": [...], "heldout": [...]}
      families.json                {shape id: family variant (procedural) or null (imported)}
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
    python -m models.data index DIR          (re)write splits.json / families.json / dataset.json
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

# ---------------------------------------------------------------------------------------------
# splits: the one owner of the split rule (procedural seeds, imported stems, held-out families)

#: Fractions of the seed rule: a shape number n goes by n % SPLIT_MODULUS to train, val, test
#: in this order of residues (0-7 train, 8 val, 9 test).
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.1, "test": 0.1}
SPLIT_MODULUS = 10
#: Every split of splits.json; "heldout" holds the procedural shapes of a held-out family.
SPLITS = (*SPLIT_FRACTIONS, "heldout")
#: Imported shape folders end in ``_<crc32(stem) % SHAPE_NUMBER_MOD>`` (5 digits).
SHAPE_NUMBER_MOD = 100000

#: Per category, the family never trained on: (rule, text) matched against the shape's variant
#: (``make_shape(category, seed).metadata["variant"]``); rules: prefix, suffix, contains, equals.
HELDOUT_FAMILIES: dict[str, tuple[str, str]] = {
    "airplane": ("equals", "fighter"),
    "bench": ("prefix", "frame/"),
    "cabinet": ("prefix", "shelves/"),
    "car": ("equals", "pickup"),
    "chair": ("prefix", "sled/"),
    "display": ("equals", "crt"),
    "lamp": ("contains", "/tripod/"),
    "loudspeaker": ("equals", "column"),
    "rifle": ("equals", "shotgun"),
    "sofa": ("prefix", "sectional/"),
    "table": ("suffix", "/pedestal"),
    "telephone": ("equals", "feature"),
    "watercraft": ("equals", "submarine"),
}
_MATCHERS = {
    "prefix": str.startswith,
    "suffix": str.endswith,
    "contains": lambda variant, text: text in variant,
    "equals": str.__eq__,
}


def _residue_splits() -> tuple[str, ...]:
    table = []
    for name, fraction in SPLIT_FRACTIONS.items():
        table += [name] * round(fraction * SPLIT_MODULUS)
    if len(table) != SPLIT_MODULUS:
        raise ValueError(f"SPLIT_FRACTIONS {SPLIT_FRACTIONS} are not multiples of 1/{SPLIT_MODULUS}")
    return tuple(table)


_RESIDUE_SPLITS = _residue_splits()


def split_of(seed: int) -> str:
    """Split of a shape number (a procedural seed, or an imported stem's crc32 number) by the
    seed rule: ``SPLIT_FRACTIONS`` over ``seed % SPLIT_MODULUS`` (9 test, 8 val, else train)."""
    return _RESIDUE_SPLITS[seed % SPLIT_MODULUS]


def shape_number(stem: str) -> int:
    """crc32 of an imported shape's (sanitised) stem mod 100000: its folder suffix and split."""
    return zlib.crc32(stem.encode("utf-8")) % SHAPE_NUMBER_MOD


def split_of_stem(stem: str) -> str:
    """Split of an imported shape: the seed rule on :func:`shape_number` (never held out)."""
    return split_of(shape_number(stem))


def is_heldout_family(category: str, variant: str | None) -> bool:
    """True when a procedural shape's variant belongs to its category's held-out family."""
    rule = HELDOUT_FAMILIES.get(category)
    if rule is None or variant is None:
        return False
    kind, text = rule
    return bool(_MATCHERS[kind](variant, text))


def split_of_shape(category: str, seed: int, variant: str | None) -> str:
    """Split of one shape: "heldout" for a held-out family, else the seed rule.

    ``variant``: the procedural family variant, None for an imported shape (seed rule only).
    """
    return "heldout" if is_heldout_family(category, variant) else split_of(seed)


def procedural_variant(category: str, seed: int) -> str:
    """The family variant the generator draws for (category, seed) (builds the shape: 15-60 ms)."""
    from models.shapes import make_shape

    return make_shape(category, seed).metadata["variant"]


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


def _generate_one(job) -> tuple[str, str | None, float]:
    """(shape id, family variant or None when the shape was already there, seconds)."""
    root, category, seed, views, size_px, regime, scheme, aux = job
    from models.shapes import make_shape

    t0 = time.perf_counter()
    shape_id = f"{category}/{category}_{seed:05d}"
    shape_dir = Path(root) / shape_id
    if (shape_dir / "views.json").exists():
        return shape_id, None, 0.0
    mesh = make_shape(category, seed)
    write_shape(
        mesh, shape_dir, shape_rng("views", category, seed, regime), views, size_px, regime, scheme=scheme, aux=aux
    )
    return shape_id, mesh.metadata["variant"], time.perf_counter() - t0


def _write_json_atomic(path: Path, value) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(value, indent=1))
    os.replace(tmp, path)


def _procedural_seed(category: str, folder_name: str) -> int | None:
    """The seed of a folder named like the generator's ``<category>_<seed:05d>``, else None."""
    from models.shapes import CATEGORIES

    prefix, _, number = folder_name.rpartition("_")
    if category in CATEGORIES and prefix == category and len(number) == 5 and number.isdigit():
        return int(number)
    return None


def write_index(root: Path, meta: dict, families: dict[str, str | None] | None = None) -> dict:
    """(Re)write splits.json, families.json and dataset.json from the finished shape folders.

    Re-runnable on any data set folder (``python -m models.data index DIR``).  families.json maps
    every shape id to its family variant (procedural shapes) or null (imported shapes); known
    entries come from ``families``, then from the existing families.json, and a folder named
    ``<category>_<seed:05d>`` of a procedural category that is in neither is rebuilt with
    :func:`procedural_variant`.  Shapes of a held-out family go to "heldout", the others by the
    seed rule on the folder's number (:func:`split_of_shape`).
    """
    root = Path(root)
    known: dict[str, str | None] = {}
    if (root / "families.json").exists():
        known.update(json.loads((root / "families.json").read_text()))
    known.update(families or {})
    splits: dict[str, list[str]] = {name: [] for name in SPLITS}
    found: dict[str, str | None] = {}
    for views_file in sorted(root.glob("*/*/views.json")):
        shape_dir = views_file.parent
        if shape_dir.name.startswith("."):  # a temp folder of a killed run
            continue
        category = shape_dir.parent.name
        shape_id = f"{category}/{shape_dir.name}"
        number = int(shape_dir.name.rsplit("_", 1)[1])
        if shape_id in known:
            variant = known[shape_id]
        else:
            seed = _procedural_seed(category, shape_dir.name)
            variant = None if seed is None else procedural_variant(category, seed)
        found[shape_id] = variant
        splits[split_of_shape(category, number, variant)].append(shape_id)
    _write_json_atomic(root / "splits.json", splits)
    _write_json_atomic(root / "families.json", found)
    meta = {
        **meta,
        "version": DATASET_VERSION,
        "conventions_version": cv.CONVENTIONS_VERSION,
        "split_rule": {
            "seed_fractions": SPLIT_FRACTIONS,
            "seed_modulus": SPLIT_MODULUS,
            "heldout_families": {c: list(rule) for c, rule in HELDOUT_FAMILIES.items()},
            "imported": f"seed rule on crc32(stem) % {SHAPE_NUMBER_MOD}, the folder name's number",
        },
        "counts": {k: len(v) for k, v in splits.items()},
    }
    _write_json_atomic(root / "dataset.json", meta)
    return meta


def reindex(root: Path) -> dict:
    """Rewrite the index of an existing data set folder, keeping dataset.json's other fields."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    meta = {}
    if (root / "dataset.json").exists():
        meta = json.loads((root / "dataset.json").read_text())
    meta.pop("counts", None)
    return write_index(root, meta)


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
    families = {}
    with Progress(transient=False) as progress, ProcessPoolExecutor(jobs) as pool:
        task = progress.add_task("shapes", total=len(work))
        for shape_id, variant, _seconds in pool.map(_generate_one, work, chunksize=1):
            if variant is not None:
                families[shape_id] = variant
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
    return write_index(out, meta, families)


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
    x = sub.add_parser("index", help="rewrite splits.json / families.json / dataset.json of a data set folder")
    x.add_argument("root", type=Path)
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
    elif args.command == "index":
        try:
            meta = reindex(args.root)
        except FileNotFoundError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(json.dumps(meta["counts"]))
    elif args.command == "preview":
        preview(args.root, args.output, args.per_category)
        print(args.output)
    else:
        return importers.run_command(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
