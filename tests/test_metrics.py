"""Known-answer tests of disn_cli.metrics (CD, EMD, F-score, voxelisation, IoU)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from disn_cli import metrics as M
from disn_cli.conventions import GRID_HALF_EXTENT

# --------------------------------------------------------------------------------------------
# helpers


def _rng(seed=0):
    return np.random.default_rng(seed)


def _box(extents, centre=(0.0, 0.0, 0.0)):
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation(centre)
    return mesh


def _fibonacci_directions(n):
    """(n, 3) unit vectors spread evenly over the sphere."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5**0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _random_directions(n, seed):
    d = _rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _grid_points(res, half):
    c = M.voxel_centres(res, half)
    return np.stack(np.meshgrid(c, c, c, indexing="ij"), axis=-1)  # (res, res, res, 3)


def _convex_inside_mask(mesh, res, half, margin=1e-9):
    """Exact inside test of the centres for a convex mesh; also the mask of ambiguous centres."""
    p = _grid_points(res, half).reshape(-1, 3)
    normals = mesh.face_normals
    offsets = np.einsum("ij,ij->i", normals, mesh.triangles[:, 0])
    signed = p @ normals.T - offsets  # (P, F): < 0 inside every face plane
    worst = signed.max(axis=1)
    inside = (worst < 0).reshape((res,) * 3)
    ambiguous = (np.abs(worst) < margin).reshape((res,) * 3)
    return inside, ambiguous


def _lens_volume(radius, distance):
    """Volume of the intersection of two balls of the same radius whose centres are d apart."""
    r, d = radius, distance
    return np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12.0


# --------------------------------------------------------------------------------------------
# point-set metrics


def test_identical_point_sets_score_perfectly():
    p = _rng().uniform(-1, 1, size=(500, 3))
    assert M.chamfer_distance(p, p) == 0.0
    assert M.earth_movers_distance(p, p) == 0.0
    assert M.f_score(p, p, 1e-6) == (1.0, 1.0, 1.0)
    assert all(v == 1.0 for v in M.f_scores(p, p).values())


def test_single_points_shifted():
    d = np.array([0.3, -0.4, 1.2])  # |d| = 1.3
    a = np.zeros((1, 3))
    b = a + d
    assert M.chamfer_distance(a, b) == pytest.approx(2 * 1.69, rel=1e-12)
    assert M.earth_movers_distance(a, b) == pytest.approx(1.3, rel=1e-12)


def test_separated_lattice_shift_is_exact_for_cd_and_emd():
    # Spacing 1, shift 0.1: every point's nearest neighbour is its shifted twin, so
    # CD = 2 |d|^2 and (each matched cost >= the NN distance) EMD = |d|.
    g = np.arange(5.0)
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    d = np.array([0.06, -0.08, 0.0])  # |d| = 0.1
    q = _rng().permutation(p + d)
    assert M.chamfer_distance(p, q) == pytest.approx(2 * 0.01, rel=1e-9)
    assert M.earth_movers_distance(p, q) == pytest.approx(0.1, rel=1e-9)


def test_emd_of_any_translated_copy_is_the_shift_length():
    # Jensen: mean |a_i - b_s(i)| >= |mean(a) - mean(b)| = |d|, and the identity matching gives
    # |d|, so EMD(P, P + d) = |d| for ANY point set, however dense; CD is at most 2 |d|^2.
    p = _rng(1).uniform(-1, 1, size=(400, 3))
    d = np.array([0.05, 0.02, -0.03])
    q = _rng(2).permutation(p + d)
    assert M.earth_movers_distance(p, q) == pytest.approx(np.linalg.norm(d), rel=1e-9)
    assert M.chamfer_distance(p, q) <= 2 * d @ d + 1e-15
    assert M.chamfer_distance(p, q) < 2 * d @ d  # dense: some nearest neighbours are closer


def test_emd_permuted_copy_is_zero():
    p = _rng(3).normal(size=(777, 3))
    assert M.earth_movers_distance(p, _rng(4).permutation(p)) == 0.0
    assert M.chamfer_distance(p, _rng(4).permutation(p)) == 0.0


