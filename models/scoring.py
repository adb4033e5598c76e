"""An independent mesh scorer, beside the paper's metrics of :mod:`disn_cli.metrics`.

The paper's metrics compare meshes in the shared object frame (unit sphere), so a prediction
that is right in shape but a little off in scale, position or yaw turn loses on all of them.
This scorer measures shape alone, the protocol of Tatarchenko et al. (CVPR 2019, "What do
single-view 3D reconstruction networks learn?") with a volume IoU added:

* each mesh is normalised by its own axis-aligned bounding box: centred at the box centre,
  scaled so that the box's longest side is 1 (:func:`normalise_bbox`);
* the ground truth is turned by 0, 1, 2 and 3 quarter turns about +Y (the up axis); the turn
  with the lowest Chamfer distance is kept and every figure is reported for it;
* volume IoU on the centres of a 64^3 grid over [-0.5, 0.5]^3 (the normalised box of either
  mesh lies inside), occupancy by the generalised winding number (> 0.5: inside;
  point-cloud-utils' fast winding number, robust to soups and small holes);
* Chamfer distance: the mean of the two mean nearest-neighbour Euclidean distances (not
  squared) between 10,000 area-uniform surface samples of each mesh, in normalised units (x100);
* F-score at 1 % and 2 % of the normalised ground truth's bounding-box diagonal (strict <);
* extent ratio: the predicted mesh's bounding-box extents over the ground truth's, per axis
  (x, y, z) of the object frame, before normalisation (with the ground truth in the chosen
  turn), the measure of a size bias;
* recall by part thickness (:func:`local_thickness`): the ground truth's surface samples binned
  by the local thickness of the part they lie on (the distance along the inward normal to the
  opposite wall, in normalised units), and per bin the share of samples and the fraction within
  the F@2 % threshold of the prediction: where the missing surface sits (rods and poles, legs
  and slats, panels, bulk).

Meshes are ``(vertices (V, 3), faces (F, 3))`` in the object frame of :mod:`disn_cli.conventions`.
"""

from __future__ import annotations

import numpy as np
import point_cloud_utils as pcu
from scipy.spatial import cKDTree

from disn_cli import metrics

#: Grid cells per axis of the volume IoU.
IOU_GRID = 64
#: Surface samples per mesh for Chamfer and F-score.
SURFACE_POINTS = 10_000
#: F-score thresholds in percent of the ground truth's bounding-box diagonal.
F_THRESHOLDS_PCT = (1, 2)
#: Quarter turns about +Y tried.
YAW_TURNS = (0, 1, 2, 3)
#: Upper edges of the part-thickness bins, normalised units (the box's longest side is 1): rods,
#: poles and wires; legs, slats and thin plates; panels and seats; bulk.
THICKNESS_EDGES = (0.03, 0.06, 0.15)
THICKNESS_BINS = ("<3%", "3-6%", "6-15%", ">=15%")
#: F threshold (percent of the diagonal) of the recall by thickness.
THICKNESS_RECALL_PCT = 2


