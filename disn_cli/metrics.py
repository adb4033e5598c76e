"""Reconstruction metrics: Chamfer distance, EMD, F-score and voxel IoU (numpy, scipy, trimesh).

All points, vertices and thresholds are in the *object frame* of :mod:`disn_cli.conventions`
(objects normalised into the unit sphere), and every distance is in those units.  Point sets are
(N, 3) float arrays, meshes are ``(vertices (V, 3) float, faces (F, 3) int)``.

Conventions chosen here (and why)
---------------------------------
* Chamfer distance (:func:`chamfer_distance`): squared nearest-neighbour distances, the mean
  a->b plus the mean b->a, as DISN's code and paper; tables report it x1000 (``cd_x1000``).
* Earth mover's distance (:func:`earth_movers_distance`): the *exact* optimal one-to-one
  matching (Hungarian algorithm), returned as the MEAN matched Euclidean distance per point;
  ``emd_x100`` is that mean x100.  (DISN's released script multiplies the *sum* of an
  approximate matching's costs by 0.01, which at 2048 points is 20.48 x the mean; we report the
  per-point figure, which does not depend on the point count.)
* F-score (:func:`f_score`, :func:`f_scores`): a point counts as matched when its nearest
  neighbour in the other set is strictly closer than the threshold (``<``, as DISN's script);
  thresholds are ``F_SCORE_THRESHOLDS_PCT`` percent of a *volume side*, by default the side of
  this project's reconstruction cube, ``DEFAULT_VOLUME_SIDE = 2 * GRID_HALF_EXTENT`` (2.1).
  DISN's released script instead takes the side as a flag defaulting to 2.5
  (``DISN_SCRIPT_VOLUME_SIDE``); pass ``volume_side=DISN_SCRIPT_VOLUME_SIDE`` to reproduce that.
* Surface samples (:func:`sample_surface`): uniform by area, deterministic given the seed.
  (DISN's script picked random *vertices* of marching-cubes meshes, which is close to uniform
  for those meshes but not for arbitrary ones.)
* Volume IoU (:func:`voxelize`, :func:`volume_iou`): occupancy of the *centres* of a
  ``resolution^3`` grid of cells tiling ``[-half_extent, half_extent]^3`` (defaults 110 cells
  over a 2.4-wide box, DISN's setting).  Note these are cell centres, not the nodes of
  :func:`disn_cli.conventions.grid_axis`: centre i sits at ``-h + (i + 0.5) * 2h / resolution``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from disn_cli.conventions import GRID_HALF_EXTENT

__all__ = [
    "DEFAULT_VOLUME_SIDE",
    "DISN_SCRIPT_VOLUME_SIDE",
    "F_SCORE_THRESHOLDS_PCT",
    "IOU_HALF_EXTENT",
    "IOU_RESOLUTION",
    "chamfer_distance",
    "earth_movers_distance",
    "evaluate_meshes",
    "f_score",
    "f_scores",
    "sample_surface",
    "sample_surface_with_faces",
    "voxel_centres",
    "voxelize",
    "volume_iou",
]

#: F-score thresholds in percent of the volume side (DISN paper, table of F-scores).
F_SCORE_THRESHOLDS_PCT = (0.5, 1, 2, 5, 10, 20)
#: Default volume side for the F-score thresholds: the reconstruction cube's side (object units).
DEFAULT_VOLUME_SIDE = 2.0 * GRID_HALF_EXTENT
#: The side DISN's released F-score script uses by default (its ``--truethreshold`` flag).
DISN_SCRIPT_VOLUME_SIDE = 2.5
#: Voxel IoU grid of DISN's code: 110 cells per axis over [-1.2, 1.2]^3.
IOU_RESOLUTION = 110
IOU_HALF_EXTENT = 1.2

# Bound on the (triangle, column) candidate pairs processed at once by the voxeliser.
_MAX_CANDIDATES = 1 << 21


# --------------------------------------------------------------------------------------------
# input checks


def _points(points: np.ndarray, name: str) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {p.shape}")
    if p.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} has non-finite coordinates")
    return p


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (V, 3), got {v.shape}")
    if f.size == 0:
        f = np.zeros((0, 3), dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"faces must be an integer array of shape (F, 3), got {f.shape} {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError("faces index vertices out of range")
    return v, f.astype(np.int64, copy=False)


def _as_vf(mesh) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices, faces)`` from a pair or from an object with ``.vertices`` / ``.faces``."""
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        return _mesh(mesh.vertices, mesh.faces)
    vertices, faces = mesh
    return _mesh(vertices, faces)