def test_emd_matches_brute_force_optimum():
    rng = _rng(5)
    for _ in range(5):
        a = rng.normal(size=(6, 3))
        b = rng.normal(size=(6, 3))
        cost = np.linalg.norm(a[:, None] - b[None], axis=-1)
        best = min(cost[np.arange(6), list(s)].mean() for s in itertools.permutations(range(6)))
        assert M.earth_movers_distance(a, b) == pytest.approx(best, rel=1e-12)


def test_emd_rejects_unequal_sizes_and_bad_shapes():
    with pytest.raises(ValueError):
        M.earth_movers_distance(np.zeros((3, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError):
        M.chamfer_distance(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError):
        M.chamfer_distance(np.zeros((0, 3)), np.zeros((3, 3)))


def test_concentric_spheres_same_directions_exact():
    # Same directions on both spheres: the nearest point is always radial, |r1 - r2| away.
    dirs = _fibonacci_directions(3000)
    a, b = 0.5 * dirs, 0.55 * dirs
    assert M.chamfer_distance(a, b) == pytest.approx(2 * 0.05**2, rel=1e-9)
    assert M.earth_movers_distance(a, b) == pytest.approx(0.05, rel=1e-9)


def test_concentric_spheres_independently_sampled():
    r1, r2, n = 0.5, 0.55, 20000
    a = r1 * _random_directions(n, 6)
    b = r2 * _random_directions(n, 7)
    cd = M.chamfer_distance(a, b)
    # Every distance is >= |r1 - r2|; the lateral gap adds about 4 r^2 / n per direction (~3 %).
    assert 2 * 0.05**2 < cd < 1.06 * 2 * 0.05**2
    assert M.f_score(a, b, 0.08) == (1.0, 1.0, 1.0)
    assert M.f_score(a, b, 0.0499) == (0.0, 0.0, 0.0)


def test_f_score_known_precision_and_recall():
    gt = _rng(8).uniform(-0.5, 0.5, size=(300, 3))
    pred = np.concatenate([gt, gt + 10.0])  # half the prediction is far away
    f, precision, recall = M.f_score(pred, gt, 0.01)
    assert precision == 0.5 and recall == 1.0
    assert f == pytest.approx(2 * 0.5 / 1.5)
    f, precision, recall = M.f_score(gt, pred, 0.01)  # roles swapped
    assert (precision, recall) == (1.0, 0.5)
    with pytest.raises(ValueError):
        M.f_score(gt, gt, 0.0)


def test_f_score_threshold_is_strict():
    a = np.zeros((1, 3))
    b = np.array([[0.25, 0.0, 0.0]])  # exactly representable distance
    assert M.f_score(a, b, 0.25) == (0.0, 0.0, 0.0)
    assert M.f_score(a, b, 0.2500001) == (1.0, 1.0, 1.0)


def test_f_scores_thresholds_scale_with_volume_side():
    assert M.F_SCORE_THRESHOLDS_PCT == (0.5, 1, 2, 5, 10, 20)
    assert M.DEFAULT_VOLUME_SIDE == 2 * GRID_HALF_EXTENT
    a = np.zeros((1, 3))
    b = np.array([[0.015, 0.0, 0.0]])
    # side 1: thresholds 0.005, 0.01, 0.02, ... -> matched from 2 % on.
    assert M.f_scores(a, b, volume_side=1.0) == {0.5: 0, 1: 0, 2: 1, 5: 1, 10: 1, 20: 1}
    # default side 2.1: thresholds 0.0105, 0.021, ... -> matched from 1 % on.
    assert M.f_scores(a, b) == {0.5: 0, 1: 1, 2: 1, 5: 1, 10: 1, 20: 1}
    assert list(M.f_scores(a, b)) == list(M.F_SCORE_THRESHOLDS_PCT)


# --------------------------------------------------------------------------------------------
# surface sampling


def test_sample_surface_deterministic_and_on_the_box():
    box = _box((1.0, 2.0, 3.0))
    p0 = M.sample_surface(box.vertices, box.faces, 6000, seed=0)
    assert p0.shape == (6000, 3) and p0.dtype == np.float64
    np.testing.assert_array_equal(p0, M.sample_surface(box.vertices, box.faces, 6000, seed=0))
    assert not np.array_equal(p0, M.sample_surface(box.vertices, box.faces, 6000, seed=1))
    half = np.array([0.5, 1.0, 1.5])
    ratio = np.abs(p0) / half
    # every point is on the surface: inside the box and on (at least) one face plane
    assert ratio.max() <= 1 + 1e-12
    np.testing.assert_allclose(ratio.max(axis=1), 1.0, atol=1e-12)
    # uniform by area: face pairs x, y, z have areas 6, 3, 2 (x2) out of 22
    on_face = np.argmax(ratio, axis=1)
    fraction = np.bincount(on_face, minlength=3) / len(p0)
    expected = np.array([6.0, 3.0, 2.0]) / 11.0
    sigma = np.sqrt(expected * (1 - expected) / len(p0))
    assert np.all(np.abs(fraction - expected) < 4 * sigma)


def test_sample_surface_uniform_within_a_triangle():
    # Uniform on the triangle (0,0), (1,0), (0,1): mean = centroid, P(x + y < t) = t^2.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    p = M.sample_surface(v, np.array([[0, 1, 2]]), 40000, seed=11)
    np.testing.assert_allclose(p.mean(axis=0), [1 / 3, 1 / 3, 0], atol=0.005)
    for t in (0.3, 0.5, 0.8):
        assert np.mean(p[:, 0] + p[:, 1] < t) == pytest.approx(t * t, abs=0.01)


def test_sample_surface_skips_degenerate_faces_and_rejects_empty():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], dtype=float)
    f = np.array([[0, 1, 3], [0, 1, 2]])  # the first face is degenerate (collinear)
    p = M.sample_surface(v, f, 2000, seed=3)
    assert np.all(p[:, 2] == 0) and np.all(p[:, 0] + p[:, 1] <= 1 + 1e-12)
    assert np.all(p >= -1e-15)
    with pytest.raises(ValueError):
        M.sample_surface(v, f[:1], 10, seed=0)


