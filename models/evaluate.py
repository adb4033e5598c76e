"""Evaluation with the paper's metrics on a held-out split, through the exported ONNX model
(exactly what the CLI ships), with the estimated and with the ground-truth camera.

    python -m models.evaluate --data DATA --split test --model disn_cli/weights --out docs/eval/default

Per shape and view: CD (x1000, 2048 points), EMD (x100, exact, per point), IoU (%, 110^3 voxels
over a 2.4-wide box), F-score at 0.5/1/2/5/10/20 % of the 2.1-wide reconstruction cube, and
camera d_2D (px) / d_3D (object-scaled view units).  Writes results.json (every row) and
results.md (per-category tables); prints the tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

from disn_cli import camera, metrics
from disn_cli.errors import MeshError
from disn_cli.pipeline import Options, Prepared, reconstruct_prepared
from disn_cli.runtime import Model
from models.dataset import load_view_image

CAMERA_POINTS = 2048


def camera_errors(RT_pred: np.ndarray, RT_gt: np.ndarray, K: np.ndarray, points: np.ndarray) -> tuple[float, float]:
    """(d_3D, d_2D px) of a predicted camera on (N, 3) object-frame surface points."""
    a, b = camera.to_camera(points, RT_pred), camera.to_camera(points, RT_gt)
    d3 = float(np.linalg.norm(a - b, axis=1).mean())
    d2 = float(np.linalg.norm(camera.project(points, K, RT_pred) - camera.project(points, K, RT_gt), axis=1).mean())
    return d3, d2


def yaw_rotation(quarter_turns: int) -> np.ndarray:
    """(3, 3) rotation by quarter_turns x 90 deg about +Y (the up axis)."""
    a = np.pi / 2 * quarter_turns
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def best_yaw(pred_vertices, pred_faces, gt_vertices, gt_faces) -> np.ndarray:
    """The GT vertices rotated by the quarter yaw turn closest (Chamfer) to the prediction.

    For meshes whose "front" is not the category's canonical +X (real meshes from elsewhere)."""
    pred = metrics.sample_surface(pred_vertices, pred_faces, 2048, 0)
    best, best_cd = gt_vertices, np.inf
    for k in range(4):
        rotated = gt_vertices @ yaw_rotation(k).T
        cd = metrics.chamfer_distance(pred, metrics.sample_surface(rotated, gt_faces, 2048, 0))
        if cd < best_cd:
            best, best_cd = rotated, cd
    return best


def evaluate_view(
    model: Model,
    shape_dir: Path,
    record: dict,
    options: Options,
    gt_mesh,
    gt_surface,
    yaw_align: bool = False,
    cameras: tuple[str, ...] = ("est", "gt"),
) -> dict:
    rgb = load_view_image(shape_dir / record["files"]["rgba"])
    prepared = Prepared(shape_dir.name, rgb, np.ones(rgb.shape[:2], np.float32), None)
    RT_gt = np.asarray(record["RT"])
    row = {
        "shape": f"{shape_dir.parent.name}/{shape_dir.name}",
        "category": shape_dir.parent.name,
        "view": record["files"]["rgba"],
    }
    RT_est = model.estimate_camera(rgb)
    row["d3d"], row["d2d_px"] = camera_errors(RT_est, RT_gt, model.K, gt_surface)
    for label, RT in (("est", RT_est), ("gt", RT_gt)):
        if label not in cameras:
            row[label] = "skipped"
            continue
        t = time.perf_counter()
        try:
            result = reconstruct_prepared(model, prepared, options, RT=RT)
        except MeshError:
            row[label] = None  # no surface: counted as a failure in the tables
            continue
        m = result.mesh
        gt_vertices = np.asarray(gt_mesh.vertices)
        if yaw_align:
            gt_vertices = best_yaw(m.vertices, m.faces, gt_vertices, np.asarray(gt_mesh.faces))
        scores = metrics.evaluate_meshes(m.vertices, m.faces, gt_vertices, gt_mesh.faces)
        scores["seconds"] = time.perf_counter() - t
        scores["evaluations"] = result.evaluations
        row[label] = scores
    return row