# --------------------------------------------------------------------------------------------
# sampling and point-set distances


def sample_surface_with_faces(
    vertices: np.ndarray, faces: np.ndarray, count: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """((count, 3) float64 points uniformly distributed over the mesh surface (by area), (count,)
    int index of the face each lies on).

    vertices: (V, 3) in any frame (points come out in the same frame); faces: (F, 3) int.
    Deterministic for a given ``seed`` (numpy ``default_rng``).  Zero-area faces are never
    picked.  Raises ValueError for a mesh with no surface area or a negative count.
    """
    v, f = _mesh(vertices, faces)
    if count < 0:
        raise ValueError("count must be >= 0")
    tri = v[f]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    cumulative = np.cumsum(areas)
    total = cumulative[-1] if len(cumulative) else 0.0
    if not np.isfinite(total) or total <= 0.0:
        raise ValueError("mesh has no surface area to sample")
    rng = np.random.default_rng(seed)
    # side="right": the first face whose cumulative area exceeds the draw (never a 0-area face).
    face = np.searchsorted(cumulative, rng.random(count) * total, side="right")
    face = np.minimum(face, len(areas) - 1)
    r1, r2 = rng.random((2, count))
    s = np.sqrt(r1)
    a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
    return (1.0 - s)[:, None] * a + (s * (1.0 - r2))[:, None] * b + (s * r2)[:, None] * c, face


def sample_surface(vertices: np.ndarray, faces: np.ndarray, count: int, seed: int) -> np.ndarray:
    """The points of :func:`sample_surface_with_faces`: (count, 3) float64, uniform by area."""
    return sample_surface_with_faces(vertices, faces, count, seed)[0]


def _nn_distances(points_from: np.ndarray, points_to: np.ndarray) -> np.ndarray:
    """(N,) Euclidean distance of each point of ``points_from`` to its nearest in ``points_to``."""
    distance, _ = cKDTree(points_to).query(points_from, k=1)
    return distance


def chamfer_distance(points_a: np.ndarray, points_b: np.ndarray) -> float:
    """Chamfer distance: mean squared NN distance a->b plus mean squared NN distance b->a.

    points_a: (N, 3), points_b: (M, 3), same frame; the result is in squared object units (DISN
    tables report it x1000).  Symmetric; 0 exactly when every point has an exact twin.
    """
    a = _points(points_a, "points_a")
    b = _points(points_b, "points_b")
    return float(np.mean(_nn_distances(a, b) ** 2) + np.mean(_nn_distances(b, a) ** 2))


def earth_movers_distance(points_a: np.ndarray, points_b: np.ndarray) -> float:
    """Exact EMD: the mean Euclidean distance per point under the optimal bijection a <-> b.

    points_a, points_b: (N, 3) each, same frame, same N (ValueError otherwise).  Solved exactly
    with ``scipy.optimize.linear_sum_assignment`` on the (N, N) distance matrix: O(N^3) time and
    N^2 float64 memory (2048 points: 32 MiB, about a second).  In object units; x100 for tables.
    """
    a = _points(points_a, "points_a")
    b = _points(points_b, "points_b")
    if len(a) != len(b):
        raise ValueError(f"EMD needs equally many points, got {len(a)} and {len(b)}")
    cost = cdist(a, b)
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].mean())