# --------------------------------------------------------------------------------------------
# voxelisation


@pytest.mark.parametrize("robust", [False, True])
def test_voxelize_grid_aligned_box_exact(robust):
    # res 120 over [-1.2, 1.2]: cells of 0.02, centres at odd multiples of 0.01, faces on cell
    # boundaries, so the occupancy is known exactly: x in [-0.1, 0.3] (20 cells), y in
    # [-0.6, 0.2] (40), z in [-0.3, 0.9] (60).
    box = _box((0.4, 0.8, 1.2), centre=(0.1, -0.2, 0.3))
    occ = M.voxelize(box.vertices, box.faces, 120, 1.2, robust=robust)
    c = M.voxel_centres(120, 1.2)
    expected = (
        ((c > -0.1) & (c < 0.3))[:, None, None]
        & ((c > -0.6) & (c < 0.2))[None, :, None]
        & ((c > -0.3) & (c < 0.9))[None, None, :]
    )
    assert occ.shape == (120, 120, 120) and occ.dtype == bool
    assert occ.sum() == 20 * 40 * 60
    np.testing.assert_array_equal(occ, expected)
    # face orientation does not matter (parity)
    np.testing.assert_array_equal(occ, M.voxelize(box.vertices, box.faces[:, ::-1], 120, 1.2, robust=robust))


def test_voxelize_volumes_at_default_resolution():
    cell = (2 * M.IOU_HALF_EXTENT / M.IOU_RESOLUTION) ** 3
    box = _box((1.0, 1.0, 1.0))
    assert M.voxelize(box.vertices, box.faces).sum() * cell == pytest.approx(1.0, rel=0.02)
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.8)
    volume = M.voxelize(sphere.vertices, sphere.faces).sum() * cell
    assert volume == pytest.approx(4 / 3 * np.pi * 0.8**3, rel=0.02)


@pytest.mark.parametrize("which", ["rotated_box", "sphere"])
def test_voxelize_convex_meshes_match_exact_inside_test(which):
    if which == "rotated_box":
        mesh = _box((1.1, 0.7, 0.9))
        mesh.apply_transform(trimesh.transformations.random_rotation_matrix(_rng(9).random(3)))
        mesh.apply_translation((0.1, -0.05, 0.2))
    else:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.7)
        mesh.apply_translation((0.13, 0.07, -0.21))
    res, half = 48, 1.0
    inside, ambiguous = _convex_inside_mask(mesh, res, half)
    for robust in (False, True):
        occ = M.voxelize(mesh.vertices, mesh.faces, res, half, robust=robust)
        assert np.array_equal(occ[~ambiguous], inside[~ambiguous])


