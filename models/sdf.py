"""Signed distance of meshes and the training / evaluation samples stored per shape.

Frames and units: the object frame of :mod:`disn_cli.conventions` (unit sphere, inside < 0).

Two SDF methods, chosen by what the mesh is:
* ``watertight``: libigl's exact point-to-triangle distance, signed by the angle-weighted
  pseudonormal (exact for closed, consistently oriented meshes: the generator's output);
* ``soup``: the same distance signed by the generalised winding number (point-cloud-utils),
  which gets signs right on polygon soups such as ShapeNet's models.

Training samples, both schemes of DISN:
* ``bands`` (the public code, the default): points stratified into four SDF bands of 25 %
  each, [-0.1,-0.03), [-0.03,0), [0,0.03), [0.03,0.1).  It spends the samples where the
  surface detail is.  We add ``UNIFORM_FRACTION`` of uniform points in the reconstruction cube
  (a documented deviation): without far-field samples the learned field is unconstrained away
  from the surface and marching cubes finds phantom surfaces there.  They are stored after the
  band points (:func:`band_count`); training draws 1/9 of its points from them, or a share of
  its own (``models.train --uniform-share``).
* ``gaussian`` (the paper): surface points displaced by N(0, 0.1^2) noise per axis.
"""

from __future__ import annotations

import numpy as np
import trimesh

from disn_cli import conventions as cv

SDF_BANDS = ((-0.1, -0.03), (-0.03, 0.0), (0.0, 0.03), (0.03, 0.1))
BAND_POINTS = 32768
UNIFORM_FRACTION = 0.125
GAUSSIAN_SIGMA = 0.1


def signed_distance(mesh: trimesh.Trimesh, points: np.ndarray, method: str = "watertight") -> np.ndarray:
    """(N,) float32 signed distance of (N, 3) object-frame points; negative inside."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    if method == "watertight":
        import igl

        dist = igl.signed_distance(points, vertices, faces, sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)[0]
    elif method == "soup":
        import point_cloud_utils as pcu

        dist = pcu.signed_distance_to_mesh(points, vertices, faces.astype(np.int32))[0]
    else:
        raise ValueError(f"unknown SDF method {method!r}; use 'watertight' or 'soup'")
    return np.asarray(dist, dtype=np.float32)


def _near_surface_candidates(mesh, count, rng, sigmas=(0.005, 0.015, 0.04, 0.08)):
    surface, _ = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
    sigma = rng.choice(sigmas, size=(count, 1))
    return surface + rng.normal(size=(count, 3)) * sigma


def sample_bands(
    mesh: trimesh.Trimesh,
    rng: np.random.Generator,
    method: str = "watertight",
    points_per_shape: int = BAND_POINTS,
) -> tuple[np.ndarray, np.ndarray]:
    """DISN code's stratified samples plus uniform cube points.

    Returns points (N, 3) float32 and sdf (N,) float32, N = points_per_shape * (1 + UNIFORM_FRACTION);
    the first ``points_per_shape`` are the four bands (25 % each, drawn with replacement when a
    band is short of candidates; an empty band, e.g. the deep inside band of a thin-walled
    object, passes its share to the other bands on its side), the rest uniform in the cube.
    """
    per_band = points_per_shape // len(SDF_BANDS)
    candidates = _near_surface_candidates(mesh, points_per_shape * 3, rng)
    sdf = signed_distance(mesh, candidates, method)
    members = [np.flatnonzero((sdf >= low) & (sdf < high)) for low, high in SDF_BANDS]
    # thin objects have no point deeper than their half thickness: a band with no candidates
    # gives its quota to the bands on the same side of the surface (else to all the others)
    quota = np.full(len(SDF_BANDS), per_band)
    for i, idx in enumerate(members):
        if len(idx) == 0:
            same_side = [
                j
                for j in range(len(SDF_BANDS))
                if j != i and len(members[j]) and (SDF_BANDS[j][0] < 0) == (SDF_BANDS[i][0] < 0)
            ]
            receivers = same_side or [j for j in range(len(SDF_BANDS)) if len(members[j])]
            if not receivers:
                raise ValueError("no SDF samples near the surface (degenerate mesh?)")
            quota[i] = 0
            for k, j in enumerate(receivers):
                quota[j] += per_band // len(receivers) + (k < per_band % len(receivers))
    chosen_points, chosen_sdf = [], []
    for idx, count in zip(members, quota):
        if count == 0:
            continue
        pick = rng.choice(idx, count, replace=len(idx) < count)
        chosen_points.append(candidates[pick])
        chosen_sdf.append(sdf[pick])
    uniform = rng.uniform(-cv.GRID_HALF_EXTENT, cv.GRID_HALF_EXTENT, (int(points_per_shape * UNIFORM_FRACTION), 3))
    chosen_points.append(uniform)
    chosen_sdf.append(signed_distance(mesh, uniform, method))
    return (
        np.concatenate(chosen_points).astype(np.float32),
        np.concatenate(chosen_sdf).astype(np.float32),
    )


def band_count(samples) -> int | None:
    """How many of a stored samples.npz's points are band points (they come first, the uniform
    cube points of :func:`sample_bands` after them); None for another scheme.

    samples: the loaded npz (``points``, ``sdf``, ``scheme``).
    """
    if str(samples["scheme"]) != "bands":
        return None
    return int(round(len(samples["sdf"]) / (1.0 + UNIFORM_FRACTION)))


def sample_gaussian(
    mesh: trimesh.Trimesh, rng: np.random.Generator, method: str = "watertight", count: int = 2048
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's samples: surface points + N(0, 0.1^2) per axis.  (count, 3), (count,)."""
    surface, _ = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
    points = surface + rng.normal(scale=GAUSSIAN_SIGMA, size=surface.shape)
    return points.astype(np.float32), signed_distance(mesh, points, method)


SAMPLERS = {"bands": sample_bands, "gaussian": sample_gaussian}


def evaluation_targets(
    mesh: trimesh.Trimesh,
    rng: np.random.Generator,
    method: str = "watertight",
    surface_points: int = 16384,
    occupancy_points: int = 100000,
) -> dict[str, np.ndarray]:
    """What evaluation needs: surface points + normals, uniform occupancy points + labels.

    surface_points (S, 3) / surface_normals (S, 3) float32 on the mesh; occupancy_points (O, 3)
    float32 uniform in the reconstruction cube; occupancy (O,) bool, True inside.
    """
    pts, face_idx = trimesh.sample.sample_surface(mesh, surface_points, seed=int(rng.integers(2**31)))
    normals = mesh.face_normals[face_idx]
    occ_pts = rng.uniform(-cv.GRID_HALF_EXTENT, cv.GRID_HALF_EXTENT, (occupancy_points, 3))
    inside = signed_distance(mesh, occ_pts, method) < 0
    return {
        "surface_points": pts.astype(np.float32),
        "surface_normals": normals.astype(np.float32),
        "occupancy_points": occ_pts.astype(np.float32),
        "occupancy": inside,
    }
