"""Meshes: surface extraction from an SDF grid, clean-up and colouring (numpy only core).

Frames, units and the grid-to-object mapping are those of :mod:`disn_cli.conventions`; a mesh
lives in the object frame (right-handed, +Y up) with faces wound counter-clockwise seen from
outside, so face normals point out of the solid (the SDF is negative inside).

Dependencies: numpy, scipy, scikit-image and trimesh (only its PLY, GLB and STL exporters, which
need none of trimesh's optional packages: no embree, rtree or networkx).  Quadric simplification
uses the optional ``fast-simplification`` package.  The file formats and writers are in
:mod:`disn_cli.mesh_io` (re-exported here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from disn_cli import camera, mesh_io
from disn_cli import conventions as cv
from disn_cli.errors import MeshError, UsageError


@dataclass
class Mesh:
    """A triangle mesh in the object frame.

    vertices: (V, 3) float32; faces: (F, 3) int64 indices into vertices, counter-clockwise seen
    from outside; vertex_colors: (V, 4) uint8 RGBA or None.  Inputs are converted to these dtypes.
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_colors: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float32).reshape(-1, 3)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= len(self.vertices)):
            raise ValueError("mesh faces index vertices that do not exist")
        if self.vertex_colors is not None:
            colors = np.asarray(self.vertex_colors)
            if not np.issubdtype(colors.dtype, np.integer):
                raise ValueError(f"vertex_colors must be uint8 RGBA, got {colors.dtype}")
            if colors.shape != (len(self.vertices), 4):
                raise ValueError(f"vertex_colors must be (V, 4) = ({len(self.vertices)}, 4), got {colors.shape}")
            self.vertex_colors = np.ascontiguousarray(colors, dtype=np.uint8)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)


# --------------------------------------------------------------------------------------------
# Surface extraction


def extract_surface(sdf_grid: np.ndarray, level: float = 0.0) -> Mesh:
    """Closed, outward-oriented mesh of the ``level`` iso-surface of an SDF grid.

    ``sdf_grid`` is (n, n, n), indexed [ix, iy, iz], node (i, j, k) at
    ``conventions.grid_to_object([i, j, k], n)``; values are signed distances (any positive
    scale, e.g. the network's ``SDF_SCALE`` x sdf), negative inside.  The solid is
    ``{sdf < level}``; ``level`` > 0 grows it by ``level`` (in the grid's units).

    Cells far from the surface that an evaluator skipped must hold a *finite value of the right
    sign* (e.g. +/- a large number): only sign changes between neighbouring nodes make surface.
    For robustness, +inf and -inf are accepted (as outside / inside) and NaN is treated as
    outside (empty space); none of them may sit next to the surface, where the vertex position
    is interpolated from the two node values.

    The grid is padded with one layer of "outside" nodes before marching cubes, so a solid that
    touches or crosses the cube's boundary is capped there (the caps lie on the cube's faces):
    the mesh is always watertight.  Raises :class:`MeshError` when nothing is inside or nothing
    is outside at that level.
    """
    grid = np.asarray(sdf_grid)
    if grid.ndim != 3 or len(set(grid.shape)) != 1 or grid.shape[0] < 2:
        raise ValueError(f"sdf_grid must be (n, n, n) with n >= 2, got {grid.shape}")
    level = float(level)
    if not np.isfinite(level):
        raise UsageError(f"--level must be a finite number, got {level}")
    n = grid.shape[0]
    inside, all_finite, far = _inside_and_far_value(grid, level)
    lo, hi = _inside_box(inside, n, level)
    del inside
    padded = _padded_crop(grid, lo, hi, level, far, all_finite)
    verts, faces = _march(padded, level)
    del padded
    # Padded crop index -> grid index (caps land a hair outside [0, n - 1]: clamp onto the cube).
    index = np.clip(verts.astype(np.float64) - 1.0 + lo, 0.0, n - 1.0)
    vertices = cv.grid_to_object(index, n)
    faces = np.asarray(faces, dtype=np.int64)
    # The mesh is closed and encloses {sdf < level}: outward winding <=> positive volume.
    # (Checked at run time rather than trusting marching_cubes' gradient_direction naming.)
    if _signed_volume(vertices, faces) < 0:
        faces = faces[:, [0, 2, 1]]
    return Mesh(vertices.astype(np.float32), faces)