def test_voxelize_rays_through_shared_vertices_and_edges_count_once():
    # A box [-1, 1]^3 subdivided twice has vertices at multiples of 0.5 and a diagonal edge in
    # every 0.5-square.  At res 4 over [-2, 2] the columns at +-0.5 pass exactly through shared
    # vertices; at res 8 the columns at +-0.25, +-0.75 pass exactly through shared diagonal
    # edges.  A double-counted crossing would flip the parity of whole columns.
    box = _box((2.0, 2.0, 2.0)).subdivide().subdivide()
    assert np.isin(box.vertices, [-1.0, -0.5, 0.0, 0.5, 1.0]).all()
    for res, per_axis in ((4, 2), (8, 4)):
        c = M.voxel_centres(res, 2.0)
        inner = np.abs(c) < 1
        expected = inner[:, None, None] & inner[None, :, None] & inner[None, None, :]
        for robust in (False, True):
            occ = M.voxelize(box.vertices, box.faces, res, 2.0, robust=robust)
            assert occ.sum() == per_axis**3
            np.testing.assert_array_equal(occ, expected)


def _octahedron(radius, centre):
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = np.array([[i, j, k] for i in (0, 1) for j in (2, 3) for k in (4, 5)])
    return radius * v + np.asarray(centre, float), f


@pytest.mark.parametrize("robust", [False, True])
def test_voxelize_rays_through_apex_and_silhouette_vertices(robust):
    # res 5 over [-2.5, 2.5]: cell centres at the integers -2..2.
    # |x| + |y| + |z| <= 1.5: the three central rays pass through the apexes (4 faces meet
    # there) on every axis; inside centres: the origin and its 6 neighbours.
    v, f = _octahedron(1.5, (0, 0, 0))
    occ = M.voxelize(v, f, 5, 2.5, robust=robust)
    expected = np.zeros((5, 5, 5), bool)
    expected[2, 2, 2] = True
    for axis in range(3):
        for step in (-1, 1):
            index = [2, 2, 2]
            index[axis] += step
            expected[tuple(index)] = True
    np.testing.assert_array_equal(occ, expected)
    # |x| + |y| + |z - 0.5| <= 1: z rays also graze the silhouette vertices (+-1, 0, 0.5),
    # (0, +-1, 0.5), and x / y rays cross shared edges exactly; inside: (0, 0, 0), (0, 0, 1).
    v, f = _octahedron(1.0, (0, 0, 0.5))
    occ = M.voxelize(v, f, 5, 2.5, robust=robust)
    assert occ.sum() == 2 and occ[2, 2, 2] and occ[2, 2, 3]


def test_voxelize_hollow_box_and_open_soup():
    outer = _box((1.0, 1.0, 1.0))
    inner = _box((0.6, 0.6, 0.6))
    hollow = trimesh.util.concatenate([outer, inner])
    occ = M.voxelize(hollow.vertices, hollow.faces, 120, 1.2)
    assert occ.sum() == 50**3 - 30**3
    assert not occ[60, 60, 60] and occ[60, 60, 36]

    # Drop the two +z triangles: z rays now leak upwards, x and y rays are unaffected, and the
    # majority vote recovers the box exactly.
    top = outer.triangles_center[:, 2] > 0.49
    assert top.sum() == 2
    open_faces = outer.faces[~top]
    assert M.voxelize(outer.vertices, open_faces, 120, 1.2, robust=True).sum() == 50**3
    assert M.voxelize(outer.vertices, open_faces, 120, 1.2, robust=False).sum() > 50**3


def test_voxelize_torus_non_convex():
    torus = trimesh.creation.torus(major_radius=0.6, minor_radius=0.25)
    assert torus.is_watertight
    res, half = 110, 1.2
    occ = M.voxelize(torus.vertices, torus.faces, res, half)
    cell = (2 * half / res) ** 3
    assert occ.sum() * cell == pytest.approx(torus.volume, rel=0.02)
    c = M.voxel_centres(res, half)
    i0 = np.argmin(np.abs(c))  # centre nearest the origin: in the hole
    i_tube = np.argmin(np.abs(c - 0.6))  # centre nearest (0.6, 0, 0): in the tube
    assert not occ[i0, i0, i0] and occ[i_tube, i0, i0]