def _f_from_distances(d_pred: np.ndarray, d_gt: np.ndarray, threshold: float):
    precision = float(np.mean(d_pred < threshold))
    recall = float(np.mean(d_gt < threshold))
    f = 0.0 if precision + recall == 0.0 else 2.0 * precision * recall / (precision + recall)
    return f, precision, recall


def f_score(points_pred: np.ndarray, points_gt: np.ndarray, threshold: float) -> tuple[float, float, float]:
    """(F, precision, recall) at a distance ``threshold`` in object units.

    points_pred: (N, 3), points_gt: (M, 3), same frame.  precision = fraction of predicted points
    whose nearest ground-truth point is closer than ``threshold`` (strict ``<``); recall = the
    same from ground truth to prediction; F = 2PR / (P + R), and 0 when P = R = 0.
    """
    if not threshold > 0:
        raise ValueError("threshold must be > 0")
    pred = _points(points_pred, "points_pred")
    gt = _points(points_gt, "points_gt")
    return _f_from_distances(_nn_distances(pred, gt), _nn_distances(gt, pred), threshold)


def f_scores(
    points_pred: np.ndarray,
    points_gt: np.ndarray,
    volume_side: float = DEFAULT_VOLUME_SIDE,
    thresholds_pct=F_SCORE_THRESHOLDS_PCT,
) -> dict:
    """{threshold in % of ``volume_side``: F-score in [0, 1]} for each of ``thresholds_pct``.

    points_pred: (N, 3), points_gt: (M, 3), same frame.  ``volume_side`` (object units) defaults
    to the reconstruction cube's side ``2 * GRID_HALF_EXTENT``; the threshold for p percent is
    ``p / 100 * volume_side``.  The keys are the entries of ``thresholds_pct`` as given.
    """
    if not volume_side > 0:
        raise ValueError("volume_side must be > 0")
    pred = _points(points_pred, "points_pred")
    gt = _points(points_gt, "points_gt")
    d_pred, d_gt = _nn_distances(pred, gt), _nn_distances(gt, pred)
    return {pct: _f_from_distances(d_pred, d_gt, pct / 100.0 * volume_side)[0] for pct in thresholds_pct}


# --------------------------------------------------------------------------------------------
# voxelisation


def voxel_centres(resolution: int, half_extent: float) -> np.ndarray:
    """(resolution,) coordinates of the cell centres of ``resolution`` cells over [-h, h]."""
    size = 2.0 * half_extent / resolution
    return -half_extent + (np.arange(resolution) + 0.5) * size


def _edge_sign(ax, ay, bx, by, px, py):
    """Orientation of p against the directed edge a->b, exact-tie-free and order-consistent.

    Returns (sign in {-1, 0, 1}, edge function value).  The edge function
    ``(b - a) x (p - a)`` is always evaluated with the endpoints in lexicographic (x, y) order
    and negated for the other direction, so two triangles sharing an edge see bit-identical
    values with opposite signs.  An exact zero is resolved by moving p by the infinitesimal
    (eps, eps^2) ("simulation of simplicity"): the sign becomes -sign(by - ay), or sign(bx - ax)
    for a horizontal edge.  0 is returned only for a zero-length edge.
    """
    swap = (bx < ax) | ((bx == ax) & (by < ay))
    lx = np.where(swap, bx, ax)
    ly = np.where(swap, by, ay)
    hx = np.where(swap, ax, bx)
    hy = np.where(swap, ay, by)
    w = (hx - lx) * (py - ly) - (hy - ly) * (px - lx)
    tie = np.where(hy != ly, -np.sign(hy - ly), np.sign(hx - lx))
    sign = np.where(w != 0.0, np.sign(w), tie)
    flip = np.where(swap, -1.0, 1.0)
    return sign * flip, w * flip