def _inside_and_far_value(grid: np.ndarray, level: float) -> tuple[np.ndarray, bool, float]:
    """(the inside nodes ``grid < level``, whether every value is finite, the far value of the
    padding); MeshError when nothing is inside or nothing is outside."""
    # two passes when every value is finite (min / max are then finite too: NaN and inf would
    # carry into them), the full checks otherwise; compared in the grid's own dtype, as the
    # masks below are (a float32 grid against 0.7 compares with float32(0.7))
    low, high = grid.min(), grid.max()
    low_value, high_value = float(low), float(high)
    inside = grid < level  # -inf counts as inside, NaN as neither
    all_finite = bool(np.isfinite(low_value) and np.isfinite(high_value))
    if all_finite:
        has_inside, has_outside = bool(low < level), bool(high > level)
        values = grid
    else:
        finite = np.isfinite(grid)
        values = grid[finite]
        has_inside = bool(inside.any())
        has_outside = bool((grid > level).any()) or bool(np.isnan(grid).any())
        if values.size:
            low_value, high_value = float(values.min()), float(values.max())
    if not has_inside or not has_outside:
        where = "outside" if not has_inside else "inside"
        raise MeshError(f"no surface at level {level:g}: the predicted field is all {where}; try another --level")

    # Far value: much larger than any deviation from `level` in the grid, so a cap (between a
    # padding node and an inside node) sits within ~1e-4 cell of the boundary node.
    spread = 1.0
    if values.size:
        spread = max(abs(high_value - level), abs(low_value - level), 1.0)
    return inside, all_finite, min(1e4 * spread, 1e30)