def test_voxelize_mesh_larger_than_the_grid_fills_it():
    box = _box((3.0, 3.0, 3.0))  # crossings all outside [-1.2, 1.2]^3
    assert M.voxelize(box.vertices, box.faces, 20, 1.2).all()
    far = _box((0.5, 0.5, 0.5), centre=(5.0, 0.0, 0.0))
    assert not M.voxelize(far.vertices, far.faces, 20, 1.2).any()
    assert not M.voxelize(np.zeros((0, 3)), np.zeros((0, 3), int), 20, 1.2).any()


# --------------------------------------------------------------------------------------------
# IoU


def test_volume_iou_identity_and_grid_aligned_offset_boxes():
    a = _box((1.0, 1.0, 1.0))
    assert M.volume_iou((a.vertices, a.faces), (a.vertices, a.faces)) == 1.0
    assert M.volume_iou(a, a) == 1.0  # trimesh objects accepted too
    b = _box((1.0, 1.0, 1.0), centre=(0.3, 0.2, 0.1))
    overlap = 0.7 * 0.8 * 0.9
    analytic = overlap / (2.0 - overlap)
    # Grid-aligned (cells of 0.02, all faces on cell boundaries): exact.
    assert M.volume_iou(a, b, resolution=120, half_extent=1.2) == pytest.approx(analytic, 1e-12)
    # DISN's default grid: close.
    assert M.volume_iou(a, b) == pytest.approx(analytic, rel=0.02)
    far = _box((1.0, 1.0, 1.0), centre=(0.0, 0.0, 1.5))
    assert M.volume_iou(a, far, resolution=120, half_extent=1.2) == 0.0


def test_volume_iou_offset_spheres_lens_formula():
    r, d = 0.6, 0.4
    s1 = trimesh.creation.icosphere(subdivisions=4, radius=r)
    s2 = trimesh.creation.icosphere(subdivisions=4, radius=r)
    s1.apply_translation((-d / 2, 0.0, 0.0))
    s2.apply_translation((-d / 2 + 0.6 * d, 0.8 * d, 0.0))  # |offset| = d, off-axis
    lens = _lens_volume(r, d)
    analytic = lens / (2 * 4 / 3 * np.pi * r**3 - lens)
    assert M.volume_iou(s1, s2) == pytest.approx(analytic, rel=0.02)


# --------------------------------------------------------------------------------------------
# evaluate_meshes


def test_evaluate_mesh_against_itself():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.8)
    out = M.evaluate_meshes(mesh.vertices, mesh.faces, mesh.vertices, mesh.faces, seed=4)
    assert set(out) == {"cd_x1000", "emd_x100", "iou_pct", "fscore"}
    assert out["cd_x1000"] == 0.0 and out["emd_x100"] == 0.0
    assert out["iou_pct"] == 100.0
    assert out["fscore"] == {pct: 1.0 for pct in M.F_SCORE_THRESHOLDS_PCT}
    # Different samples of the same surface are close but not identical (2048 points on a
    # sphere of area ~8: expected CD ~ 2 * area / (pi n) ~ 2.5e-3).
    p0 = M.sample_surface(mesh.vertices, mesh.faces, 2048, seed=0)
    p1 = M.sample_surface(mesh.vertices, mesh.faces, 2048, seed=1)
    assert 0 < 1000 * M.chamfer_distance(p0, p1) < 5.0


def test_evaluate_translated_mesh():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.8)
    t = np.array([0.02, 0.0, 0.0])
    out = M.evaluate_meshes(mesh.vertices + t, mesh.faces, mesh.vertices, mesh.faces, points=1024)
    # Same seed -> the samples are the same points translated: EMD = |t| exactly (see above).
    assert out["emd_x100"] == pytest.approx(2.0, rel=1e-9)
    assert 0 < out["cd_x1000"] <= 1000 * 2 * t @ t + 1e-12
    assert 85.0 < out["iou_pct"] < 100.0
    assert out["fscore"][0.5] < 1.0 and out["fscore"][5] == 1.0


def test_evaluate_rejects_empty_prediction():
    mesh = trimesh.creation.icosphere(subdivisions=1)
    with pytest.raises(ValueError):
        M.evaluate_meshes(np.zeros((0, 3)), np.zeros((0, 3), int), mesh.vertices, mesh.faces)
