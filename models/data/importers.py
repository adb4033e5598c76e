"""Import of external meshes and of ShapeNet (+ 3D-R2N2 renderings) into the data set layout.

Both importers write the per-shape layout of :mod:`models.data.layout` (``mesh.ply``, ``samples.npz``,
``eval.npz``, ``views.json``, ``views/``) atomically (hidden temp folder, then rename), so a
killed run leaves nothing half-written and a rerun skips every shape whose ``views.json``
exists.  Frames and units: :mod:`disn_cli.conventions`.

Commands (registered on ``python -m models.data`` by :func:`add_commands`)::

    import-meshes MESH_DIR --out DIR [--category NAME] [--views 24] [--size 137]
                  [--regime easy|hard] [--up y|z] [--seed 0] [--jobs 1] [--no-aux]
    import-shapenet SHAPENET_DIR --out DIR [--renderings R2N2_DIR] [--categories ...]
                  [--views 24] [--size 137] [--regime easy|hard] [--seed 0] [--jobs 1] [--no-aux]

Meshes (``import-meshes``)
    Every OBJ/PLY/GLB/GLTF/OFF/STL file under MESH_DIR (recursive; hidden folders ignored).  A
    file is loaded as a scene and all its triangle geometry is merged with the node transforms
    applied (the same as trimesh's ``force='mesh'``, but colours are converted per part first so
    none are lost in the merge).  ``--up z`` rotates Z-up models to the Y-up object frame
    ((x, y, z) -> (x, z, -y)).  Colours become per-face colours: face colours as they are, vertex
    colours averaged per face, textures sampled at each face's mean UV (times the material's
    base colour factor), untextured materials their main colour, anything else neutral grey.
    Zero-area faces are dropped, vertices are merged, the mesh is normalised with
    :func:`disn_cli.conventions.normalization`.  The SDF method is ``watertight`` (exact
    pseudonormal sign) only for a watertight, consistently wound, single-body mesh (flipped
    outwards when its volume is negative); anything else, including several closed parts that
    may intersect (where the pseudonormal sign is wrong), uses ``soup`` (winding number).

Shape ids and splits
    ``<category>/<stem>_<NNNNN>``: category = ``--category`` or the file's parent folder name;
    stem = the file stem with every character outside ``[A-Za-z0-9_-]`` replaced by ``_``
    (when two files of one category give the same stem, they use their file name with the
    extension instead, then their path relative to MESH_DIR); NNNNN = ``crc32(stem) % 100000``.
    :func:`models.data.layout.write_index` applies the seed rule to the number: ``test`` when
    ``NNNNN % 10 == 9``, ``val`` when 8, else ``train``, i.e. a deterministic 80/10/10 split by
    the crc32 of the stem (the same model gets the same split in every run and data set);
    imported shapes have no family and are never put in ``heldout``.
    ShapeNet shapes use the model id as stem: ``chair/<model_id>_<NNNNN>``.

ShapeNet (``import-shapenet``)
    Core v1 (``<synset>/<model_id>/model.obj``) or v2
    (``<synset>/<model_id>/models/model_normalized.obj``); synsets map to category names through
    ``models.shapes.SYNSET_IDS``;
    unknown synsets keep their id as category.  ``--categories`` takes names or synset ids.
    SDF method: always ``soup``.  With ``--renderings`` and a
    ``<R2N2_DIR>/<synset>/<model_id>/rendering/`` folder (``00.png`` .. +
    ``rendering_metadata.txt``), the first ``--views`` rendered views are copied (as RGBA PNG)
    and each metadata row becomes a camera for the normalised mesh; see
    :func:`normalised_camera` for the frames.  Depth / normal / albedo images of those views are
    rendered from the mesh through the same camera (unless ``--no-aux``), and each record keeps
    ``mask_iou``, the IoU of the 3D-R2N2 silhouette with ours: a low value means the model and
    the renderings do not belong together.  The 3D-R2N2 cameras are for v1 coordinates, so v2
    models (centred and scaled differently) and models without renderings get views rendered by
    the project renderer instead (a warning says so).

Bad input (unreadable, no faces, zero area, non-finite or out-of-range data) is skipped with a
one-line message naming the file on stderr; an error while writing a shape is a failure (also
one line).  The summary line counts imported, already present, skipped and failed shapes.  Exit
status: 0, or 1 when any shape failed or the output holds no shape at all.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv
from models.data.layout import (
    SHAPE_NUMBER_MOD,  # noqa: F401 - part of this module's interface: the folder-number rule
    atomic_shape_dir,
    shape_number,
    shape_rng,
    split_of_stem,  # noqa: F401 - part of this module's interface: the split of a stem
    write_index,
    write_mesh_and_samples,
    write_shape,
)
from models.data.views import write_aux_images

MESH_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".off", ".stl")
#: Albedo of faces without any colour information (the renderer's own default).
NEUTRAL_GREY = (200, 200, 200, 255)
#: Z-up -> Y-up: (x, y, z) -> (x, z, -y), a proper rotation.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: Warn when a copied 3D-R2N2 view's silhouette and ours overlap less than this (IoU).
MASK_IOU_WARN = 0.7


class BadMesh(ValueError):
    """Input that cannot become a shape; the file is skipped (not a failure)."""


# ---------------------------------------------------------------------------------------------
# names, ids, splits


def sanitize(name: str) -> str:
    """A file or folder name reduced to ``[A-Za-z0-9_-]`` (others -> ``_``), never empty."""
    clean = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")
    return re.sub(r"_+", "_", clean) or "mesh"


def shape_folder_name(stem: str) -> str:
    """``<stem>_<NNNNN>``, parsed back by :func:`models.data.layout.write_index`."""
    return f"{stem}_{shape_number(stem):05d}"


def synset_names() -> dict[str, str]:
    """{synset id: category name}, from models.shapes.SYNSET_IDS (the one table)."""
    from models.shapes import SYNSET_IDS

    return {synset: name for name, synset in SYNSET_IDS.items()}


# ---------------------------------------------------------------------------------------------
# loading and preparing meshes


def _grey(count: int) -> np.ndarray:
    return np.tile(np.asarray(NEUTRAL_GREY, np.uint8), (count, 1))


def _is_placeholder(material) -> bool:
    """True for the material trimesh invents for UVs without one (an OBJ without MTL)."""
    image = getattr(material, "image", None)
    if image is None or image.size != (2, 2):
        return False
    empty = trimesh.visual.material.empty_material()
    return bool(np.array_equal(np.asarray(image.convert("RGBA")), np.asarray(empty.image.convert("RGBA"))))


def _texture_face_colors(geom: trimesh.Trimesh) -> np.ndarray | None:
    visual = geom.visual
    material = getattr(visual, "material", None)
    if material is None or _is_placeholder(material):
        return None
    image = getattr(material, "baseColorTexture", None)
    if image is None:
        image = getattr(material, "image", None)
    factor = getattr(material, "baseColorFactor", None)
    uv = getattr(visual, "uv", None)
    count = len(geom.faces)
    if image is not None and uv is not None and len(uv) == len(geom.vertices):
        face_uv = np.asarray(uv, np.float64)[geom.faces].mean(axis=1)
        colors = trimesh.visual.color.uv_to_color(face_uv, image).astype(np.float64)
        if factor is not None:
            colors *= np.asarray(trimesh.visual.color.to_rgba(factor), np.float64) / 255.0
        return np.clip(np.round(colors), 0, 255).astype(np.uint8)
    if hasattr(material, "baseColorFactor"):  # PBR without a texture
        if factor is None:
            return None
        main = trimesh.visual.color.to_rgba(factor)
    else:
        main = getattr(material, "main_color", None)
        if main is None:
            return None
    return np.tile(np.asarray(main, np.uint8).reshape(-1)[:4], (count, 1))


def face_colors(geom: trimesh.Trimesh) -> np.ndarray:
    """(F, 4) uint8 albedo per face of one geometry (see the module docstring for the rules)."""
    count = len(geom.faces)
    kind = getattr(geom.visual, "kind", None)
    colors = None
    try:
        if kind in ("face", "vertex"):
            colors = np.asarray(geom.visual.face_colors)
        elif kind == "texture":
            colors = _texture_face_colors(geom)
    except Exception:  # noqa: BLE001 - odd visuals: fall back to grey rather than lose the shape
        colors = None
    if colors is None or colors.shape != (count, 4):
        return _grey(count)
    colors = colors.astype(np.uint8).copy()
    colors[:, 3] = 255
    return colors


def load_mesh(path: Path, up: str = "y") -> trimesh.Trimesh:
    """One Y-up triangle mesh with per-face colours from a mesh file, in its own units.

    All triangle geometry of the file's scene is merged with node transforms applied; zero-area
    faces are dropped.  Raises :class:`BadMesh` for unreadable, empty or degenerate input.
    """
    path = Path(path)
    try:
        # resolved, so that materials / buffers next to the real file are found through links
        scene = trimesh.load(str(path.resolve()), force="scene", process=False)
    except Exception as e:  # noqa: BLE001 - any loader error means "unreadable"
        raise BadMesh(f"unreadable ({type(e).__name__}: {e})") from e
    vertices, faces, colors = [], [], []
    offset = 0
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        geom = scene.geometry.get(name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        f = np.asarray(geom.faces, np.int64)
        v = np.asarray(geom.vertices, np.float64)
        if f.min() < 0 or f.max() >= len(v):
            raise BadMesh("face indices out of range")
        transform = np.asarray(transform, np.float64)
        v = v @ transform[:3, :3].T + transform[:3, 3]
        if np.linalg.det(transform[:3, :3]) < 0:  # mirrored: keep faces wound outwards
            f = f[:, ::-1]
        vertices.append(v)
        faces.append(f + offset)
        colors.append(face_colors(geom))
        offset += len(v)
    if not faces:
        raise BadMesh("no triangles (unreadable or empty file)")
    v = np.concatenate(vertices)
    f = np.concatenate(faces)
    c = np.concatenate(colors)
    if not np.isfinite(v[np.unique(f)]).all():
        raise BadMesh("non-finite vertex coordinates")
    if up == "z":
        v = v @ Z_UP_TO_Y_UP.T
    elif up != "y":
        raise ValueError(f"up must be 'y' or 'z', not {up!r}")
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    extent = float(np.ptp(v[np.unique(f)], axis=0).max())
    keep = np.isfinite(area) & (area > 1e-14 * max(extent, 1e-300) ** 2)
    if not keep.any() or not np.isfinite(area[keep].sum()):
        raise BadMesh("degenerate (zero surface area)")
    return trimesh.Trimesh(v, f[keep], face_colors=c[keep], process=False)


def normalise(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, np.ndarray, float, str]:
    """(normalised mesh, centre (3,), scale, SDF method) with p_norm = (p - centre) * scale.

    The method is ``watertight`` for a closed, consistently wound, single-body mesh (inverted if
    it is wound inwards), else ``soup``.
    """
    try:
        centre, scale = cv.normalization(mesh.vertices, mesh.faces)
    except ValueError as e:
        raise BadMesh(f"degenerate ({e})") from e
    if not (np.isfinite(centre).all() and np.isfinite(scale) and scale > 0):
        raise BadMesh("degenerate (non-finite normalisation)")
    colors = np.asarray(mesh.visual.face_colors)
    out = trimesh.Trimesh((np.asarray(mesh.vertices) - centre) * scale, mesh.faces, face_colors=colors, process=False)
    out.merge_vertices()
    out.remove_unreferenced_vertices()
    method = "soup"
    if out.is_watertight and out.is_winding_consistent and out.body_count == 1:
        if out.volume < 0:
            out.invert()
        method = "watertight"
    return out, np.asarray(centre, np.float64), float(scale), method


# ---------------------------------------------------------------------------------------------
# cameras of 3D-R2N2 renderings


def normalised_camera(RT_raw: np.ndarray, centre: np.ndarray, scale: float) -> np.ndarray:
    """(3, 4) RT for normalised points of a camera (3, 4) given for raw points.

    The stored mesh is p_norm = (p_raw - centre) * scale, i.e. p_raw = p_norm / scale + centre, so
    R_raw p_raw + t_raw = (R_raw / scale) p_norm + (R_raw centre + t_raw):
    RT_norm = [R_raw / scale | R_raw @ centre + t_raw].  This equals
    ``camera.from_r2n2(..., shift=centre, object_scale=1 / scale)`` for a 3D-R2N2 row.
    """
    R, t = RT_raw[:, :3], RT_raw[:, 3]
    return np.concatenate([R / scale, (R @ np.asarray(centre) + t)[:, None]], axis=1)


def r2n2_views(render_dir: Path, limit: int) -> list[tuple[int, tuple, Path]]:
    """[(index, metadata row, png)] of the first ``limit`` views present in a rendering folder."""
    rows = camera.read_r2n2_metadata(render_dir / "rendering_metadata.txt")
    found = []
    for i, row in enumerate(rows):
        png = render_dir / f"{i:02d}.png"
        if png.is_file():
            found.append((i, row, png))
        if len(found) == limit:
            break
    return found


def write_r2n2_shape(
    mesh: trimesh.Trimesh, shape_dir: Path, rng, views: list, centre, scale, aux: bool = True
) -> list[dict]:
    """Like :func:`models.data.layout.write_shape` (atomic, soup SDF), with 3D-R2N2 views copied in.

    ``views``: :func:`r2n2_views` output; ``centre``, ``scale``: the normalisation of ``mesh``
    from the raw ShapeNet v1 coordinates the renderings were made of.  Returns the records.
    """
    from models.render import Lighting, Renderer

    with atomic_shape_dir(shape_dir) as tmp:
        write_mesh_and_samples(mesh, tmp, rng, sdf_method="soup", scheme="bands")
        renderer = Renderer(mesh)
        records = []
        for j, (index, (az, el, inplane, ratio), png) in enumerate(views):
            name = f"{j:02d}"
            image = Image.open(png)
            image.load()
            if image.width != image.height:
                raise BadMesh(f"{png}: rendering is not square ({image.width}x{image.height})")
            size = image.width
            if image.mode == "RGBA" and image.format == "PNG":
                shutil.copyfile(png, tmp / "views" / f"{name}.png")
            else:
                image.convert("RGBA").save(tmp / "views" / f"{name}.png")
            alpha_r2n2 = np.asarray(image.convert("RGBA"))[..., 3]
            K, RT_raw = camera.from_r2n2(az, el, inplane, ratio, image_size=size, object_scale=1.0)
            RT = normalised_camera(RT_raw, centre, scale)
            files = {"rgba": f"views/{name}.png"}
            rendered = renderer.render(K, RT, size, Lighting.default())
            ours, theirs = rendered["rgba"][..., 3] > 127, alpha_r2n2 > 127
            union = np.count_nonzero(ours | theirs)
            iou = float(np.count_nonzero(ours & theirs) / union) if union else 0.0
            if aux:
                files.update(write_aux_images(rendered, tmp / "views", name))
            records.append(
                {
                    "azimuth_deg": float(az),
                    "elevation_deg": float(el),
                    "inplane_deg": float(inplane),
                    "distance_ratio": float(ratio),
                    "shift": [float(x) for x in centre],
                    "files": files,
                    "image_size": size,
                    "object_scale": 1.0 / scale,
                    "K": K.tolist(),
                    "RT": RT.tolist(),
                    "source": "r2n2",
                    "r2n2_index": index,
                    "mask_iou": round(iou, 4),
                }
            )
        (tmp / "views.json").write_text(json.dumps({"views": records}, indent=1))
    return records


# ---------------------------------------------------------------------------------------------
# jobs (run in this process or in a pool; they print nothing, the caller reports)


def _result(job, status, message="", seconds=0.0, **extra) -> dict:
    return {
        "status": status,
        "file": job["file"],
        "shape_id": job["shape_id"],
        "message": message,
        "seconds": seconds,
        **extra,
    }


def _run_job(job: dict) -> dict:
    shape_dir = Path(job["out"]) / job["shape_id"]
    if (shape_dir / "views.json").exists():
        return _result(job, "present")
    t0 = time.perf_counter()
    rng = shape_rng(job["kind"], job["shape_id"], job["regime"], job["seed"])
    try:
        mesh, centre, scale, method = normalise(load_mesh(Path(job["file"]), job.get("up", "y")))
    except BadMesh as e:
        return _result(job, "skipped", str(e))
    except Exception as e:  # noqa: BLE001 - reported, the run goes on
        return _result(job, "skipped", f"unreadable ({type(e).__name__}: {e})")
    if job["kind"] == "shapenet":
        method = "soup"
    extra = {"method": method, "faces": len(mesh.faces)}
    try:
        views = r2n2_views(Path(job["renderings"]), job["views"]) if job.get("renderings") else []
        if views:
            records = write_r2n2_shape(mesh, shape_dir, rng, views, centre, scale, job["aux"])
            extra["views_source"] = "r2n2"
            extra["min_mask_iou"] = min(r["mask_iou"] for r in records)
        else:
            write_shape(
                mesh, shape_dir, rng, job["views"], job["size"], job["regime"], sdf_method=method, aux=job["aux"]
            )
            extra["views_source"] = "rendered"
    except BadMesh as e:
        return _result(job, "skipped", str(e))
    except Exception as e:  # noqa: BLE001 - reported, the run goes on
        return _result(job, "failed", f"{type(e).__name__}: {e}")
    return _result(job, "imported", seconds=time.perf_counter() - t0, **extra)


def _run_jobs(jobs: list[dict], workers: int, out: Path, meta: dict, skipped: int = 0) -> dict:
    """Run jobs, print one line per shape, write the index; returns the summary.

    ``skipped``: inputs already skipped (and reported) before any job was made.
    """
    counts = {"imported": 0, "present": 0, "skipped": skipped, "failed": 0}
    results = []
    t0 = time.perf_counter()

    def report(r):
        counts[r["status"]] += 1
        results.append(r)
        if r["status"] == "imported":
            if r.get("min_mask_iou") is not None and r["min_mask_iou"] < MASK_IOU_WARN:
                print(
                    f"warning: {r['file']}: 3D-R2N2 silhouettes match the mesh poorly "
                    f"(IoU {r['min_mask_iou']:.2f}); wrong model or frame?",
                    file=sys.stderr,
                )
            print(
                f"imported {r['shape_id']} ({r['method']} SDF, {r['faces']} faces, "
                f"{r['views_source']} views) in {r['seconds']:.1f} s",
                flush=True,
            )
        elif r["status"] in ("skipped", "failed"):
            print(f"{r['status']} {r['file']}: {r['message']}", file=sys.stderr, flush=True)

    out.mkdir(parents=True, exist_ok=True)
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(workers) as pool:
            for r in pool.map(_run_job, jobs, chunksize=1):
                report(r)
    else:
        for job in jobs:
            report(_run_job(job))
    seconds = time.perf_counter() - t0
    previous = {}
    if (out / "dataset.json").exists():
        try:
            previous = json.loads((out / "dataset.json").read_text())
        except (OSError, ValueError):
            previous = {}
    previous.pop("counts", None)
    imported = {r["shape_id"]: None for r in results if r["status"] in ("imported", "present")}
    index = write_index(
        out,
        {**previous, **meta, "import_seconds_last_run": round(seconds, 1), "import_counts_last_run": counts},
        families=imported,
    )
    print(
        f"imported {counts['imported']}, already present {counts['present']}, "
        f"skipped {counts['skipped']}, failed {counts['failed']} in {seconds:.1f} s; "
        f"data set: {json.dumps(index['counts'])}",
        flush=True,
    )
    return {"counts": counts, "results": results, "index": index, "seconds": seconds}


def _exit_status(summary: dict) -> int:
    total = sum(summary["index"]["counts"].values())
    return 1 if summary["counts"]["failed"] or total == 0 else 0


# ---------------------------------------------------------------------------------------------
# import-meshes


def find_mesh_files(mesh_dir: Path) -> list[Path]:
    """Mesh files under a folder (recursive, hidden folders/files ignored), or the file itself."""
    mesh_dir = Path(mesh_dir)
    if mesh_dir.is_file():
        return [mesh_dir]
    found = []
    for root, dirs, files in os.walk(mesh_dir):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in sorted(files):
            if not name.startswith(".") and name.lower().endswith(MESH_SUFFIXES):
                found.append(Path(root) / name)
    return found


def assign_shape_ids(files: list[Path], mesh_dir: Path, category: str | None) -> list[str]:
    """``<category>/<stem>_<NNNNN>`` per file, unique (see the module docstring).

    Stems that collide within a category fall back to the file name with its extension
    (``armchair.obj`` -> ``armchair_obj``), then to the path relative to ``mesh_dir``.
    """
    mesh_dir = Path(mesh_dir)

    def relative(f: Path) -> str:
        try:
            return f.relative_to(mesh_dir).as_posix()
        except ValueError:
            return f.name

    namings = [lambda f: Path(f.name).stem, lambda f: f.name, relative]
    cats = [sanitize(category or f.absolute().parent.name) for f in files]
    level = [0] * len(files)
    for _ in range(len(namings) - 1):
        keys = [(c, sanitize(namings[lv](f))) for c, lv, f in zip(cats, level, files, strict=True)]
        counts: dict[tuple, int] = {}
        for k in keys:
            counts[k] = counts.get(k, 0) + 1
        level = [lv + 1 if counts[k] > 1 else lv for lv, k in zip(level, keys, strict=True)]
    ids, used = [], set()
    for f, cat, lv in zip(files, cats, level, strict=True):
        stem = base = sanitize(namings[lv](f))
        n = 2
        while (cat, stem) in used:
            stem, n = f"{base}_{n}", n + 1
        used.add((cat, stem))
        ids.append(f"{cat}/{shape_folder_name(stem)}")
    return ids


def import_meshes(
    mesh_dir: Path,
    out: Path,
    category: str | None = None,
    views: int = 24,
    size_px: int = cv.IMAGE_SIZE_PX,
    regime: str = "easy",
    up: str = "y",
    seed: int = 0,
    jobs: int = 1,
    aux: bool = True,
) -> dict:
    """Import a folder of meshes; returns {"counts", "results", "index", "seconds"}."""
    mesh_dir, out = Path(mesh_dir), Path(out)
    if not mesh_dir.exists():
        raise FileNotFoundError(f"{mesh_dir}: no such file or folder")
    files = find_mesh_files(mesh_dir)
    ids = assign_shape_ids(files, mesh_dir, category)
    work = [
        {
            "kind": "mesh",
            "file": str(f),
            "shape_id": sid,
            "out": str(out),
            "views": views,
            "size": size_px,
            "regime": regime,
            "seed": seed,
            "up": up,
            "aux": aux,
        }
        for f, sid in zip(files, ids, strict=True)
    ]
    if not files:
        print(f"{mesh_dir}: no {'/'.join(s[1:].upper() for s in MESH_SUFFIXES)} files found", file=sys.stderr)
    meta = {
        "source": "meshes",
        "mesh_dir": str(mesh_dir),
        "views": views,
        "image_size": size_px,
        "regime": regime,
        "up": up,
        "seed": seed,
    }
    return _run_jobs(work, jobs, out, meta)


# ---------------------------------------------------------------------------------------------
# import-shapenet


def find_shapenet_models(shapenet_dir: Path, categories: list[str] | None = None) -> list[dict]:
    """[{synset, category, model_id, file (or None), layout ('v1', 'v2' or None)}]."""
    names = synset_names()
    by_name = {v: k for k, v in names.items()}
    wanted = None
    if categories:
        wanted = set()
        for c in categories:
            if re.fullmatch(r"\d{8}", c):
                wanted.add(c)
            elif c in by_name:
                wanted.add(by_name[c])
            else:
                raise ValueError(f"unknown category {c!r}; known: {', '.join(sorted(by_name))}")
    models = []
    for synset_dir in sorted(p for p in Path(shapenet_dir).iterdir() if p.is_dir()):
        synset = synset_dir.name
        if not re.fullmatch(r"\d{8}", synset) or (wanted is not None and synset not in wanted):
            continue
        for model_dir in sorted(p for p in synset_dir.iterdir() if p.is_dir()):
            v1, v2 = model_dir / "model.obj", model_dir / "models" / "model_normalized.obj"
            file, layout = (v1, "v1") if v1.is_file() else (v2, "v2")
            if not file.is_file():
                file, layout = None, None
            models.append(
                {
                    "synset": synset,
                    "category": names.get(synset, synset),
                    "model_id": model_dir.name,
                    "file": file,
                    "layout": layout,
                    "dir": model_dir,
                }
            )
    return models


def import_shapenet(
    shapenet_dir: Path,
    out: Path,
    renderings: Path | None = None,
    categories: list[str] | None = None,
    views: int = 24,
    size_px: int = cv.IMAGE_SIZE_PX,
    regime: str = "easy",
    seed: int = 0,
    jobs: int = 1,
    aux: bool = True,
) -> dict:
    """Import ShapeNet Core (v1/v2), with 3D-R2N2 renderings where given and usable."""
    shapenet_dir, out = Path(shapenet_dir), Path(out)
    if not shapenet_dir.is_dir():
        raise FileNotFoundError(f"{shapenet_dir}: no such folder")
    work, missing, v2_warned = [], 0, False
    layouts = {"v1": 0, "v2": 0}
    for m in find_shapenet_models(shapenet_dir, categories):
        if m["file"] is None:
            print(f"skipped {m['dir']}: no model.obj or models/model_normalized.obj", file=sys.stderr)
            missing += 1
            continue
        layouts[m["layout"]] += 1
        render_dir = None
        if renderings is not None:
            candidate = Path(renderings) / m["synset"] / m["model_id"] / "rendering"
            if m["layout"] == "v2":
                if not v2_warned:
                    print(
                        "warning: 3D-R2N2 cameras are for ShapeNet v1 coordinates; v2 models "
                        "get views rendered by the project renderer",
                        file=sys.stderr,
                    )
                    v2_warned = True
            elif (candidate / "rendering_metadata.txt").is_file():
                render_dir = candidate
            else:
                print(f"note: {candidate}: no renderings, views are rendered", file=sys.stderr)
        stem = sanitize(m["model_id"])
        work.append(
            {
                "kind": "shapenet",
                "file": str(m["file"]),
                "shape_id": f"{sanitize(m['category'])}/{shape_folder_name(stem)}",
                "out": str(out),
                "views": views,
                "size": size_px,
                "regime": regime,
                "seed": seed,
                "up": "y",
                "aux": aux,
                "renderings": str(render_dir) if render_dir else None,
            }
        )
    meta = {
        "source": "shapenet",
        "shapenet_dir": str(shapenet_dir),
        "renderings": str(renderings) if renderings else None,
        "views": views,
        "image_size": size_px,
        "regime": regime,
        "seed": seed,
        "layouts": layouts,
    }
    return _run_jobs(work, jobs, out, meta, skipped=missing)


# ---------------------------------------------------------------------------------------------
# command line


def _common(p) -> None:
    p.add_argument("--out", type=Path, required=True, help="data set folder (created/resumed)")
    p.add_argument("--views", type=int, default=24, help="views per shape")
    p.add_argument("--size", type=int, default=cv.IMAGE_SIZE_PX, help="side in px of rendered views")
    p.add_argument("--regime", choices=sorted(cv.VIEW_REGIMES), default="easy")
    p.add_argument("--seed", type=int, default=0, help="seed of views / SDF samples")
    p.add_argument("--jobs", type=int, default=1, help="shapes in parallel")
    p.add_argument("--no-aux", action="store_true", help="skip depth/normal/albedo images")


def add_commands(subparsers) -> None:
    """Register ``import-meshes`` and ``import-shapenet`` on an argparse subparsers object."""
    m = subparsers.add_parser("import-meshes", help="import a folder of OBJ/PLY/GLB/GLTF/OFF/STL")
    m.add_argument("mesh_dir", type=Path, metavar="MESH_DIR")
    m.add_argument("--category", default=None, help="category of every mesh (default: the mesh's parent folder name)")
    m.add_argument("--up", choices=["y", "z"], default="y", help="up axis of the input meshes")
    _common(m)
    s = subparsers.add_parser("import-shapenet", help="import ShapeNet Core v1/v2 (+ 3D-R2N2 renderings)")
    s.add_argument("shapenet_dir", type=Path, metavar="SHAPENET_DIR")
    s.add_argument(
        "--renderings",
        type=Path,
        default=None,
        metavar="R2N2_DIR",
        help="3D-R2N2 ShapeNetRendering folder (<synset>/<model_id>/rendering/)",
    )
    s.add_argument("--categories", nargs="*", default=None, help="names or synset ids")
    _common(s)


def run_command(args) -> int:
    """Run a command registered by :func:`add_commands`; returns the exit status."""
    try:
        if args.command == "import-meshes":
            summary = import_meshes(
                args.mesh_dir,
                args.out,
                args.category,
                args.views,
                args.size,
                args.regime,
                args.up,
                args.seed,
                args.jobs,
                not args.no_aux,
            )
        elif args.command == "import-shapenet":
            summary = import_shapenet(
                args.shapenet_dir,
                args.out,
                args.renderings,
                args.categories,
                args.views,
                args.size,
                args.regime,
                args.seed,
                args.jobs,
                not args.no_aux,
            )
        else:
            raise ValueError(f"unknown command {args.command!r}")
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return _exit_status(summary)