def _inside_box(inside: np.ndarray, n: int, level: float) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi): the box of grid nodes around the inside nodes, one node wider on each side.

    Only that box can hold triangles (every cell with an inside corner lies in it; the nodes
    outside it are all outside): marching cubes runs on that crop (same faces, vertices to
    float32 rounding; ~30 % less time at 256^3, a chair)."""
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for axis in range(3):
        rows = np.flatnonzero(inside.any(axis=tuple(a for a in range(3) if a != axis)))
        if rows.size == 0:  # nothing inside after all (can only be float rounding of the level)
            raise MeshError(f"no surface at level {level:g}: the predicted field is all outside; try another --level")
        lo[axis], hi[axis] = max(int(rows[0]) - 1, 0), min(int(rows[-1]) + 2, n)
    return lo, hi


def _padded_crop(
    grid: np.ndarray, lo: np.ndarray, hi: np.ndarray, level: float, far: float, all_finite: bool
) -> np.ndarray:
    """The crop ``grid[lo:hi]`` as float32, padded with one layer of outside nodes (``level +
    far``), NaN and +inf made outside and -inf inside, and nodes exactly at the level nudged
    outside."""
    crop = grid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    padded = np.full(tuple(int(x) + 2 for x in crop.shape), level + far, dtype=np.float32)
    padded[1:-1, 1:-1, 1:-1] = crop
    inner = padded[1:-1, 1:-1, 1:-1]
    if not all_finite:
        inner[np.isnan(inner) | (inner == np.inf)] = level + far
        inner[inner == -np.inf] = level - far
    # A node exactly at the level makes marching cubes emit coincident vertices and zero-area
    # faces; treat it as just outside (the solid is {sdf < level}), which moves the surface by
    # at most float32 rounding.
    on_level = inner == np.float32(level)
    if on_level.any():
        inner[on_level] = np.nextafter(np.float32(level), np.float32(np.inf))
    return padded


def _march(padded: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes on the padded crop: (vertices in padded-crop index units, faces);
    MeshError when it finds no surface."""
    from skimage.measure import marching_cubes

    try:
        verts, faces, _, _ = marching_cubes(padded, level)
    except RuntimeError as exc:  # "No surface found at the given iso value."
        raise MeshError(
            f"no surface at level {level:g}: the predicted field is all inside/outside; try another --level"
        ) from exc
    if len(faces) == 0:
        raise MeshError(
            f"no surface at level {level:g}: the predicted field is all inside/outside; try another --level"
        )
    return verts, faces


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume enclosed by a closed triangle mesh (positive when wound outward)."""
    v = np.asarray(vertices, dtype=np.float64)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    i, j, k = faces[:, 0], faces[:, 1], faces[:, 2]
    bx, by, bz, cx, cy, cz = x[j], y[j], z[j], x[k], y[k], z[k]
    # a . (b x c) per face, written out: 2.5x faster than np.cross on (F, 3) rows
    return float((x[i] * (by * cz - bz * cy) + y[i] * (bz * cx - bx * cz) + z[i] * (bx * cy - by * cx)).sum() / 6.0)


def signed_volume(mesh: Mesh) -> float:
    """Signed volume of a closed mesh in object units^3 (positive for outward winding)."""
    return _signed_volume(mesh.vertices, mesh.faces)


def is_watertight(mesh: Mesh) -> bool:
    """True when every edge is shared by exactly two faces, used once in each direction."""
    f = mesh.faces
    if len(f) == 0:
        return False
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = np.int64(len(mesh.vertices))
    fwd = directed[:, 0] * n + directed[:, 1]
    rev = directed[:, 1] * n + directed[:, 0]
    if len(np.unique(fwd)) != len(fwd):  # an edge used twice in the same direction
        return False
    return bool(np.isin(rev, fwd, assume_unique=True).all())


# --------------------------------------------------------------------------------------------
# Clean-up


def _compact(mesh: Mesh, keep_faces: np.ndarray) -> Mesh:
    """The mesh restricted to the faces selected by the boolean mask, unused vertices dropped."""
    faces = mesh.faces[keep_faces]
    used = np.zeros(len(mesh.vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used, dtype=np.int64) - 1
    colors = None if mesh.vertex_colors is None else mesh.vertex_colors[used]
    return Mesh(mesh.vertices[used], remap[faces], colors)


def face_components(mesh: Mesh) -> np.ndarray:
    """(F,) int labels of connected parts (faces sharing a vertex position are connected)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    # Vertices at the same position count as one (marching cubes output shares them already;
    # meshes from elsewhere may not).
    keys = np.ascontiguousarray(mesh.vertices).view(np.dtype((np.void, 12))).ravel()
    _, node = np.unique(keys, return_inverse=True)
    node = node.ravel()
    f = node[mesh.faces]
    n = int(node.max()) + 1 if len(node) else 0
    rows = np.concatenate([f[:, 0], f[:, 1]])
    cols = np.concatenate([f[:, 1], f[:, 2]])
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels[f[:, 0]]


def remove_small_components(mesh: Mesh, min_ratio: float = 0.3) -> Mesh:
    """Drop connected parts whose surface area is below ``min_ratio`` x the largest part's.

    DISN's official post-processing (floaters from the network are small, separate shells).
    ``min_ratio`` 0 keeps everything; 1 keeps only the largest part (and ties).
    """
    if not 0.0 <= min_ratio <= 1.0:
        raise UsageError(f"the component ratio must be within [0, 1], got {min_ratio}")
    if len(mesh.faces) == 0 or min_ratio == 0.0:
        return mesh
    labels = face_components(mesh)
    v = mesh.vertices.astype(np.float64)
    tri = v[mesh.faces]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    part_area = np.bincount(labels, weights=areas)
    keep_parts = part_area >= min_ratio * part_area.max()
    if keep_parts.all():
        return mesh
    return _compact(mesh, keep_parts[labels])


