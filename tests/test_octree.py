"""Octree SDF evaluation against the dense reference, on analytic fields.

Grids use ``resolution`` cells per axis (``resolution + 1`` nodes).  Most tests run at 128 cells
with the default base of 32 (levels 32 -> 64 -> 128), so a coarse cell is 4 fine cells wide and
a part thinner than that can fall between the coarse samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from skimage.measure import marching_cubes

from disn_cli import conventions, octree
from disn_cli.octree import (
    DEFAULT_BASE_RESOLUTION,
    DEFAULT_SAFETY_FACTOR,
    OctreeStats,
    evaluate_dense,
    evaluate_grid,
    grid_nodes,
    level_resolutions,
    refinement_margin,
)

RES = 128
#: The base these tests reason about (32 cells: a coarse cell is 4 fine cells); the default is
#: coarser still (DEFAULT_BASE_RESOLUTION), test_default_base_keeps_every_part covers it.
BASE = 32
H = conventions.grid_spacing(grid_nodes(RES))  # fine node spacing, object units


def node(i: int) -> float:
    """Object coordinate of fine node i (any axis) of the RES grid."""
    return float(conventions.grid_axis(grid_nodes(RES))[i])


# ----------------------------------------------------------------------------- analytic fields
# All take (N, 3) float32 object-frame points and return (N,) float32, negative inside.


def sphere(centre=(0.0, 0.0, 0.0), radius=0.5):
    c = np.asarray(centre, dtype=np.float64)

    def f(p):
        return (np.linalg.norm(p - c, axis=1) - radius).astype(np.float32)

    return f


def box(centre, half_extents):
    c = np.asarray(centre, dtype=np.float64)
    b = np.asarray(half_extents, dtype=np.float64)

    def f(p):
        q = np.abs(p - c) - b
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return (outside + np.minimum(q.max(axis=1), 0.0)).astype(np.float32)

    return f


def torus(major=0.5, minor=0.15, tilt_deg=25.0):
    t = math.radians(tilt_deg)
    rot = np.array([[1, 0, 0], [0, math.cos(t), -math.sin(t)], [0, math.sin(t), math.cos(t)]])

    def f(p):
        q = p @ rot.T
        ring = np.hypot(q[:, 0], q[:, 2]) - major
        return (np.hypot(ring, q[:, 1]) - minor).astype(np.float32)

    return f


def capsule(a, b, radius):
    a = np.asarray(a, dtype=np.float64)
    ab = np.asarray(b, dtype=np.float64) - a

    def f(p):
        t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
        return (np.linalg.norm(p - a - t[:, None] * ab, axis=1) - radius).astype(np.float32)

    return f


def union(*fields):
    def f(p):
        return np.minimum.reduce([g(p) for g in fields]).astype(np.float32)

    return f


def scaled(field, k):
    def f(p):
        return (k * field(p)).astype(np.float32)

    return f


# A coarse (32-cell) cell centre: fine node 4 * 24 + 2 on every axis.
COARSE_CENTRE = (node(98), node(98), node(98))

SHAPES = {
    "sphere": sphere((0.03, -0.02, 0.01), 0.5),
    # 1.5 fine cells thick, centred half-way between two coarse node planes (y = 0 and 4 H):
    # every coarse sample is 1.25 H outside it.
    "thin_plate": box((0.0, 2 * H, 0.0), (0.6, 0.75 * H, 0.4)),
    "torus": torus(),
    # Radius 1.2 fine cells along x, through the middle of a square of coarse nodes: every
    # coarse sample is 1.6 H outside it.
    "thin_rod": capsule((-0.6, 2 * H, 2 * H), (0.6, 2 * H, 2 * H), 1.2 * H),
    "slanted_rod": capsule((-0.6, -0.5, -0.4), (0.55, 0.6, 0.45), 1.2 * H),
    # A big sphere and a tiny one (radius 0.8 fine cells) at the centre of a coarse cell.
    "big_and_tiny_sphere": union(sphere((-0.2, 0.0, 0.0), 0.45), sphere(COARSE_CENTRE, 0.8 * H)),
}
EXPECTED_COMPONENTS = {
    "sphere": 1,
    "thin_plate": 1,
    "torus": 1,
    "thin_rod": 1,
    "slanted_rod": 1,
    "big_and_tiny_sphere": 2,
}
THIN = ("thin_plate", "thin_rod", "slanted_rod", "big_and_tiny_sphere")


# ----------------------------------------------------------------------------- helpers


def mesh(grid: np.ndarray, level: float = 0.0):
    verts, faces, _, _ = marching_cubes(grid, level)
    return verts, faces


def components(verts: np.ndarray, faces: np.ndarray) -> int:
    n = len(verts)
    i = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    j = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    graph = coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    return connected_components(graph, directed=False)[0]


def volume(verts: np.ndarray, faces: np.ndarray, resolution: int = RES) -> float:
    """Enclosed volume in object units^3 (|signed volume|, divergence theorem)."""
    v = conventions.grid_to_object(verts, grid_nodes(resolution))[faces]
    return abs(float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()) / 6.0)


def assert_same_mesh(octree_grid, dense_grid, level=0.0):
    v1, f1 = mesh(octree_grid, level)
    v2, f2 = mesh(dense_grid, level)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(f1, f2)
    return v2, f2


class Recorder:
    """Wraps a field; records every batch it is called with."""

    def __init__(self, field):
        self.field = field
        self.batches: list[np.ndarray] = []

    def __call__(self, p):
        self.batches.append(p.copy())
        assert p.dtype == np.float32 and p.ndim == 2 and p.shape[1] == 3
        assert p.flags["C_CONTIGUOUS"]
        return self.field(p)

    @property
    def points(self) -> np.ndarray:
        return np.concatenate(self.batches)


@pytest.fixture(scope="module")
def dense_grids():
    return {name: evaluate_dense(f, RES)[0] for name, f in SHAPES.items()}


@pytest.fixture(scope="module")
def octree_grids():
    return {name: evaluate_grid(f, RES, BASE) for name, f in SHAPES.items()}


# ----------------------------------------------------------------------------- layout


def test_level_resolutions():
    assert level_resolutions(256, 32) == [32, 64, 128, 256]
    assert level_resolutions(128) == [16, 32, 64, 128]  # the default base
    assert level_resolutions(128, 32) == [32, 64, 128]
    assert level_resolutions(96, 32) == [48, 96]
    assert level_resolutions(40, 32) == [40]
    assert level_resolutions(16, 32) == [16]
    assert level_resolutions(32, 32) == [32]
    with pytest.raises(ValueError):
        level_resolutions(0)
    assert grid_nodes(256) == 257


def test_dense_layout_is_the_conventions_grid():
    f = sphere((0.1, -0.2, 0.3), 0.4)
    grid, stats = evaluate_dense(f, 20, batch_points=777)
    axis = conventions.grid_axis(21).astype(np.float32)
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
    expected = f(np.stack([x, y, z], axis=-1).reshape(-1, 3)).reshape(21, 21, 21)
    assert grid.shape == (21, 21, 21) and grid.dtype == np.float32
    np.testing.assert_array_equal(grid, expected)
    assert stats.evaluated_points == stats.dense_points == 21**3


def test_single_level_is_the_dense_grid():
    f = SHAPES["torus"]
    grid, stats = evaluate_grid(f, 32, base_resolution=32)
    np.testing.assert_array_equal(grid, evaluate_dense(f, 32)[0])
    assert stats.evaluated_points == 33**3 and len(stats.per_level) == 1
    assert stats.per_level[0]["refined_cells"] == 0


# ----------------------------------------------------------------------------- agreement


@pytest.mark.parametrize("name", list(SHAPES))
def test_octree_matches_dense(name, dense_grids, octree_grids):
    dense = dense_grids[name]
    grid, stats = octree_grids[name]
    assert grid.shape == (RES + 1,) * 3 and grid.dtype == np.float32
    assert grid.flags["C_CONTIGUOUS"]
    # Same sign at every node of the grid, not only near the surface.
    np.testing.assert_array_equal(grid > 0, dense > 0)
    # Exact values wherever the surface is close (nodes left out are >= (s - 1) * half a
    # level-64 diagonal from it).
    band = np.abs(dense) < (DEFAULT_SAFETY_FACTOR - 1.0) * math.sqrt(3) * H * 0.99
    np.testing.assert_array_equal(grid[band], dense[band])
    # Hence marching cubes returns the very same mesh.
    verts, faces = assert_same_mesh(grid, dense)
    assert components(verts, faces) == EXPECTED_COMPONENTS[name]
    # And far fewer evaluations.
    assert stats.evaluated_points * 5 <= stats.dense_points


def test_sphere_needs_ten_times_fewer_points(octree_grids, dense_grids):
    grid, stats = octree_grids["sphere"]
    assert stats.dense_points == 129**3
    assert stats.evaluated_points * 10 <= stats.dense_points
    verts, faces = mesh(grid)
    assert volume(verts, faces) == pytest.approx(4 / 3 * math.pi * 0.5**3, rel=0.01)


@pytest.mark.parametrize("name", THIN)
def test_thin_parts_between_coarse_samples_survive(name, dense_grids, octree_grids):
    dense = dense_grids[name]
    coarse = dense[::4, ::4, ::4]  # the 33^3 base grid: the samples the octree starts from
    if name in ("thin_plate", "thin_rod"):
        # No coarse sample is inside the thin part: a sign-change rule (MISE) never sees it.
        assert (coarse < 0).sum() == 0
    elif name == "big_and_tiny_sphere":
        # The tiny sphere sits at a coarse cell centre, away from all coarse samples.
        tiny = sphere(COARSE_CENTRE, 0.8 * H)
        axis = conventions.grid_axis(33).astype(np.float32)
        x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
        assert tiny(np.stack([x, y, z], -1).reshape(-1, 3)).min() > 2.5 * H
    verts, faces = mesh(octree_grids[name][0])
    dverts, dfaces = mesh(dense)
    assert components(verts, faces) == components(dverts, dfaces)
    assert volume(verts, faces) == pytest.approx(volume(dverts, dfaces), rel=1e-9)
    assert volume(verts, faces) > 0


@pytest.mark.parametrize("name", ["thin_plate", "thin_rod", "big_and_tiny_sphere"])
def test_sign_change_rule_alone_loses_them(name, dense_grids):
    """Why the margin: a vanishing safety factor leaves only the sign-change (MISE-like) rule."""
    grid, _ = evaluate_grid(SHAPES[name], RES, safety_factor=1e-9)
    dverts, dfaces = mesh(dense_grids[name])
    if (grid < 0).any():
        verts, faces = mesh(grid)
        assert components(verts, faces) < components(dverts, dfaces)
    assert not np.array_equal(grid > 0, dense_grids[name] > 0)


def test_random_unions_of_small_spheres():
    rng = np.random.default_rng(7)
    res = 64
    h = conventions.grid_spacing(grid_nodes(res))
    for _ in range(3):
        centres = rng.uniform(-0.9, 0.9, size=(25, 3))
        radii = rng.uniform(0.3 * h, 3.0 * h, size=25)
        f = union(*[sphere(c, r) for c, r in zip(centres, radii, strict=True)])
        grid, stats = evaluate_grid(f, res, base_resolution=8, bound="lipschitz")
        dense = evaluate_dense(f, res)[0]
        np.testing.assert_array_equal(grid > 0, dense > 0)
        if (dense < 0).any():
            assert_same_mesh(grid, dense)
        assert stats.evaluated_points < stats.dense_points


def test_non_power_of_two_resolution():
    f = SHAPES["thin_rod"]
    grid, stats = evaluate_grid(f, 96, BASE)
    assert [lv["level_resolution"] for lv in stats.per_level] == [48, 96]
    dense = evaluate_dense(f, 96)[0]
    np.testing.assert_array_equal(grid > 0, dense > 0)
    assert_same_mesh(grid, dense)


@pytest.mark.parametrize("level", [0.1, -0.05])
def test_nonzero_level(level):
    for f in (SHAPES["sphere"], SHAPES["torus"]):
        grid, _ = evaluate_grid(f, RES, level=level)
        dense = evaluate_dense(f, RES)[0]
        np.testing.assert_array_equal(grid > level, dense > level)
        assert_same_mesh(grid, dense, level)
    grid, _ = evaluate_grid(SHAPES["sphere"], RES, level=level)
    verts, faces = mesh(grid, level)
    radius = 0.5 + level  # the level set of an exact SDF is the offset surface
    assert volume(verts, faces) == pytest.approx(4 / 3 * math.pi * radius**3, rel=0.01)


# ----------------------------------------------------------------------------- not exact SDFs


@pytest.mark.parametrize("name", ["torus", "thin_plate", "big_and_tiny_sphere"])
def test_gentler_field_lipschitz_0_7(name, dense_grids):
    f = scaled(SHAPES[name], 0.7)
    grid, _ = evaluate_grid(f, RES)
    dense = evaluate_dense(f, RES)[0]
    np.testing.assert_array_equal(grid > 0, dense > 0)
    assert_same_mesh(grid, dense)


def test_steeper_field_lipschitz_1_6():
    """Documented behaviour past the safety factor (1.6 > 1.5).

    Surfaces the coarse samples see are still refined and come out identical; a part whose |sdf|
    exceeds the margin at every corner of a coarse cell (a tiny blob at a cell centre) is lost.
    A safety factor >= the Lipschitz constant restores the exact result.
    """
    steep_sphere = scaled(SHAPES["sphere"], 1.6)
    grid, _ = evaluate_grid(steep_sphere, RES, bound="lipschitz")
    assert_same_mesh(grid, evaluate_dense(steep_sphere, RES)[0])

    tiny = sphere(COARSE_CENTRE, 0.1 * H)  # found when 1.6 (hd - r) <= 1.5 hd: r >= hd / 16
    f = scaled(union(sphere((-0.2, 0.0, 0.0), 0.45), tiny), 1.6)
    dense = evaluate_dense(f, RES)[0]
    dverts, dfaces = mesh(dense)
    assert components(dverts, dfaces) == 2

    lossy, _ = evaluate_grid(f, RES, bound="lipschitz")
    differ = (lossy > 0) != (dense > 0)
    assert differ.sum() == 1  # the one node inside the tiny blob
    assert dense[differ].max() < 0
    assert components(*mesh(lossy)) == 1

    exact, _ = evaluate_grid(f, RES, bound="lipschitz", safety_factor=1.6)
    np.testing.assert_array_equal(exact > 0, dense > 0)
    assert_same_mesh(exact, dense)


# ----------------------------------------------------------------------------- calls and stats


def test_batches_are_bounded_and_points_never_repeat():
    rec = Recorder(SHAPES["thin_plate"])
    grid, stats = evaluate_grid(rec, RES, batch_points=4099)
    assert max(len(b) for b in rec.batches) <= 4099
    pts = rec.points
    assert len(pts) == stats.evaluated_points
    assert len(np.unique(pts, axis=0)) == len(pts)
    axis = conventions.grid_axis(grid_nodes(RES)).astype(np.float32)
    assert np.isin(pts, axis).all()  # every point is a node of the final grid
    idx = np.searchsorted(axis, pts)
    np.testing.assert_array_equal(grid[idx[:, 0], idx[:, 1], idx[:, 2]], rec.field(pts))

    rec_dense = Recorder(SHAPES["thin_plate"])
    evaluate_dense(rec_dense, 40, batch_points=1000)
    assert max(len(b) for b in rec_dense.batches) <= 1000
    assert sum(len(b) for b in rec_dense.batches) == 41**3


def test_stats_add_up():
    rec = Recorder(SHAPES["torus"])
    _, stats = evaluate_grid(rec, RES, BASE)
    assert isinstance(stats, OctreeStats)
    levels = stats.per_level
    assert [lv["level_resolution"] for lv in levels] == [32, 64, 128]
    assert [lv["nodes"] for lv in levels] == [33, 65, 129]
    assert sum(lv["evaluated"] for lv in levels) == stats.evaluated_points
    assert stats.evaluated_points == sum(len(b) for b in rec.batches)
    assert stats.dense_points == 129**3
    assert levels[0]["evaluated"] == 33**3
    assert levels[0]["candidate_cells"] == 32**3
    for coarse, fine in zip(levels[:-1], levels[1:], strict=True):
        assert 0 < coarse["refined_cells"] <= coarse["candidate_cells"]
        assert fine["candidate_cells"] == 8 * coarse["refined_cells"]
        assert fine["evaluated"] <= 19 * coarse["refined_cells"]  # 27 nodes less 8 reused
    assert levels[-1]["refined_cells"] == 0
    for lv in levels:
        assert lv["seconds"] >= lv["sdf_seconds"] >= 0
    assert 0 < stats.fraction < 1
    assert stats.bookkeeping_seconds <= stats.seconds


def test_refinement_margin():
    h = 2 * conventions.GRID_HALF_EXTENT / 32
    assert refinement_margin(32, 1.0) == pytest.approx(math.sqrt(3) / 2 * h)
    assert refinement_margin(64, 2.0) == pytest.approx(math.sqrt(3) / 2 * h)


def test_progress_reports_every_level():
    calls = []
    _, stats = evaluate_grid(
        SHAPES["sphere"], 64, base_resolution=16, batch_points=5000, progress=lambda *a: calls.append(a)
    )
    assert {c[1] for c in calls} == {3}
    for li, lv in enumerate(stats.per_level):
        mine = [c for c in calls if c[0] == li]
        done = [c[2] for c in mine]
        assert done == sorted(done) and done[-1] == lv["evaluated"]
        # the total grows only while surface tracing adds points, and ends at the level's count
        totals = [c[3] for c in mine]
        assert totals == sorted(totals) and totals[-1] == lv["evaluated"]


def test_wrong_output_size_and_bad_arguments():
    with pytest.raises(ValueError):
        evaluate_grid(lambda p: np.zeros(len(p) + 1, np.float32), 64)
    with pytest.raises(ValueError):
        evaluate_grid(SHAPES["sphere"], 64, batch_points=0)
    with pytest.raises(ValueError):
        evaluate_grid(SHAPES["sphere"], 64, safety_factor=0.0)
    with pytest.raises(ValueError):
        evaluate_dense(SHAPES["sphere"], 0)
    with pytest.raises(ValueError, match="base_resolution >= 8"):
        evaluate_grid(SHAPES["sphere"], 64, base_resolution=4)  # the local bound's floor
    evaluate_grid(SHAPES["sphere"], 64, base_resolution=4, bound="lipschitz")
    # (N, 1) outputs, as an ONNX model gives, are accepted.
    grid, _ = evaluate_grid(lambda p: SHAPES["sphere"](p)[:, None], 64)
    np.testing.assert_array_equal(grid > 0, evaluate_dense(SHAPES["sphere"], 64)[0] > 0)


def test_bookkeeping_runs_in_few_steps():
    """The work outside sdf_fn is vectorised per step, not per node: the dense coarsest level is
    one call and each finer level at most three (the refined cells' centres, the uncertain
    children's nodes, a surface-tracing round), in batches as full as the points allow.  Its
    time is measured by bench/bench_octree_fields.py (bookkeeping seconds), not here."""
    for name, field in SHAPES.items():
        rec = Recorder(field)
        _, stats = evaluate_grid(rec, RES)
        assert len(rec.batches) <= 1 + 3 * (len(stats.per_level) - 1), name


# ----------------------------------------------------------------------------- the two bounds


@pytest.mark.parametrize("name", list(SHAPES))
def test_lipschitz_bound_matches_dense(name, dense_grids):
    """bound='lipschitz' (the provable mode) on exact SDFs: same sign everywhere, same mesh."""
    grid, stats = evaluate_grid(SHAPES[name], RES, bound="lipschitz")
    np.testing.assert_array_equal(grid > 0, dense_grids[name] > 0)
    assert_same_mesh(grid, dense_grids[name])
    assert stats.evaluated_points * 5 <= stats.dense_points


@pytest.mark.parametrize("k", [0.05, 0.7, 1.6, 10.0])
def test_local_bound_does_not_depend_on_the_field_scale(k, octree_grids):
    """The local bound measures the slope, so any positive scale of a field gives the same
    evaluations and the same mesh (a global Lipschitz bound must be retuned for each)."""
    name = "big_and_tiny_sphere"
    grid, stats = evaluate_grid(scaled(SHAPES[name], k), RES, BASE)
    ref, ref_stats = octree_grids[name]
    assert stats.evaluated_points == ref_stats.evaluated_points
    np.testing.assert_array_equal(grid > 0, ref > 0)
    assert components(*mesh(grid)) == EXPECTED_COMPONENTS[name]


def test_local_bound_is_no_more_costly_than_lipschitz(octree_grids):
    for name in SHAPES:
        _, lipschitz = evaluate_grid(SHAPES[name], RES, BASE, bound="lipschitz")
        assert octree_grids[name][1].evaluated_points < lipschitz.evaluated_points


def test_local_bound_on_random_small_spheres():
    """Blobs of radius 0.3-3 fine cells scattered over a very coarse base (8 cells): the local
    bound keeps every blob of radius >= 1 fine cell; smaller ones may be lost (their few inside
    nodes), and it never invents inside nodes."""
    rng = np.random.default_rng(7)
    res = 64
    h = conventions.grid_spacing(grid_nodes(res))
    axis = conventions.grid_axis(grid_nodes(res)).astype(np.float32)
    pts = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    for _ in range(3):
        centres = rng.uniform(-0.9, 0.9, size=(25, 3))
        radii = rng.uniform(0.3 * h, 3.0 * h, size=25)
        f = union(*[sphere(c, r) for c, r in zip(centres, radii, strict=True)])
        grid, stats = evaluate_grid(f, res, base_resolution=8)
        dense = evaluate_dense(f, res)[0]
        lost = ((grid > 0) & (dense < 0)).reshape(-1)
        assert not ((grid < 0) & (dense > 0)).any()
        for c, r in zip(centres, radii, strict=True):
            mine = np.linalg.norm(pts - c, axis=1) < r
            if r >= h:
                assert not lost[mine].any()
        assert stats.evaluated_points < stats.dense_points


@pytest.mark.parametrize("name", list(SHAPES))
def test_default_base_keeps_every_part(name, dense_grids):
    """The default (coarser) base, with the local bound: the same signs and mesh as dense."""
    grid, stats = evaluate_grid(SHAPES[name], RES)
    assert stats.per_level[0]["level_resolution"] == DEFAULT_BASE_RESOLUTION < BASE
    np.testing.assert_array_equal(grid > 0, dense_grids[name] > 0)
    assert_same_mesh(grid, dense_grids[name])


def test_local_slope_of_a_linear_field_is_its_gradient_norm():
    from disn_cli.octree_cells import local_slope

    axis = conventions.grid_axis(33)
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
    g = np.array([0.3, -0.4, 1.2])
    field = (g[0] * x + g[1] * y + g[2] * z).astype(np.float32)
    slope = local_slope(field)
    assert slope.shape == (32**3,)
    np.testing.assert_allclose(slope, np.linalg.norm(g), rtol=1e-4)
    # a kink inside a cell (|x|) averages out there, but the neighbourhood maximum keeps 1
    np.testing.assert_allclose(local_slope(np.abs(x).astype(np.float32)), 1.0, rtol=1e-4)


# ----------------------------------------------------------------------------- certification


def _edge_samples(steps: int = 2001) -> np.ndarray:
    """Points along the 12 edges of the unit cube, (12 * steps, 3)."""
    t = np.linspace(0.0, 1.0, steps)
    out = []
    for axis in range(3):
        for u in (0.0, 1.0):
            for v in (0.0, 1.0):
                p = np.empty((steps, 3))
                p[:, axis] = t
                p[:, (axis + 1) % 3] = u
                p[:, (axis + 2) % 3] = v
                out.append(p)
    return np.concatenate(out)


def test_two_balls_cover_is_exact():
    """The closed-form test against brute force: balls of radii r_a, r_b (units of the edge) at
    corners (0,0,0) and (1,1,1) of the unit cube.  'Covered' must leave no sampled point of the
    cube outside both balls; 'not covered' must have an edge point outside both (the farthest
    points lie on edges), up to the sampling step."""
    rng = np.random.default_rng(5)
    edges = _edge_samples()
    inner = rng.uniform(0, 1, (20000, 3))
    points = np.concatenate([edges, inner])
    da = np.linalg.norm(points, axis=1)
    db = np.linalg.norm(points - 1.0, axis=1)
    ra = np.concatenate([rng.uniform(0, 2, 400), [np.sqrt(5) / 2 + 1e-4, np.sqrt(5) / 2 - 1e-4, 1.8, 0.3]])
    rb = np.concatenate([rng.uniform(0, 2, 400), [np.sqrt(5) / 2 + 1e-4, np.sqrt(5) / 2 - 1e-4, 0.3, 1.8]])
    covered = octree._two_balls_cover(ra.astype(np.float32), rb.astype(np.float32), np.float32(1.0))
    assert covered[-4] and not covered[-3]  # equal radii: the sqrt(5)/2 rule
    assert not octree._two_balls_cover(np.float32(np.nan), np.float32(2.0), np.float32(1.0))
    assert covered[-2] and covered[-1]  # one far corner (r > sqrt(3) - reach) lets the other be near
    n_covered = 0
    for a, b, c in zip(ra, rb, covered):
        if c:
            n_covered += 1
            assert ((da < a * (1 + 1e-5)) | (db < b * (1 + 1e-5))).all(), (a, b)
        else:
            step = 1e-3  # edge sampling: a point outside both balls is within ~step of a sample
            ea, eb = da[: len(edges)], db[: len(edges)]
            assert ((ea >= a - 2 * step) & (eb >= b - 2 * step)).any(), (a, b)
    assert 50 < n_covered < 390  # both outcomes well represented


#: Fields and bounds far below their slope.  The last two need the re-checks: the torus's
#: certified children of opposite signs share nodes (the sign set by one certification is wrong
#: for the other: without those nodes as tracing seeds, 116 sign-change ends stay interpolated);
#: the two spheres have cells whose corners all became exact for their neighbours with a sign
#: change, never refined (without the check that adds them to the candidates, 4 interpolated
#: ends).
LOW_BOUND_CASES = {
    **{
        f"{name}-{label}": (SHAPES[name], DEFAULT_BASE_RESOLUTION, kw)
        for name in SHAPES
        for label, kw in (
            ("lipschitz-0.3", dict(bound="lipschitz", safety_factor=0.3)),
            ("local-0.3", dict(safety_factor=0.3)),
            ("finest-0.2", dict(finest_safety_factor=0.2)),
        )
        if not (name in ("thin_plate", "thin_rod", "slanted_rod") and label != "finest-0.2")
    },  # lost whole
    "flat-torus-local-0.3": (torus(0.45, 0.1, 10.0), 16, dict(safety_factor=0.3)),
    "flat-torus-lipschitz-0.3": (torus(0.45, 0.1, 10.0), 16, dict(bound="lipschitz", safety_factor=0.3)),
    "two-spheres-lipschitz-0.2": (
        union(sphere((0.2, 0.1, 0.0), 0.2), sphere((-0.3, -0.1, 0.05), 0.25)),
        8,
        dict(bound="lipschitz", safety_factor=0.2),
    ),
}


@pytest.mark.parametrize("case", list(LOW_BOUND_CASES))
def test_sign_changes_have_exact_ends_when_the_bound_is_too_low(case):
    """With a bound far below the field's slope parts can be lost, but every edge along which
    the octree's grid changes sign must still have exact values at both ends (marching cubes
    interpolates its vertex there)."""
    field, base, kw = LOW_BOUND_CASES[case]
    grid, _ = evaluate_grid(field, RES, base, **kw)
    dense = evaluate_dense(field, RES)[0]
    inside = grid < 0
    assert inside.any() and not inside.all()
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        change = inside[tuple(lo)] != inside[tuple(hi)]
        for part in (tuple(lo), tuple(hi)):
            np.testing.assert_array_equal(grid[part][change], dense[part][change])


def test_a_level_with_no_candidates_refines_nothing_after_it():
    """When no cell of a level is refined, the next levels have nothing to do (and no slope
    array of the level before is carried over: its size would not match the next level's)."""

    def field(p):
        return (np.linalg.norm(p, axis=1) + 0.03).astype(np.float32)  # no surface; refined near 0

    _, stats = evaluate_grid(field, RES, DEFAULT_BASE_RESOLUTION, safety_factor=1.5)
    refined = [lv["refined_cells"] for lv in stats.per_level]
    assert refined[0] > 0 and refined[1] > 0 and refined[2] == 0 and len(refined) == 4


def test_diagonals_cover_pairs_opposite_corners():
    """Corner 7 - i is the corner opposite corner i in the octree's corner order, and two
    opposite corners beyond sqrt(5)/2 h cover the cell where two adjacent ones do not."""
    nodes = 5
    off = octree._offsets(nodes, (0, 1))
    diagonal = (nodes + 1) * nodes + 1  # offset of corner (1, 1, 1)
    assert all(off[i] + off[7 - i] == diagonal for i in range(8))
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8)]
    g = np.full((len(pairs), 8), 0.01, dtype=np.float32)
    for row, (i, j) in enumerate(pairs):
        g[row, [i, j]] = 1.2  # beyond sqrt(5)/2, below sqrt(3): a pair covers only if opposite
    covered = octree._diagonals_cover(g, np.ones(len(pairs), dtype=np.float32))
    assert covered.tolist() == [i + j == 7 for i, j in pairs]