def _parity_along_last_axis(tri: np.ndarray, resolution: int, half_extent: float) -> np.ndarray:
    """(res, res, res) bool [iu, iv, iw]: odd number of surface crossings below each cell centre.

    tri: (F, 3, 3) triangles with coordinates (u, v, w); rays run along +w through every
    (u, v) column of cell centres.  A ray meets a triangle when its (perturbed) column point lies
    inside the triangle's projection (all three edge signs of :func:`_edge_sign` equal), so a
    ray through a shared edge or vertex is counted exactly once per sheet of surface.  The
    crossing height is interpolated barycentrically; a crossing toggles every centre strictly
    above it, crossings below the grid toggle the whole column.
    """
    res = resolution
    centres = voxel_centres(res, half_extent)
    out_diff = np.zeros(res * res * (res + 1), dtype=np.uint8)
    if len(tri) == 0:
        return np.zeros((res, res, res), dtype=bool)

    u, v = tri[:, :, 0], tri[:, :, 1]
    # Columns whose centre lies in the closed bounding box of the projection (exact comparisons).
    iu0 = np.searchsorted(centres, u.min(axis=1), side="left")
    iu1 = np.searchsorted(centres, u.max(axis=1), side="right")
    iv0 = np.searchsorted(centres, v.min(axis=1), side="left")
    iv1 = np.searchsorted(centres, v.max(axis=1), side="right")
    nu = np.maximum(iu1 - iu0, 0)
    nv = np.maximum(iv1 - iv0, 0)
    counts = nu * nv
    keep = np.nonzero(counts)[0]
    if len(keep) == 0:
        return np.zeros((res, res, res), dtype=bool)
    cum = np.cumsum(counts[keep])
    # Split the kept triangles into chunks of at most about _MAX_CANDIDATES candidate columns.
    bounds = np.searchsorted(cum, np.arange(_MAX_CANDIDATES, cum[-1], _MAX_CANDIDATES), "right")
    keys = []
    for chunk in np.split(keep, bounds):
        if len(chunk) == 0:
            continue
        n = counts[chunk]
        t = np.repeat(chunk, n)
        start = np.cumsum(n) - n
        local = np.arange(len(t)) - np.repeat(start, n)
        width = nu[t]
        cu = iu0[t] + local % width
        cv = iv0[t] + local // width
        px, py = centres[cu], centres[cv]
        x0, y0, z0 = tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2]
        x1, y1, z1 = tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2]
        x2, y2, z2 = tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2]
        s01, w01 = _edge_sign(x0, y0, x1, y1, px, py)
        s12, w12 = _edge_sign(x1, y1, x2, y2, px, py)
        s20, w20 = _edge_sign(x2, y2, x0, y0, px, py)
        hit = (s01 == s12) & (s12 == s20) & (s01 != 0)
        if not hit.any():
            continue
        w01, w12, w20 = w01[hit], w12[hit], w20[hit]
        z0, z1, z2 = z0[hit], z1[hit], z2[hit]
        total = w01 + w12 + w20
        safe = np.where(total != 0.0, total, 1.0)
        z = np.where(total != 0.0, (w12 * z0 + w20 * z1 + w01 * z2) / safe, (z0 + z1 + z2) / 3.0)
        z = np.clip(z, np.minimum(np.minimum(z0, z1), z2), np.maximum(np.maximum(z0, z1), z2))
        first = np.searchsorted(centres, z, side="right")  # first centre strictly above z
        keys.append((cu[hit] * res + cv[hit]) * (res + 1) + first)
    if keys:
        key, count = np.unique(np.concatenate(keys), return_counts=True)
        out_diff[key[count % 2 == 1]] = 1
    toggles = out_diff.reshape(res, res, res + 1)
    return np.bitwise_xor.accumulate(toggles, axis=2)[:, :, :res].astype(bool)