def simplify(mesh: Mesh, target_faces: int) -> Mesh:
    """Quadric-error decimation to about ``target_faces`` faces (fast-simplification package).

    Colours follow the nearest original vertex.  A watertight input stays watertight in
    practice (edge collapses keep the mesh closed); the result is not re-checked here
    (see :func:`is_watertight`).  A mesh already at or below the target is returned unchanged.
    Not thread-safe (fast-simplification keeps global state).
    """
    target_faces = int(target_faces)
    if target_faces < 4:
        raise UsageError(f"--faces must be at least 4, got {target_faces}")
    if len(mesh.faces) <= target_faces:
        return mesh
    try:
        import fast_simplification
    except ImportError:
        raise UsageError(
            "--faces needs the optional package fast-simplification: pip install 'disn[simplify]'"
        ) from None
    points, faces = fast_simplification.simplify(
        mesh.vertices.astype(np.float64), mesh.faces, target_count=target_faces
    )
    points = np.asarray(points, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    colors = None
    if mesh.vertex_colors is not None and len(points):
        from scipy.spatial import cKDTree

        _, nearest = cKDTree(mesh.vertices.astype(np.float64)).query(points)
        colors = mesh.vertex_colors[nearest]
    out = Mesh(points, faces, colors)
    if len(out.faces):
        out = _compact(out, np.ones(len(out.faces), dtype=bool))  # drop unused vertices
    return out


# --------------------------------------------------------------------------------------------
# Colour and scale


def color_from_image(mesh: Mesh, image_rgb: np.ndarray, K: np.ndarray, RT: np.ndarray) -> Mesh:
    """Vertex colours sampled from the input image through the camera (K, RT).

    ``image_rgb``: (H, W, 3) float in [0, 1] (uint8 and an extra alpha channel are accepted).
    Each vertex is projected with :func:`camera.project` (pixel centres at integer + 0.5) and the
    image is sampled bilinearly, clamped to the image border.  There is no occlusion test:
    hidden vertices take the colour of the pixel they project to, like DISN's local features.
    """
    image = np.asarray(image_rgb)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"image must be (H, W, 3), got {image.shape}")
    image = image[..., :3]
    image = image / 255.0 if image.dtype == np.uint8 else image.astype(np.float64)
    h, w = image.shape[:2]

    uv = camera.project(mesh.vertices.astype(np.float64), np.asarray(K), np.asarray(RT))
    uv = np.nan_to_num(uv, nan=0.0, posinf=0.0, neginf=0.0)
    x = np.clip(uv[:, 0] - 0.5, 0.0, w - 1.0)
    y = np.clip(uv[:, 1] - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), max(w - 2, 0))
    y0 = np.minimum(np.floor(y).astype(np.int64), max(h - 2, 0))
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    wx = (x - x0)[:, None]
    wy = (y - y0)[:, None]
    rgb = (
        image[y0, x0] * ((1 - wx) * (1 - wy))
        + image[y0, x1] * (wx * (1 - wy))
        + image[y1, x0] * ((1 - wx) * wy)
        + image[y1, x1] * (wx * wy)
    )
    colors = np.empty((len(mesh.vertices), 4), dtype=np.uint8)
    colors[:, :3] = np.rint(np.clip(rgb, 0.0, 1.0) * 255.0)
    colors[:, 3] = 255
    return Mesh(mesh.vertices, mesh.faces, colors)


def scaled(mesh: Mesh, scale: float) -> Mesh:
    """The mesh with its vertices multiplied by ``scale`` (> 0; keeps the winding)."""
    scale = float(scale)
    if not (np.isfinite(scale) and scale > 0):
        raise UsageError(f"--scale must be a positive number, got {scale}")
    with np.errstate(over="ignore"):
        vertices = mesh.vertices * np.float32(scale)
    extent = float(np.abs(vertices).max()) if mesh.n_vertices else 0.0  # as stored (float32)
    if not extent <= MAX_COORDINATE:
        raise UsageError(f"--scale {scale:g} puts vertices {extent:.3g} units out; at most {MAX_COORDINATE:g}")
    return Mesh(vertices, mesh.faces, mesh.vertex_colors)


# The writers and the exporter registry live in disn_cli/mesh_io.py; these names stay here for
# callers of disn_cli.mesh.
MAX_COORDINATE = mesh_io.MAX_COORDINATE
EXPORTERS = mesh_io.EXPORTERS
Exporter = mesh_io.Exporter
format_from_path = mesh_io.format_from_path
mesh_bytes = mesh_io.mesh_bytes
write_mesh_atomic = mesh_io.write_mesh_atomic
stage_mesh = mesh_io.stage_mesh
separate_coincident_vertices = mesh_io.separate_coincident_vertices
_output_error = mesh_io._output_error
_exporter = mesh_io._exporter
_rows = mesh_io._rows
_int_words = mesh_io._int_words
_float_words = mesh_io._float_words
_coordinate_decimals = mesh_io._coordinate_decimals
