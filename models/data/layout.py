"""The data-set layout on disk: shape folders (written atomically), the split rule and the index.

On-disk layout (docs/DATA.md describes it in full)::

    DATA/
      dataset.json                 how it was made: source, seed, regime, size, views, counts, split rule
      splits.json                  {"train": [shape ids], "val": [...], "test": [...], "heldout": [...]}
      families.json                {shape id: family variant (procedural) or null (imported)}
      symmetries.json              {shape id: angles (deg) of the turns about +Y that map it onto itself}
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

This module is the one owner of the split rule: the seed rule (``SPLIT_FRACTIONS``), the crc32
stem rule of imported shapes, and the held-out families (``HELDOUT_FAMILIES``).
"""

from __future__ import annotations

import json
import os
import shutil
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import trimesh

from disn_cli import conventions as cv
from models.symmetry import SYMMETRIES_FILE, shape_symmetries

DATASET_VERSION = 1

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
    "freeform": ("equals", "arch"),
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
    from models.data.views import render_views

    with atomic_shape_dir(shape_dir) as tmp:
        write_mesh_and_samples(mesh, tmp, rng, sdf_method, scheme)
        records = render_views(mesh, tmp, rng, views, size_px, regime, aux=aux)
        (tmp / "views.json").write_text(json.dumps({"views": records}, indent=1))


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
    """(Re)write splits.json, families.json, symmetries.json and dataset.json from the finished
    shape folders.

    Re-runnable on any data set folder (``python -m models.data index DIR``).  families.json maps
    every shape id to its family variant (procedural shapes) or null (imported shapes); known
    entries come from ``families``, then from the existing families.json, and a folder named
    ``<category>_<seed:05d>`` of a procedural category that is in neither is rebuilt with
    :func:`procedural_variant`.  Shapes of a held-out family go to "heldout", the others by the
    seed rule on the folder's number (:func:`split_of_shape`).  symmetries.json keeps its known
    entries and finds those of new shapes (:func:`models.symmetry.shape_symmetries`).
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
    known_symmetries = {}
    if (root / SYMMETRIES_FILE).exists():
        known_symmetries = json.loads((root / SYMMETRIES_FILE).read_text())
    _write_json_atomic(root / SYMMETRIES_FILE, shape_symmetries(root, sorted(found), known_symmetries))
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
