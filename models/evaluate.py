"""Evaluation on held-out splits through the exported ONNX model (exactly what the CLI ships),
with the estimated and with the ground-truth camera: the paper's metrics and an independent
scorer (models/scoring.py).  docs/EVALUATION.md describes the protocol.

    python -m models.evaluate --data DATA --split test --split heldout --model disn_cli/weights --out docs/eval/NAME

Views: ``--views N`` (default 2) draws N views per shape uniformly without replacement, seeded by
``--view-seed`` and the shape id (the same views for every model); ``--views all`` takes every
view.  The selection is printed in the title and stored in results.json.

Per shape and view:
  paper:        CD (x1000, 2048 points), EMD (x100, exact, per point), IoU (%, 110^3 voxels over a
                2.4-wide box), F-score at 0.5/1/2/5/10/20 % of the 2.1-wide reconstruction cube;
  independent:  bounding-box normalised, best of four yaw turns: IoU (64^3, winding number),
                Chamfer (x100), F-score at 1 / 2 % of the diagonal, extent ratio pred / gt per axis;
  camera:       d_2D (px of the input view), where the data set records its shapes' turn symmetries
                the symmetry-aware d_2D (against the nearest turned copy of the true camera), and
                d_3D (object-scaled view units, ``--framing keep`` only).

Input framing (``--framing``): ``cli`` (default) prepares every image as ``disn reconstruct`` does:
with the estimated camera the CLI's re-crop to its default foreground ratio, with the
ground-truth camera the camera file path (``--camera``, which keeps the framing); ``keep``
feeds every view as rendered (the training distribution).
Writes results.json (meta, summaries, every row) and results.md; prints the tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np
import trimesh

from disn_cli import camera, metrics
from disn_cli.cli_options import MIN_PART_RATIO
from disn_cli.errors import MeshError, UsageError
from disn_cli.mesh import face_components
from disn_cli.pipeline import Options, prepare, reconstruct_prepared
from disn_cli.runtime import Model
from models import scoring
from models.symmetry import SYMMETRIES_FILE, turn_about_up

CAMERA_POINTS = 2048
#: The categories whose thin parts (legs, poles, wings) the model finds hardest: their own mean.
THIN_CATEGORIES = ("airplane", "bench", "chair", "lamp", "table")
DEFAULT_VIEWS = "2"


# ---------------------------------------------------------------------------------------------
# selection of splits, shapes and views


def parse_views(spec: str) -> int | None:
    """``"all"`` -> None, ``"N"`` -> N (>= 1)."""
    if str(spec).strip().lower() == "all":
        return None
    n = int(spec)
    if n < 1:
        raise ValueError(f"--views {spec}: must be 'all' or a positive number")
    return n


def views_label(spec: str, seed: int) -> str:
    n = parse_views(spec)
    return "all views" if n is None else f"{n} views per shape, uniform draw, view seed {seed}"


def select_views(count: int, spec: str, seed: int, shape_id: str) -> list[int]:
    """Indices (sorted) of the views of one shape to evaluate: every one for ``"all"``, else a
    uniform draw of min(N, count) without replacement, seeded by (seed, crc32(shape_id))."""
    n = parse_views(spec)
    if n is None or n >= count:
        return list(range(count))
    rng = np.random.default_rng([seed, zlib.crc32(shape_id.encode())])
    return sorted(int(i) for i in rng.choice(count, size=n, replace=False))


def scan_index(data: Path) -> tuple[dict, dict]:
    """(splits, families) of a data set folder without splits.json (e.g. while it is being
    generated), by the rule of :func:`models.data.layout.write_index`; nothing is written."""
    from models.data.layout import SPLITS, _procedural_seed, procedural_variant, split_of_shape

    known = {}
    if (data / "families.json").exists():
        known = json.loads((data / "families.json").read_text())
    splits = {name: [] for name in SPLITS}
    families = {}
    for views_file in sorted(data.glob("*/*/views.json")):
        shape_dir = views_file.parent
        if shape_dir.name.startswith("."):
            continue
        category = shape_dir.parent.name
        sid = f"{category}/{shape_dir.name}"
        if sid in known:
            variant = known[sid]
        else:
            seed = _procedural_seed(category, shape_dir.name)
            variant = None if seed is None else procedural_variant(category, seed)
        families[sid] = variant
        splits[split_of_shape(category, int(shape_dir.name.rsplit("_", 1)[1]), variant)].append(sid)
    return splits, families


def load_index(data: Path) -> tuple[dict, dict, str]:
    """(splits, families, source): splits.json (+ families.json when present), else a scan."""
    if (data / "splits.json").exists():
        splits = json.loads((data / "splits.json").read_text())
        families = {}
        if (data / "families.json").exists():
            families = json.loads((data / "families.json").read_text())
        return splits, families, "splits.json"
    splits, families = scan_index(data)
    return splits, families, "scan (no splits.json: split rule of models.data.layout applied in memory)"


def family_name(category: str, variant: str | None) -> str:
    """A family label: the held-out family's rule for a shape of it (``lamp:*/tripod/*``,
    ``table:*/pedestal``, ``chair:sled/*``), else the variant's first component (``chair:legs``)."""
    from models.data.layout import HELDOUT_FAMILIES, is_heldout_family

    if not variant:
        return f"{category}:-"
    if is_heldout_family(category, variant):
        kind, text = HELDOUT_FAMILIES[category]
        pattern = {"prefix": f"{text}*", "suffix": f"*{text}", "contains": f"*{text}*", "equals": text}[kind]
        return f"{category}:{pattern}"
    return f"{category}:{variant.split('/')[0]}"


def fixed_selection(results_file: Path, split: str, present: list[str], data: Path) -> list[str]:
    """The shape ids of ``split`` in an earlier results.json (models.evaluate's, or the suite's
    with a "synthetic" part); every one must be in ``present`` (the split in the index of
    ``data``), else SystemExit names the missing ones and how to make them."""
    try:
        stored = json.loads(Path(results_file).read_text())
    except (OSError, ValueError) as e:
        raise SystemExit(f"--shape-ids {results_file}: cannot read ({e})") from None
    stored = stored.get("synthetic", stored)
    ids = stored.get("shape_ids", {}).get(split)
    if ids is None:
        raise SystemExit(f"--shape-ids {results_file}: no shape ids for split {split!r}")
    missing = sorted(set(ids) - set(present))
    if missing:
        raise SystemExit(
            f"--shape-ids: {len(missing)} of the {split} shapes are not in {data} ({', '.join(missing[:4])}"
            f"{' ...' if len(missing) > 4 else ''}); generate them (python -m models.data generate "
            f"--out {data} --categories CATEGORY --seed SEED --per-category 1 ...)"
        )
    return list(ids)


def select_shapes(ids: list[str], limit: int, seed: int) -> list[str]:
    """At most ``limit`` shape ids (0: all), spread over categories: a seeded permutation per
    category, taken round-robin over the categories in sorted order."""
    if not limit or limit >= len(ids):
        return list(ids)
    by_cat: dict[str, list[str]] = {}
    for sid in sorted(ids):
        by_cat.setdefault(sid.split("/")[0], []).append(sid)
    queues = {}
    for cat, members in by_cat.items():
        rng = np.random.default_rng([seed, zlib.crc32(cat.encode())])
        queues[cat] = [members[i] for i in rng.permutation(len(members))]
    out = []
    while len(out) < limit:
        for cat in sorted(queues):
            if queues[cat] and len(out) < limit:
                out.append(queues[cat].pop(0))
    return out


# ---------------------------------------------------------------------------------------------
# one view


def camera_errors(RT_pred: np.ndarray, RT_gt: np.ndarray, K: np.ndarray, points: np.ndarray) -> tuple[float, float]:
    """(d_3D, d_2D px) of a predicted camera on (N, 3) object-frame surface points (same K)."""
    a, b = camera.to_camera(points, RT_pred), camera.to_camera(points, RT_gt)
    d3 = float(np.linalg.norm(a - b, axis=1).mean())
    d2 = float(np.linalg.norm(camera.project(points, K, RT_pred) - camera.project(points, K, RT_gt), axis=1).mean())
    return d3, d2


def d2d_original(points, K_model, RT_est, framing, K_gt, RT_gt) -> float:
    """Mean reprojection distance (px of the original image) of an estimated camera for a
    model image made with ``framing`` against the ground-truth camera of the original image."""
    uv = camera.project(points, K_model, RT_est) * framing.scale + np.asarray(framing.offset_px)
    return float(np.linalg.norm(uv - camera.project(points, K_gt, RT_gt), axis=1).mean())


def d2d_symmetric(points, K_model, RT_est, framing, K_gt, RT_gt, turns_deg) -> float:
    """:func:`d2d_original` against the nearest of the ground-truth camera's copies turned by the
    shape's turn symmetries ``turns_deg`` (degrees about +Y, :mod:`models.symmetry`; R' = R turn,
    t kept, as the camera loss takes them): each copy sees the same image, so no camera network
    can tell it from the truth.  The identity always counts."""
    RT_gt = np.asarray(RT_gt, np.float64)
    best = d2d_original(points, K_model, RT_est, framing, K_gt, RT_gt)
    for angle in turns_deg:
        if angle % 360:
            turned = np.concatenate([RT_gt[:, :3] @ turn_about_up(angle), RT_gt[:, 3:]], axis=1)
            best = min(best, d2d_original(points, K_model, RT_est, framing, K_gt, turned))
    return best


def load_symmetries(data: Path) -> dict[str, list[int]] | None:
    """{shape id: turn angles} of a data set (its symmetries.json), None where it has none."""
    path = Path(data) / SYMMETRIES_FILE
    return json.loads(path.read_text()) if path.exists() else None


def yaw_rotation(quarter_turns: int) -> np.ndarray:
    """(3, 3) rotation by quarter_turns x 90 deg about +Y (the up axis)."""
    return scoring.yaw_rotation(quarter_turns)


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


def paper_scores(pred_vertices, pred_faces, gt_vertices, gt_faces, emd: bool = True) -> dict:
    """:func:`disn_cli.metrics.evaluate_meshes`, or the same without the exact EMD (None)."""
    if emd:
        return metrics.evaluate_meshes(pred_vertices, pred_faces, gt_vertices, gt_faces)
    pred = metrics.sample_surface(pred_vertices, pred_faces, 2048, 0)
    gt = metrics.sample_surface(gt_vertices, gt_faces, 2048, 0)
    return {
        "cd_x1000": 1000.0 * metrics.chamfer_distance(pred, gt),
        "emd_x100": None,
        "iou_pct": 100.0 * metrics.volume_iou((pred_vertices, pred_faces), (gt_vertices, gt_faces)),
        "fscore": metrics.f_scores(pred, gt),
    }


def _score_mesh(m, gt_mesh, yaw_align: bool, emd: bool = True) -> dict:
    gt_vertices = np.asarray(gt_mesh.vertices)
    gt_faces = np.asarray(gt_mesh.faces)
    paper_gt = best_yaw(m.vertices, m.faces, gt_vertices, gt_faces) if yaw_align else gt_vertices
    scores = paper_scores(m.vertices, m.faces, paper_gt, gt_faces, emd)
    scores["indep"] = scoring.score(m.vertices, m.faces, gt_vertices, gt_faces)
    scores["parts"] = int(face_components(m).max()) + 1 if len(m.faces) else 0  # loose fragments count
    return scores


def evaluate_view(
    model: Model,
    shape_dir: Path,
    record: dict,
    options: Options,
    gt_mesh,
    gt_surface,
    yaw_align: bool = False,
    cameras: tuple[str, ...] = ("est", "gt"),
    framing: str = "cli",
    emd: bool = True,
    turns_deg: list[int] | None = None,
) -> dict:
    """Rows of one view: camera errors, then per camera {paper metrics, "indep": {...}} or None
    (no surface) or "skipped".  ``turns_deg``: the shape's turn symmetries (degrees), for the
    symmetry-aware d_2D (None: not known, the row's ``d2d_sym_px`` is None)."""
    path = shape_dir / record["files"]["rgba"]
    K_gt, RT_gt = np.asarray(record["K"], np.float64), np.asarray(record["RT"], np.float64)
    row = {
        "shape": f"{shape_dir.parent.name}/{shape_dir.name}",
        "category": shape_dir.parent.name,
        "view": record["files"]["rgba"],
        "azimuth_deg": record.get("azimuth_deg"),
    }
    est_options = Options(**{**vars(options), "foreground_ratio": None}) if framing == "keep" else options
    prepared_est = prepare(path, shape_dir.name, est_options, model.image_size_px)
    RT_est = model.estimate_camera(prepared_est.model_rgb)
    row["d2d_px"] = d2d_original(gt_surface, model.K, RT_est, prepared_est.framing, K_gt, RT_gt)
    row["d2d_sym_px"] = (
        None
        if turns_deg is None
        else d2d_symmetric(gt_surface, model.K, RT_est, prepared_est.framing, K_gt, RT_gt, turns_deg)
    )
    row["d3d"] = camera_errors(RT_est, RT_gt, model.K, gt_surface)[0] if framing == "keep" else None
    with tempfile.TemporaryDirectory() as tmp:
        cam_file = Path(tmp) / "camera.json"
        cam_file.write_text(json.dumps({"K": K_gt.tolist(), "RT": RT_gt.tolist()}))
        for label in ("est", "gt"):
            if label not in cameras:
                row[label] = "skipped"
                continue
            t = time.perf_counter()
            try:
                if label == "est":
                    result = reconstruct_prepared(model, prepared_est, est_options, RT=RT_est)
                else:  # the CLI's --camera path: K from the file, moved with any re-crop
                    gt_options = Options(**{**vars(options), "camera_path": cam_file})
                    prepared_gt = prepare(
                        path,
                        shape_dir.name,
                        gt_options,
                        model.image_size_px,
                        reframe_known_camera=model.reframes_known_cameras,
                    )
                    result = reconstruct_prepared(model, prepared_gt, gt_options)
            except MeshError:
                row[label] = None  # no surface: a failure in the tables
                continue
            scores = _score_mesh(result.mesh, gt_mesh, yaw_align, emd)
            scores["seconds"] = time.perf_counter() - t
            scores["evaluations"] = result.evaluations
            row[label] = scores
    return row


# ---------------------------------------------------------------------------------------------
# summaries


def _mean(values) -> float:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else float("nan")


def summarise(rows: list[dict]) -> dict:
    """Paper metrics per category and overall: {category: {camera: {metric: mean}, 'd2d_px', 'd3d', 'n'}}."""
    cats = sorted({r["category"] for r in rows})
    out = {}
    for cat in [*cats, "mean"]:
        sel = rows if cat == "mean" else [r for r in rows if r["category"] == cat]
        entry = {
            "n": len(sel),
            "d2d_px": _mean(r["d2d_px"] for r in sel),
            "d2d_sym_px": _mean(r.get("d2d_sym_px") for r in sel),
            "d3d": _mean(r.get("d3d") for r in sel),
        }
        for label in ("est", "gt"):
            if all(r.get(label) == "skipped" for r in sel):
                continue
            ok = [r[label] for r in sel if isinstance(r.get(label), dict)]
            entry[label] = {
                "failed": sum(r.get(label) is None for r in sel),
                "cd_x1000": _mean(s["cd_x1000"] for s in ok),
                "emd_x100": _mean(s["emd_x100"] for s in ok),  # nan with --no-emd
                "iou_pct": _mean(s["iou_pct"] for s in ok),
                "fscore": {str(p): _mean(s["fscore"][p] for s in ok) for p in metrics.F_SCORE_THRESHOLDS_PCT},
            }
        out[cat] = entry
    return out


def independent_stats(rows: list[dict], label: str) -> dict | None:
    """Means of the independent scores over rows for one camera (a failed view scores IoU 0,
    F 0 and is left out of Chamfer and extents), median extent ratio per axis, d_2D mean."""
    sel = [r for r in rows if r.get(label) != "skipped"]
    if not sel:
        return None
    ok = [r[label]["indep"] for r in sel if isinstance(r.get(label), dict)]
    failed = len(sel) - len(ok)
    ext = np.array([s["extent_ratio"] for s in ok]) if ok else np.full((1, 3), np.nan)
    paper = [r[label] for r in sel if isinstance(r.get(label), dict)]
    return {
        "n": len(sel),
        "failed": failed,
        "iou_pct": float(np.sum([s["iou_pct"] for s in ok]) / len(sel)),
        "chamfer_x100": _mean(s["chamfer_x100"] for s in ok),
        "f1": float(np.sum([s["f1_pct"] for s in ok]) / len(sel)),
        "f2": float(np.sum([s["f2_pct"] for s in ok]) / len(sel)),
        "extent_median": np.median(ext, axis=0).tolist(),
        "paper_iou_pct": _mean(s["iou_pct"] for s in paper),
        "paper_cd_x1000": _mean(s["cd_x1000"] for s in paper),
        "d2d_px": _mean(r["d2d_px"] for r in sel),
        "d2d_sym_px": _mean(r.get("d2d_sym_px") for r in sel),
        "parts_median": float(np.median([s["parts"] for s in paper if "parts" in s])) if paper else float("nan"),
        "thickness_recall": thickness_stats([s.get("thickness_recall") for s in ok], failed),
    }


def thickness_stats(per_view: list[dict | None], failed: int) -> dict | None:
    """{bin: {"share", "recall"}}: the mean share of the ground truth's surface in each thickness
    bin, and the mean recall over the views with at least 0.5 % of their surface in it (a failed
    view counts recall 0 in every bin it has); None when no view has the breakdown."""
    per_view = [t for t in per_view if t]
    if not per_view:
        return None
    out = {}
    for name in scoring.THICKNESS_BINS:
        shares = [t[name]["share"] for t in per_view]
        recalls = [t[name]["recall"] for t in per_view if t[name]["share"] >= 0.005]
        n = len(recalls) + failed
        out[name] = {"share": float(np.mean(shares)), "recall": float(np.sum(recalls) / n) if n else None, "n": n}
    return out


def group_rows(rows: list[dict], families: dict | None = None) -> dict[str, list[dict]]:
    """{group: rows}: "mean", "thin mean" (THIN_CATEGORIES), each category, each family."""
    groups = {"mean": rows, "thin mean": [r for r in rows if r["category"] in THIN_CATEGORIES]}
    for cat in sorted({r["category"] for r in rows}):
        groups[cat] = [r for r in rows if r["category"] == cat]
    if families is not None:
        for fam in sorted({r.get("family") for r in rows if r.get("family")}):
            groups[f"family {fam}"] = [r for r in rows if r.get("family") == fam]
    return {k: v for k, v in groups.items() if v}


def summarise_independent(rows_by_split: dict[str, list[dict]], families: dict | None = None) -> dict:
    """{split: {group: {camera: independent_stats}}}."""
    out = {}
    for split, rows in rows_by_split.items():
        out[split] = {}
        for group, sel in group_rows(rows, families).items():
            out[split][group] = {
                label: s for label in ("est", "gt") if (s := independent_stats(sel, label)) is not None
            }
    return out


def markdown(summary: dict, title: str) -> str:
    """The paper's metrics per category (and camera errors)."""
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
    lines += ["", "| category | camera d_2D px | symmetry-aware d_2D px | camera d_3D |", "|---|---|---|---|"]
    for cat, e in summary.items():
        lines.append(f"| {cat} | {e['d2d_px']:.2f} | {_f(e.get('d2d_sym_px'), '.2f')} | {e['d3d']:.4f} |")
    return "\n".join(lines) + "\n"


def _f(x, fmt):
    return "-" if x is None or (isinstance(x, float) and np.isnan(x)) else format(x, fmt)


def markdown_independent(indep: dict, title: str) -> str:
    """Side-by-side overview (IoU / F@2 % per split and camera) and the full independent table."""
    splits = list(indep)
    groups = []
    for split in splits:
        groups += [g for g in indep[split] if g not in groups]
    head = " | ".join(f"{s} {c} IoU % / F@2%" for s in splits for c in ("est", "gt"))
    lines = [f"### {title}", "", f"| group | {head} |", "|---|" + "---|" * (2 * len(splits))]
    for g in groups:
        cells = []
        for s in splits:
            for c in ("est", "gt"):
                st = indep[s].get(g, {}).get(c)
                cells.append("-" if st is None else f"{st['iou_pct']:.1f} / {st['f2']:.3f} (n={st['n']})")
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| split | group | camera | n | no surface | IoU % | Chamfer x100 | F@1% | F@2% | extent ratio x / y / z "
        "(median) | paper IoU % | paper CD x1000 | camera d_2D px (symmetry-aware) | mesh parts (median) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in splits:
        for g, cams in indep[s].items():
            for c, st in cams.items():
                ext = " / ".join(_f(x, ".3f") for x in st["extent_median"])
                lines.append(
                    f"| {s} | {g} | {c} | {st['n']} | {st['failed']} | {st['iou_pct']:.1f} | "
                    f"{_f(st['chamfer_x100'], '.2f')} | {st['f1']:.3f} | {st['f2']:.3f} | {ext} | "
                    f"{_f(st['paper_iou_pct'], '.1f')} | {_f(st['paper_cd_x1000'], '.2f')} | "
                    f"{_f(st['d2d_px'], '.2f')} ({_f(st.get('d2d_sym_px'), '.2f')}) | "
                    f"{_f(st.get('parts_median', float('nan')), '.0f')} |"
                )
    return "\n".join(lines) + "\n" + markdown_thickness(indep)


def markdown_thickness(indep: dict) -> str:
    """Recall of the ground truth's surface by part thickness (scoring.recall_by_thickness), for
    the mean and the thin-category mean of each split and camera."""
    rows = []
    for s, groups in indep.items():
        for g in ("mean", "thin mean"):
            for c, st in groups.get(g, {}).items():
                t = st.get("thickness_recall")
                if t:
                    cells = [
                        f"{_f(t[b]['recall'], '.3f')} ({100 * t[b]['share']:.0f} %)" for b in scoring.THICKNESS_BINS
                    ]
                    rows.append(f"| {s} | {g} | {c} | " + " | ".join(cells) + " |")
    if not rows:
        return ""
    head = " | ".join(f"part {b} of the box" for b in scoring.THICKNESS_BINS)
    return (
        "\n".join(
            [
                "",
                f"Surface recall at F@{scoring.THICKNESS_RECALL_PCT}% by part thickness (share of the ground truth's "
                "surface in parentheses):",
                "",
                f"| split | group | camera | {head} |",
                "|---|---|---|" + "---|" * len(scoring.THICKNESS_BINS),
                *rows,
            ]
        )
        + "\n"
    )


# ---------------------------------------------------------------------------------------------
# a run


def evaluate_split(
    model: Model,
    data: Path,
    ids: list[str],
    options: Options,
    views: str = DEFAULT_VIEWS,
    view_seed: int = 0,
    yaw_align: bool = False,
    cameras=("est", "gt"),
    framing: str = "cli",
    families: dict | None = None,
    by_shape: bool = False,
    log_prefix: str = "",
    emd: bool = True,
) -> list[dict]:
    """Rows of every selected view of every shape in ``ids``."""
    rows = []
    symmetries = load_symmetries(data)
    t0 = time.perf_counter()
    for i, sid in enumerate(ids):
        shape_dir = data / sid
        gt = trimesh.load(shape_dir / "mesh.ply", process=False)
        surface = np.load(shape_dir / "eval.npz")["surface_points"][:CAMERA_POINTS].astype(np.float64)
        records = json.loads((shape_dir / "views.json").read_text())["views"]
        for v in select_views(len(records), views, view_seed, sid):
            turns = None if symmetries is None else symmetries.get(sid)
            row = evaluate_view(
                model, shape_dir, records[v], options, gt, surface, yaw_align, tuple(cameras), framing, emd, turns
            )
            row["family"] = family_name(row["category"], (families or {}).get(sid)) if families else None
            if by_shape:
                row["category"] = shape_dir.name
            rows.append(row)
        if (i + 1) % 5 == 0 or i + 1 == len(ids):
            print(
                f"{log_prefix}{i + 1}/{len(ids)} shapes, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True
            )
    return rows


def run(args) -> dict:
    splits, families, index_source = load_index(args.data)
    names = args.split or ["test"]
    model = Model(args.model, threads=args.threads, spinning=False)  # other processes share the cores
    options = Options(
        resolution=args.resolution, color=False, level=args.level, min_component_ratio=args.min_part_ratio
    )
    rows_by_split, ids_by_split = {}, {}
    t0 = time.perf_counter()
    for name in names:
        ids = sum(splits.values(), []) if name == "all" else list(splits.get(name, []))
        if args.categories:
            ids = [s for s in ids if s.split("/")[0] in args.categories]
        if args.limit_per_category:
            by_cat = {}
            for sid in ids:
                by_cat.setdefault(sid.split("/")[0], []).append(sid)
            ids = [s for v in by_cat.values() for s in v[: args.limit_per_category]]
        if getattr(args, "shape_ids", None):
            ids = fixed_selection(args.shape_ids, name, ids, args.data)
        else:
            ids = select_shapes(ids, args.shapes, args.shape_seed)
        ids_by_split[name] = ids
        rows_by_split[name] = evaluate_split(
            model,
            args.data,
            ids,
            options,
            args.views,
            args.view_seed,
            args.yaw_align,
            args.cameras,
            args.framing,
            families,
            args.by_shape,
            log_prefix=f"[{name}] ",
            emd=not args.no_emd,
        )
    selection = views_label(args.views, args.view_seed)
    meta = {
        "data": str(args.data),
        "splits": names,
        "index": index_source,
        "model": str(args.model or "shipped"),
        "model_version": model.manifest.get("model_version"),
        "training_steps": model.manifest.get("training_steps"),
        "resolution": args.resolution,
        "level": args.level,
        "min_part_ratio": args.min_part_ratio,
        "framing": args.framing,
        "views": args.views,
        "view_seed": args.view_seed,
        "view_selection": selection,
        "shapes_per_split": {k: len(v) for k, v in ids_by_split.items()},
        "shape_seed": args.shape_seed,
        "shape_ids_from": str(args.shape_ids) if getattr(args, "shape_ids", None) else None,
        "yaw_align_paper": args.yaw_align,
        "paper_emd": not args.no_emd,
        "seconds": time.perf_counter() - t0,
    }
    summary = {name: summarise(rows) for name, rows in rows_by_split.items()}
    indep = summarise_independent(rows_by_split, families if not args.by_shape else None)
    text = ""
    title = args.title or f"{args.data.name}, {args.resolution}^3, level {args.level}, framing {args.framing}"
    text += markdown_independent(indep, f"Independent scorer: {title}; {selection}")
    for name, s in summary.items():
        text += "\n" + markdown(s, f"Paper's metrics: {name} split ({len(ids_by_split[name])} shapes; {selection})")
    result = {
        "meta": meta,
        "independent": indep,
        "summary": summary,
        "shape_ids": ids_by_split,
        "rows": rows_by_split,
    }
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.json").write_text(json.dumps(result, indent=1))
        (args.out / "results.md").write_text(text)
    print(text)
    return result


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m models.evaluate", description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument(
        "--split", action="append", default=None, help="train | val | test | heldout | all; repeat for several"
    )
    parser.add_argument("--model", type=Path, default=None, help="exported model folder")
    parser.add_argument(
        "--views",
        default=DEFAULT_VIEWS,
        help="'all', or N: a seeded uniform draw of N views per shape (default 2)",
    )
    parser.add_argument("--view-seed", type=int, default=0, help="seed of the view draw")
    parser.add_argument("--shapes", type=int, default=0, help="at most N shapes per split, seeded (0: all)")
    parser.add_argument("--shape-seed", type=int, default=0)
    parser.add_argument(
        "--shape-ids",
        type=Path,
        default=None,
        help="evaluate exactly the shapes of an earlier results.json (its shape_ids per split), e.g. to "
        "score a new model on the selection of an old one; replaces --shapes",
    )
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--level", type=float, default=0.0, help="iso level (the CLI's --level)")
    parser.add_argument(
        "--min-part-ratio",
        type=float,
        default=MIN_PART_RATIO,
        help="drop mesh parts smaller than this x the largest (the CLI's --min-part-ratio and default)",
    )
    parser.add_argument("--framing", choices=["cli", "keep"], default="cli", help="input preparation (see above)")
    parser.add_argument("--limit-per-category", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--title", default="")
    parser.add_argument(
        "--yaw-align",
        action="store_true",
        help="paper's metrics against the GT turned by the best of 4 quarter turns about +Y "
        "(for meshes not in the category's canonical frame; the independent scorer always does)",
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
    parser.add_argument("--no-emd", action="store_true", help="skip the paper's exact EMD (the slowest metric)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        parse_views(args.views)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        run(args)
    except UsageError as e:  # an option out of the CLI's range (Options checks them)
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