def summarise(rows: list[dict]) -> dict:
    """Per-category and overall means: {category: {camera: {metric: mean}, 'd2d_px', 'd3d', 'n'}}."""
    cats = sorted({r["category"] for r in rows})
    out = {}
    for cat in [*cats, "mean"]:
        sel = rows if cat == "mean" else [r for r in rows if r["category"] == cat]
        entry = {
            "n": len(sel),
            "d2d_px": float(np.mean([r["d2d_px"] for r in sel])),
            "d3d": float(np.mean([r["d3d"] for r in sel])),
        }
        for label in ("est", "gt"):
            if all(r.get(label) == "skipped" for r in sel):
                continue
            ok = [r[label] for r in sel if isinstance(r.get(label), dict)]
            entry[label] = {
                "failed": sum(r.get(label) is None for r in sel),
                "cd_x1000": float(np.mean([s["cd_x1000"] for s in ok])) if ok else float("nan"),
                "emd_x100": float(np.mean([s["emd_x100"] for s in ok])) if ok else float("nan"),
                "iou_pct": float(np.mean([s["iou_pct"] for s in ok])) if ok else float("nan"),
                "fscore": {
                    str(p): float(np.mean([s["fscore"][p] for s in ok])) if ok else float("nan")
                    for p in metrics.F_SCORE_THRESHOLDS_PCT
                },
            }
        out[cat] = entry
    return out


def markdown(summary: dict, title: str) -> str:
    lines = [
        f"### {title}",
        "",
        "| category | n | camera | CD x1000 | EMD x100 | IoU % | F@0.5% | F@1% | F@2% | F@5% | F@10% | F@20% "
        "| no surface |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for cat, e in summary.items():
        for label in ("est", "gt"):
            if label not in e:
                continue  # not evaluated
            s = e[label]
            f = [f"{s['fscore'][str(p)]:.3f}" for p in metrics.F_SCORE_THRESHOLDS_PCT]
            lines.append(
                f"| {cat} | {e['n']} | {label} | {s['cd_x1000']:.2f} | {s['emd_x100']:.2f} | "
                f"{s['iou_pct']:.1f} | " + " | ".join(f) + f" | {s['failed']} |"
            )
    lines += ["", "| category | camera d_2D px | camera d_3D |", "|---|---|---|"]
    for cat, e in summary.items():
        lines.append(f"| {cat} | {e['d2d_px']:.2f} | {e['d3d']:.4f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m models.evaluate", description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--split", default="test", help="train | val | test | all")
    parser.add_argument("--model", type=Path, default=None, help="exported model folder")
    parser.add_argument("--views", type=int, default=1, help="views per shape (the first ones)")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--limit-per-category", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--title", default="")
    parser.add_argument(
        "--yaw-align",
        action="store_true",
        help="compare with the GT turned by the best of 4 quarter turns about +Y "
        "(for meshes not in the category's canonical frame)",
    )
    parser.add_argument("--by-shape", action="store_true", help="tables per shape instead of per category")
    parser.add_argument(
        "--cameras",
        nargs="+",
        default=["est", "gt"],
        choices=["est", "gt"],
        help="reconstruct with the estimated and/or the ground-truth camera",
    )
    parser.add_argument("--categories", nargs="*", default=None)
    parser.add_argument("--threads", type=int, default=0, help="onnxruntime intra-op threads")
    args = parser.parse_args(argv)
    splits = json.loads((args.data / "splits.json").read_text())
    ids = sum(splits.values(), []) if args.split == "all" else splits[args.split]
    if args.categories:
        ids = [s for s in ids if s.split("/")[0] in args.categories]
    if args.limit_per_category:
        by_cat = {}
        for sid in ids:
            by_cat.setdefault(sid.split("/")[0], []).append(sid)
        ids = [s for v in by_cat.values() for s in v[: args.limit_per_category]]
    model = Model(args.model, threads=args.threads)
    options = Options(resolution=args.resolution, color=False)
    rows = []
    t0 = time.perf_counter()
    for i, sid in enumerate(ids):
        shape_dir = args.data / sid
        gt = trimesh.load(shape_dir / "mesh.ply", process=False)
        surface = np.load(shape_dir / "eval.npz")["surface_points"][:CAMERA_POINTS].astype(np.float64)
        records = json.loads((shape_dir / "views.json").read_text())["views"][: args.views]
        for record in records:
            row = evaluate_view(model, shape_dir, record, options, gt, surface, args.yaw_align, tuple(args.cameras))
            if args.by_shape:
                row["category"] = shape_dir.name
            rows.append(row)
        if (i + 1) % 10 == 0:
            print(f"{i + 1}/{len(ids)} shapes, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    summary = summarise(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {
        "data": str(args.data),
        "split": args.split,
        "model": str(args.model or "shipped"),
        "model_version": model.manifest.get("model_version"),
        "training_steps": model.manifest.get("training_steps"),
        "resolution": args.resolution,
        "views_per_shape": args.views,
        "shapes": len(ids),
        "seconds": time.perf_counter() - t0,
    }
    (args.out / "results.json").write_text(json.dumps({"meta": meta, "summary": summary, "rows": rows}, indent=1))
    title = args.title or (
        f"{args.split} split of {args.data.name} ({len(ids)} shapes x {args.views} views, {args.resolution}^3)"
    )
    text = markdown(summary, title)
    (args.out / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
