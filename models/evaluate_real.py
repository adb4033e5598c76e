"""Evaluation on the third-party data of ../shared/data (evaluation only: never trained or tuned on).

* :func:`import_real_meshes`: the 14 meshes of ``meshes/`` rendered by the project renderer
  through ``python -m models.data import-meshes`` (category ``real``; the Z-up ones with ``--up z``),
  into a data set folder that :mod:`models.evaluate` reads (``--split all --by-shape``).
* :func:`evaluate_car_views`: the 24 original 3D-R2N2 views of one ShapeNet car
  (``camera_convention/``): camera d_2D per view against the metadata camera, and Chamfer /
  F-score of each reconstruction against the ground-truth surface points ``model.xyz``, both
  normalised by their own bounding box (models/scoring.py, best of four yaw turns).

The car's camera (../shared/data/README.md): centre ``1.75 ratio (cos el cos az, sin el,
cos el sin az)`` looking at the origin, up +Y, focal 35/32 x 137 px, i.e.
:func:`disn_cli.camera.from_r2n2`; raw ShapeNet v1 coordinates are this project's object frame
times ``VIEW_SCALE`` (0.5), so object-frame points are ``model.xyz / VIEW_SCALE``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv
from disn_cli.cli_options import MIN_PART_RATIO
from disn_cli.errors import MeshError
from disn_cli.pipeline import Options, prepare, reconstruct_prepared
from disn_cli.runtime import Model
from models import scoring
from models.evaluate import d2d_original

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
#: The 14 meshes (relative to meshes/): one file per model (glTF where both glTF and OBJ exist).
REAL_MESHES_Y_UP = (
    "kaolin_armchair/armchair.gltf",
    "khronos_3dc_wickerchair/WickerChair.gltf",
    "odedstein/boat/boat.obj",
    "odedstein/cube/cube.obj",
    "odedstein/spot/spot_low_resolution.obj",
    "polyhaven_cc0/painted_wooden_cabinet_02_1k.gltf",
    "polyhaven_cc0/painted_wooden_cabinet_1k.gltf",
    "polyhaven_cc0/painted_wooden_stool_1k.gltf",
    "polyhaven_cc0/sofa_03_1k.gltf",
    "polyhaven_cc0/wooden_bookshelf_worn_1k.gltf",
    "polyhaven_cc0/wooden_table_02_1k.gltf",
)
REAL_MESHES_Z_UP = ("odedstein/plane/plane.obj", "odedstein/plane/plane_holes.obj", "pyvista/airplane.ply")
CAR_DIR = "camera_convention/pixel2mesh_car_02958343_1a0bc9ab"


def import_real_meshes(meshes_dir: Path, out: Path, views: int = 3, size_px: int = 137, seed: int = 0) -> Path:
    """Render the 14 real meshes into the data set folder ``out`` (resumes: present shapes are
    kept).  The same as linking the files into ``<tmp>/y/real/`` and ``<tmp>/z/real/`` and running
    ``python -m models.data import-meshes <tmp>/y --out OUT --views 3 --size 137 --no-aux`` and
    the same for ``<tmp>/z`` with ``--up z``."""
    from models.data.importers import import_meshes

    meshes_dir, out = Path(meshes_dir).resolve(), Path(out)
    with tempfile.TemporaryDirectory() as tmp:
        for up, files in (("y", REAL_MESHES_Y_UP), ("z", REAL_MESHES_Z_UP)):
            folder = Path(tmp) / up / "real"
            folder.mkdir(parents=True)
            for rel in files:
                src = meshes_dir / rel
                if not src.exists():
                    raise FileNotFoundError(f"{src}: missing")
                (folder / src.name).symlink_to(src)
                # glTF buffers are found next to the file: link them too
                if src.suffix == ".gltf":
                    for extra in src.parent.glob("*.bin"):
                        if not (folder / extra.name).exists():
                            (folder / extra.name).symlink_to(extra)
            import_meshes(folder.parent, out, None, views, size_px, "easy", up, seed, 1, False)
    check_view_count(out, views)
    return out


def check_view_count(out: Path, views: int) -> None:
    """Raise ValueError unless every real mesh in ``out`` has ``views`` views: a folder imported
    earlier with another count keeps its shapes (the import resumes), and scoring it would be
    another draw than the one asked for."""
    counts = {len(json.loads(f.read_text())["views"]) for f in Path(out).glob("real/*/views.json")}
    if counts != {views}:
        raise ValueError(
            f"{out}: holds real meshes rendered with {sorted(counts)} views, not {views}: "
            "give another --real-data folder"
        )


def read_metadata(path: Path) -> list[list[float]]:
    """The rows of a 3D-R2N2 rendering_metadata.txt (azimuth, elevation, in-plane, ratio, ...)."""
    return [[float(x) for x in line.split()] for line in path.read_text().splitlines() if line.strip()]


def mask_inside_fraction(points_obj: np.ndarray, K: np.ndarray, RT: np.ndarray, alpha: np.ndarray) -> float:
    """Fraction of object-frame points that project into the alpha mask (alpha > 0) of a view."""
    uv = camera.project(points_obj, K, RT)
    h, w = alpha.shape
    u, v = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    inside = np.zeros(len(uv), bool)
    inside[ok] = alpha[v[ok], u[ok]] > 0
    return float(inside.mean())


def evaluate_car_views(
    model: Model,
    car_dir: Path,
    resolution: int = 128,
    level: float = 0.0,
    limit: int = 0,
    min_part_ratio: float = MIN_PART_RATIO,
) -> dict:
    """{"rows": per view {view, azimuth, d2d_px, mask_fraction_gt, est: scores, gt: scores},
    "summary": means} for the 24 views of the 3D-R2N2 car (CLI defaults: re-crop with the
    estimated camera; the metadata row as ``--camera`` file with the ground-truth one)."""
    car_dir = Path(car_dir)
    rows_meta = read_metadata(car_dir / "rendering" / "rendering_metadata.txt")
    rows_meta = rows_meta[:limit] if limit else rows_meta
    raw = np.loadtxt(car_dir / "model.xyz")[:, :3]
    points_obj = raw / cv.VIEW_SCALE
    cam_points = points_obj[np.random.default_rng(0).choice(len(points_obj), 2048, replace=False)]
    options = Options(resolution=resolution, color=False, level=level, min_component_ratio=min_part_ratio)
    out_rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, meta_row in enumerate(rows_meta):
            path = car_dir / "rendering" / f"{i:02d}.png"
            size = Image.open(path).size[0]
            K_gt, RT_gt = camera.from_r2n2(*meta_row[:4], image_size=size, object_scale=cv.VIEW_SCALE)
            alpha = np.asarray(Image.open(path).convert("RGBA"), np.float32)[..., 3] / 255.0
            row = {
                "view": path.name,
                "azimuth_deg": meta_row[0],
                "mask_fraction_gt": mask_inside_fraction(points_obj, K_gt, RT_gt, alpha),
            }
            prepared = prepare(path, path.stem, options, model.image_size_px)
            RT_est = model.estimate_camera(prepared.model_rgb)
            row["d2d_px"] = d2d_original(cam_points, model.K, RT_est, prepared.framing, K_gt, RT_gt)
            cam_file = Path(tmp) / f"{i:02d}.txt"
            cam_file.write_text(" ".join(str(x) for x in meta_row) + "\n")
            for label in ("est", "gt"):
                try:
                    if label == "est":
                        result = reconstruct_prepared(model, prepared, options, RT=RT_est)
                    else:
                        gt_options = Options(**{**vars(options), "camera_path": cam_file})
                        result = reconstruct_prepared(
                            model,
                            prepare(
                                path,
                                path.stem,
                                gt_options,
                                model.image_size_px,
                                reframe_known_camera=model.reframes_known_cameras,
                            ),
                            gt_options,
                        )
                except MeshError:
                    row[label] = None
                    continue
                row[label] = scoring.score_points(result.mesh.vertices, result.mesh.faces, points_obj)
            out_rows.append(row)
            print(
                f"[car] {i + 1}/{len(rows_meta)} views, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True
            )
    summary = {
        "n": len(out_rows),
        "d2d_px_mean": float(np.mean([r["d2d_px"] for r in out_rows])),
        "d2d_px_median": float(np.median([r["d2d_px"] for r in out_rows])),
        "mask_fraction_gt_min": float(min(r["mask_fraction_gt"] for r in out_rows)),
    }
    for label in ("est", "gt"):
        ok = [r[label] for r in out_rows if r.get(label)]
        n = len(out_rows)
        summary[label] = {
            "failed": n - len(ok),
            "chamfer_x100": float(np.mean([s["chamfer_x100"] for s in ok])) if ok else float("nan"),
            "f1": float(np.sum([s["f1_pct"] for s in ok]) / n),
            "f2": float(np.sum([s["f2_pct"] for s in ok]) / n),
            "extent_median": np.median([s["extent_ratio"] for s in ok], axis=0).tolist() if ok else None,
        }
    return {
        "rows": out_rows,
        "summary": summary,
        "options": {"resolution": resolution, "level": level, "min_part_ratio": min_part_ratio},
    }


def car_markdown(car: dict, title: str) -> str:
    s = car["summary"]
    lines = [
        f"### {title}",
        "",
        f"Camera d_2D against the metadata camera: mean {s['d2d_px_mean']:.2f} px, median "
        f"{s['d2d_px_median']:.2f} px over {s['n']} views (px of the 137 px view); the metadata camera "
        f"puts at least {100 * s['mask_fraction_gt_min']:.1f} % of model.xyz inside every view's mask.",
        "",
        "| camera | views | no surface | Chamfer x100 | F@1% | F@2% | extent ratio x / y / z (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in ("est", "gt"):
        e = s[label]
        ext = " / ".join(f"{x:.3f}" for x in e["extent_median"]) if e["extent_median"] else "-"
        lines.append(
            f"| {label} | {s['n']} | {e['failed']} | {e['chamfer_x100']:.2f} | {e['f1']:.3f} | {e['f2']:.3f} | {ext} |"
        )
    lines += ["", "| view | azimuth deg | d_2D px | F@2% est | F@2% GT |", "|---|---|---|---|---|"]
    for r in car["rows"]:
        fe = f"{r['est']['f2_pct']:.3f}" if r.get("est") else "-"
        fg = f"{r['gt']['f2_pct']:.3f}" if r.get("gt") else "-"
        lines.append(f"| {r['view']} | {r['azimuth_deg']:.1f} | {r['d2d_px']:.2f} | {fe} | {fg} |")
    return "\n".join(lines) + "\n"