def yaw_rotation(quarter_turns: int) -> np.ndarray:
    """(3, 3) exact rotation by quarter_turns x 90 deg about +Y (x -> -z for one turn)."""
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][quarter_turns % 4]
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def normalise_bbox(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(normalised (V, 3), box centre (3,), longest side) of a vertex array.

    normalised = (vertices - centre) / longest side: the box becomes centred, longest side 1."""
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    side = float((hi - lo).max())
    if not side > 0:
        raise ValueError("a mesh with a degenerate bounding box cannot be normalised")
    centre = (lo + hi) / 2.0
    return (v - centre) / side, centre, side


def grid_centres(resolution: int = IOU_GRID) -> np.ndarray:
    """(resolution^3, 3) cell centres of a grid over [-0.5, 0.5]^3, x slowest."""
    axis = metrics.voxel_centres(resolution, 0.5)
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)


def occupancy(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) bool: generalised winding number of the mesh at each point > 0.5."""
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    w = pcu.triangle_soup_fast_winding_number(v, f, np.ascontiguousarray(points, dtype=np.float64))
    return np.abs(np.asarray(w)) > 0.5


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else float(np.count_nonzero(a & b) / union)


def local_thickness(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, face_ids: np.ndarray) -> np.ndarray:
    """(N,) thickness of the part under each surface point: the distance from ``points`` (N, 3),
    on faces ``face_ids`` (N,), along the face's inward normal to the next wall of the mesh
    (embree ray casts); NaN where the ray leaves the mesh (an open or inverted part).  Units of
    ``vertices``."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    inward = -np.asarray(mesh.face_normals)[face_ids]
    origins = points + 1e-6 * inward
    hits, rays, _ = mesh.ray.intersects_location(origins, inward, multiple_hits=False)
    out = np.full(len(points), np.nan)
    out[rays] = np.linalg.norm(hits - origins[rays], axis=1)
    return out


def recall_by_thickness(thickness: np.ndarray, d_gt: np.ndarray, threshold: float) -> dict:
    """{bin: {"share": fraction of the samples in the bin, "recall": fraction of them nearer to
    the prediction than ``threshold`` (None when the bin is empty)}} over THICKNESS_BINS."""
    known = np.isfinite(thickness)
    bins = np.digitize(thickness[known], THICKNESS_EDGES)
    d = d_gt[known]
    out = {}
    for k, name in enumerate(THICKNESS_BINS):
        sel = bins == k
        n = int(np.count_nonzero(sel))
        out[name] = {"share": n / max(1, len(d)), "recall": float(np.mean(d[sel] < threshold)) if n else None}
    return out


def _compare(pred_pts: np.ndarray, gt_pts0: np.ndarray, diagonal: float, yaw: bool) -> dict:
    """Chamfer / F-scores of normalised samples, best of the yaw turns of the ground truth."""
    tree_pred = cKDTree(pred_pts)
    best = None
    for k in YAW_TURNS if yaw else (0,):
        gt_pts = gt_pts0 @ yaw_rotation(k).T
        d_pred = cKDTree(gt_pts).query(pred_pts)[0]
        d_gt = tree_pred.query(gt_pts)[0]
        cd = 0.5 * (d_pred.mean() + d_gt.mean())
        if best is None or cd < best[0]:
            best = (cd, k, d_pred, d_gt)
    cd, k, d_pred, d_gt = best
    out = {"chamfer_x100": 100.0 * float(cd), "yaw_turns": int(k), "_d_gt": d_gt}
    for pct in F_THRESHOLDS_PCT:
        t = pct / 100.0 * diagonal
        precision, recall = float(np.mean(d_pred < t)), float(np.mean(d_gt < t))
        out[f"f{pct}_pct"] = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return out


def _extent_ratio(pred_vertices: np.ndarray, gt_points: np.ndarray, quarter_turns: int) -> list[float]:
    gt_extent = np.abs(yaw_rotation(quarter_turns)) @ np.ptp(gt_points, axis=0)  # a turn swaps x and z
    return (np.ptp(pred_vertices, axis=0) / np.maximum(gt_extent, 1e-12)).tolist()


def score(
    pred_vertices: np.ndarray,
    pred_faces: np.ndarray,
    gt_vertices: np.ndarray,
    gt_faces: np.ndarray,
    yaw: bool = True,
    points: int = SURFACE_POINTS,
    grid: int = IOU_GRID,
    seed: int = 0,
) -> dict:
    """The independent scores of a predicted mesh against the ground truth (module docstring).

    Returns {"iou_pct", "chamfer_x100", "f1_pct" (F at 1 %, in [0, 1]), "f2_pct",
    "extent_ratio" [x, y, z], "yaw_turns", "thickness_recall" (:func:`recall_by_thickness`)}.
    ``yaw=False`` keeps the ground truth's turn.
    """
    pv, pf = np.asarray(pred_vertices, np.float64), np.asarray(pred_faces, np.int64)
    gv, gf = np.asarray(gt_vertices, np.float64), np.asarray(gt_faces, np.int64)
    pn, _, _ = normalise_bbox(pv)
    gn, _, _ = normalise_bbox(gv)
    pred_pts = metrics.sample_surface(pn, pf, points, seed)
    gt_pts, gt_face_ids = metrics.sample_surface_with_faces(gn, gf, points, seed)
    diagonal = float(np.linalg.norm(np.ptp(gn, axis=0)))
    out = _compare(pred_pts, gt_pts, diagonal, yaw)
    out["thickness_recall"] = recall_by_thickness(
        local_thickness(gn, gf, gt_pts, gt_face_ids), out.pop("_d_gt"), THICKNESS_RECALL_PCT / 100.0 * diagonal
    )
    k = out["yaw_turns"]
    centres = grid_centres(grid)
    out["iou_pct"] = 100.0 * _iou(occupancy(pn, pf, centres), occupancy(gn @ yaw_rotation(k).T, gf, centres))
    out["extent_ratio"] = _extent_ratio(pv, gv, k)
    return out


def score_points(
    pred_vertices: np.ndarray,
    pred_faces: np.ndarray,
    gt_points: np.ndarray,
    yaw: bool = True,
    points: int = SURFACE_POINTS,
    seed: int = 0,
) -> dict:
    """:func:`score` against ground-truth surface points (N, 3) instead of a mesh: no IoU.

    The points are normalised by their own bounding box, the prediction by its vertices' box."""
    pv, pf = np.asarray(pred_vertices, np.float64), np.asarray(pred_faces, np.int64)
    g = np.asarray(gt_points, np.float64)
    pn, _, _ = normalise_bbox(pv)
    gn, _, _ = normalise_bbox(g)
    pred_pts = metrics.sample_surface(pn, pf, points, seed)
    out = _compare(pred_pts, gn, float(np.linalg.norm(np.ptp(gn, axis=0))), yaw)
    out.pop("_d_gt")
    out["extent_ratio"] = _extent_ratio(pv, g, out["yaw_turns"])
    return out