def voxelize(
    vertices: np.ndarray,
    faces: np.ndarray,
    resolution: int = IOU_RESOLUTION,
    half_extent: float = IOU_HALF_EXTENT,
    robust: bool = True,
) -> np.ndarray:
    """(res, res, res) bool occupancy of the cell centres of a grid over [-h, h]^3, [ix, iy, iz].

    vertices: (V, 3) object frame, faces: (F, 3) int; cell (i, j, k) has its centre at
    ``voxel_centres(res, h)[[i, j, k]]``.  A centre is inside when a ray from it crosses the
    surface an odd number of times (scanline parity; exact for a closed mesh, whatever its face
    orientation, with rays through shared edges / vertices counted once: see
    :func:`_parity_along_last_axis`).  With ``robust`` (default) the parity is taken along x,
    y and z and a centre is inside when at least two of the three agree, which repairs most
    defects of non-watertight soups (a hole only misleads the rays that pass through it); with
    ``robust=False`` only z rays are cast (3x faster).  Parts of the mesh outside the box still
    count (a crossing below the grid toggles the whole column).
    """
    v, f = _mesh(vertices, faces)
    if resolution < 1:
        raise ValueError("resolution must be >= 1")
    if not half_extent > 0:
        raise ValueError("half_extent must be > 0")
    tri = v[f]
    if not robust:
        return _parity_along_last_axis(tri, resolution, half_extent)
    votes = np.zeros((resolution,) * 3, dtype=np.uint8)
    for ray_axis in (2, 0, 1):
        order = [a for a in (0, 1, 2) if a != ray_axis] + [ray_axis]
        parity = _parity_along_last_axis(tri[:, :, order], resolution, half_extent)
        votes += np.transpose(parity, np.argsort(order))
    return votes >= 2


def volume_iou(
    mesh_a_vf,
    mesh_b_vf,
    resolution: int = IOU_RESOLUTION,
    half_extent: float = IOU_HALF_EXTENT,
    robust: bool = True,
) -> float:
    """Intersection over union, in [0, 1], of the :func:`voxelize` occupancies of two meshes.

    mesh_a_vf, mesh_b_vf: ``(vertices (V, 3), faces (F, 3))`` pairs (or objects with
    ``.vertices`` and ``.faces``, e.g. ``trimesh.Trimesh``) in the same object frame.  Defaults:
    DISN's 110^3 cells over a 2.4-wide box.  Two empty occupancies give 1.0 (they are equal).
    """
    occ_a = voxelize(*_as_vf(mesh_a_vf), resolution, half_extent, robust)
    occ_b = voxelize(*_as_vf(mesh_b_vf), resolution, half_extent, robust)
    union = np.count_nonzero(occ_a | occ_b)
    if union == 0:
        return 1.0
    return float(np.count_nonzero(occ_a & occ_b) / union)


# --------------------------------------------------------------------------------------------
# all together


def evaluate_meshes(
    pred_vertices: np.ndarray,
    pred_faces: np.ndarray,
    gt_vertices: np.ndarray,
    gt_faces: np.ndarray,
    points: int = 2048,
    seed: int = 0,
    volume_side: float = DEFAULT_VOLUME_SIDE,
) -> dict:
    """The paper's metrics of a predicted mesh against the ground truth, both in the object frame.

    Both meshes get ``points`` area-uniform surface samples drawn with the same ``seed`` (so a
    mesh against itself scores CD = EMD = 0 exactly).  Returns::

        {"cd_x1000": Chamfer distance x1000, "emd_x100": mean matched distance x100,
         "iou_pct": voxel IoU (110^3 over [-1.2, 1.2]^3) in %,
         "fscore": {threshold % of volume_side: F in [0, 1]} for F_SCORE_THRESHOLDS_PCT}

    Raises ValueError when either mesh has no surface (e.g. an empty reconstruction).
    """
    pred_v, pred_f = _mesh(pred_vertices, pred_faces)
    gt_v, gt_f = _mesh(gt_vertices, gt_faces)
    pred_points = sample_surface(pred_v, pred_f, points, seed)
    gt_points = sample_surface(gt_v, gt_f, points, seed)
    return {
        "cd_x1000": 1000.0 * chamfer_distance(pred_points, gt_points),
        "emd_x100": 100.0 * earth_movers_distance(pred_points, gt_points),
        "iou_pct": 100.0 * volume_iou((pred_v, pred_f), (gt_v, gt_f)),
        "fscore": f_scores(pred_points, gt_points, volume_side),
    }
