"""Surface extraction, clean-up, colouring and export (disn_cli.mesh), on analytic SDF grids.

Real files and real exporters throughout; grids are built from the conventions' own mapping.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disn_cli import camera
from disn_cli import conventions as cv
from disn_cli import mesh as M
from disn_cli.errors import MeshError, OutputError, UsageError

REPO = Path(__file__).resolve().parents[1]
R = cv.GRID_HALF_EXTENT


# ----------------------------------------------------------------------------- analytic grids


def coords(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = cv.grid_axis(n)
    return np.meshgrid(a, a, a, indexing="ij")


def sphere_grid(n: int, radius: float = 0.6, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    x, y, z = coords(n)
    c = centre
    return (np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - radius).astype(np.float32)


def box_grid(n: int, half_extents) -> np.ndarray:
    x, y, z = coords(n)
    q = np.stack([np.abs(x), np.abs(y), np.abs(z)], axis=-1) - np.asarray(half_extents)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return (outside + np.minimum(q.max(axis=-1), 0.0)).astype(np.float32)


def torus_grid(n: int, major: float = 0.6, minor: float = 0.2) -> np.ndarray:
    x, y, z = coords(n)
    return (np.sqrt((np.sqrt(x**2 + z**2) - major) ** 2 + y**2) - minor).astype(np.float32)


def as_trimesh(m: M.Mesh) -> trimesh.Trimesh:
    return trimesh.Trimesh(m.vertices, m.faces, process=False)


@pytest.fixture(scope="module")
def sphere128() -> M.Mesh:
    return M.extract_surface(sphere_grid(128))


@pytest.fixture(scope="module")
def small_colored() -> M.Mesh:
    """A 32^3 sphere with colours that vary per vertex (every channel, alpha opaque)."""
    m = M.extract_surface(sphere_grid(32))
    v = m.vertices.astype(np.float64)
    colors = np.empty((len(v), 4), dtype=np.uint8)
    colors[:, :3] = np.rint((v / 0.6 * 0.5 + 0.5).clip(0, 1) * 255)
    colors[:, 3] = 255
    return M.Mesh(m.vertices, m.faces, colors)


# ----------------------------------------------------------------------------- extraction


@pytest.mark.parametrize("n", [64, 128])
def test_sphere_vertices_on_radius(n):
    m = M.extract_surface(sphere_grid(n))
    assert m.vertices.dtype == np.float32 and m.faces.dtype == np.int64
    assert m.vertex_colors is None
    r = np.linalg.norm(m.vertices.astype(np.float64), axis=1)
    assert np.abs(r - 0.6).max() < 0.1 * cv.grid_spacing(n)
    assert M.is_watertight(m) and as_trimesh(m).is_watertight
    assert as_trimesh(m).euler_number == 2


def test_sphere_area_volume_orientation(sphere128):
    m = sphere128
    tm = as_trimesh(m)
    assert tm.area == pytest.approx(4 * np.pi * 0.6**2, rel=0.01)
    volume = M.signed_volume(m)
    assert volume > 0
    assert volume == pytest.approx(4 / 3 * np.pi * 0.6**3, rel=0.01)
    assert tm.volume == pytest.approx(volume)
    # every face normal points away from the centre
    centroids = tm.triangles_center
    assert (np.einsum("ij,ij->i", tm.face_normals, centroids) > 0).all()


def test_grid_mapping_is_the_conventions_one():
    # an off-centre sphere lands where the conventions put it
    centre = (0.3, -0.2, 0.1)
    m = M.extract_surface(sphere_grid(96, radius=0.4, centre=centre))
    mid = (m.vertices.max(axis=0) + m.vertices.min(axis=0)) / 2
    np.testing.assert_allclose(mid, centre, atol=0.1 * cv.grid_spacing(96))


def test_sphere_poking_out_of_the_cube_is_closed():
    n = 64
    m = M.extract_surface(sphere_grid(n, radius=1.2))
    tm = as_trimesh(m)
    assert M.is_watertight(m) and tm.is_watertight and tm.euler_number == 2
    np.testing.assert_allclose(m.vertices.min(axis=0), [-R] * 3, atol=1e-6)
    np.testing.assert_allclose(m.vertices.max(axis=0), [R] * 3, atol=1e-6)
    # the solid is the sphere clipped by the cube: Monte-Carlo volume of that intersection
    rng = np.random.default_rng(0)
    p = rng.uniform(-R, R, (400_000, 3))
    expected = (2 * R) ** 3 * (np.linalg.norm(p, axis=1) < 1.2).mean()
    assert 0 < M.signed_volume(m) == pytest.approx(expected, rel=0.01)


def test_solid_filling_one_face_of_the_cube():
    # half space x < 0.2: the mesh is a closed box from x = -R to 0.2
    x, _, _ = coords(48)
    m = M.extract_surface((x - 0.2).astype(np.float32))
    assert M.is_watertight(m)
    assert M.signed_volume(m) == pytest.approx((0.2 + R) * (2 * R) ** 2, rel=1e-3)


def test_torus_has_genus_one():
    m = M.extract_surface(torus_grid(96))
    tm = as_trimesh(m)
    assert M.is_watertight(m) and tm.is_watertight
    assert tm.euler_number == 0
    assert M.signed_volume(m) == pytest.approx(2 * np.pi**2 * 0.6 * 0.2**2, rel=0.02)


def test_thin_plate_of_three_cells_survives():
    n = 128
    h = cv.grid_spacing(n)
    m = M.extract_surface(box_grid(n, (0.5, 1.5 * h, 0.5)))
    tm = as_trimesh(m)
    assert M.is_watertight(m) and tm.euler_number == 2
    assert len(np.unique(M.face_components(m))) == 1
    extent = m.vertices.max(axis=0) - m.vertices.min(axis=0)
    assert extent[1] == pytest.approx(3 * h, rel=0.05)
    assert M.signed_volume(m) == pytest.approx(3 * h * 1.0 * 1.0, rel=0.05)


def test_positive_level_grows_the_sphere():
    n = 96
    m = M.extract_surface(sphere_grid(n), level=0.1)
    r = np.linalg.norm(m.vertices.astype(np.float64), axis=1)
    assert np.abs(r - 0.7).max() < 0.1 * cv.grid_spacing(n)
    m = M.extract_surface(sphere_grid(n), level=-0.2)
    r = np.linalg.norm(m.vertices.astype(np.float64), axis=1)
    assert np.abs(r - 0.4).max() < 0.1 * cv.grid_spacing(n)


def test_non_finite_far_cells():
    n = 64
    sdf = sphere_grid(n)
    clean = M.extract_surface(sdf)
    unset = sdf.copy()
    unset[sdf > 0.2] = np.inf
    unset[sdf > 0.4] = np.nan
    unset[sdf < -0.2] = -np.inf
    m = M.extract_surface(unset)
    assert m.n_faces == clean.n_faces
    np.testing.assert_allclose(m.vertices, clean.vertices, atol=1e-6)
    # large finite values of the right sign work the same way
    far = np.where(np.abs(sdf) > 0.2, np.sign(sdf) * 1e20, sdf).astype(np.float32)
    np.testing.assert_allclose(M.extract_surface(far).vertices, clean.vertices, atol=1e-6)


def test_no_surface_is_a_mesh_error():
    sdf = sphere_grid(32)
    # every value is below level 2: all inside; above level -2: all outside
    with pytest.raises(MeshError, match="no surface at level 2: .*all inside.*--level") as e:
        M.extract_surface(sdf, level=2.0)
    assert e.value.exit_code == 6
    with pytest.raises(MeshError, match="no surface at level -2: .*all outside"):
        M.extract_surface(sdf, level=-2.0)
    with pytest.raises(MeshError, match="all outside"):
        M.extract_surface(np.full((8, 8, 8), np.nan, dtype=np.float32))
    # a level that float32 rounds onto the grid's minimum: nothing is below it in float32
    level_grid = np.full((4, 4, 4), 1.0, dtype=np.float32)
    level_grid[1:3, 1:3, 1:3] = np.float32(0.7)
    for grid in (level_grid, np.where(np.arange(64).reshape(4, 4, 4) == 0, np.nan, level_grid)):
        with pytest.raises(MeshError, match="all outside"):
            M.extract_surface(grid.astype(np.float32), level=0.7)
    with pytest.raises(ValueError):
        M.extract_surface(np.zeros((8, 8, 9), dtype=np.float32))


# ----------------------------------------------------------------------------- clean-up


def test_remove_small_components_drops_the_small_sphere():
    n = 96
    big = sphere_grid(n, radius=0.5, centre=(-0.35, 0.0, 0.0))
    small = sphere_grid(n, radius=0.15, centre=(0.65, 0.0, 0.0))
    m = M.extract_surface(np.minimum(big, small))
    assert len(np.unique(M.face_components(m))) == 2
    colors = np.zeros((m.n_vertices, 4), dtype=np.uint8)
    colors[:, 0] = np.arange(m.n_vertices) % 256
    m = M.Mesh(m.vertices, m.faces, colors)

    cleaned = M.remove_small_components(m)
    assert len(np.unique(M.face_components(cleaned))) == 1
    assert cleaned.vertices[:, 0].max() < 0.2
    assert M.is_watertight(cleaned)
    assert M.signed_volume(cleaned) == pytest.approx(4 / 3 * np.pi * 0.5**3, rel=0.01)
    # colours follow their vertices
    keep = m.vertices[:, 0] < 0.3
    np.testing.assert_array_equal(cleaned.vertex_colors, colors[keep])
    np.testing.assert_array_equal(cleaned.vertices, m.vertices[keep])

    assert M.remove_small_components(m, min_ratio=0.0).n_faces == m.n_faces
    assert M.remove_small_components(m, min_ratio=0.05).n_faces == m.n_faces


def test_face_components_merge_duplicated_vertices():
    # two triangles sharing an edge through duplicated vertices are one part
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    m = M.Mesh(np.array(v), np.array([[0, 1, 2], [3, 5, 4]]))
    assert len(np.unique(M.face_components(m))) == 1


def test_simplify_keeps_a_closed_sphere():
    pytest.importorskip("fast_simplification")
    m = M.extract_surface(sphere_grid(64))
    colors = np.full((m.n_vertices, 4), 255, dtype=np.uint8)
    colors[m.vertices[:, 1] > 0, :3] = (200, 10, 10)
    m = M.Mesh(m.vertices, m.faces, colors)
    s = M.simplify(m, 1000)
    assert 900 <= s.n_faces <= 1000
    assert M.is_watertight(s) and as_trimesh(s).euler_number == 2
    assert M.signed_volume(s) == pytest.approx(M.signed_volume(m), rel=0.02)
    assert s.vertex_colors.shape == (s.n_vertices, 4)
    top = s.vertices[:, 1] > 0.1
    assert (s.vertex_colors[top, :3] == (200, 10, 10)).all()
    assert M.simplify(m, m.n_faces + 10) is m
    with pytest.raises(UsageError):
        M.simplify(m, 0)


def test_simplify_without_the_package_says_how_to_install(monkeypatch):
    m = M.extract_surface(sphere_grid(16))
    monkeypatch.setitem(sys.modules, "fast_simplification", None)  # blocks the import
    with pytest.raises(UsageError, match=r"pip install 'disn\[simplify\]'"):
        M.simplify(m, 20)


# ----------------------------------------------------------------------------- colour, scale


def r2n2_front_camera():
    """Camera on +X looking at the origin (azimuth 0), seeing the object at VIEW_SCALE."""
    return camera.from_r2n2(0.0, 0.0, 0.0, 1.0, object_scale=cv.VIEW_SCALE)


def test_color_from_two_colour_image(sphere128):
    K, RT = r2n2_front_camera()
    w = h = cv.IMAGE_SIZE_PX
    image = np.zeros((h, w, 3))
    image[:, : w // 2] = (1.0, 0.0, 0.0)  # left half red
    image[:, w // 2 :] = (0.0, 0.0, 1.0)  # right half blue
    m = M.color_from_image(sphere128, image, K, RT)
    assert m.vertex_colors.dtype == np.uint8 and m.vertex_colors.shape == (m.n_vertices, 4)
    assert (m.vertex_colors[:, 3] == 255).all()
    v = m.vertices
    # seen from +X with +Y up, the image's right is the object's -Z
    visible = v[:, 0] > 0
    left = visible & (v[:, 2] > 0.05)
    right = visible & (v[:, 2] < -0.05)
    assert left.sum() > 100 and right.sum() > 100
    assert (m.vertex_colors[left] == (255, 0, 0, 255)).all()
    assert (m.vertex_colors[right] == (0, 0, 255, 255)).all()
    np.testing.assert_array_equal(m.vertices, sphere128.vertices)
    np.testing.assert_array_equal(m.faces, sphere128.faces)


def test_color_sampling_is_bilinear_at_pixel_centres(sphere128):
    K, RT = r2n2_front_camera()
    w, h = 137, 137
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    image = np.zeros((h, w, 3))
    image[..., 0] = (cols + 0.5) / w  # = u / W at pixel centres
    image[..., 1] = (rows + 0.5) / h  # = v / H
    m = M.color_from_image(sphere128, image, K, RT)
    uv = camera.project(sphere128.vertices.astype(np.float64), K, RT)
    expected = np.clip(uv, 0.5, w - 0.5) / w * 255
    assert np.abs(m.vertex_colors[:, :2] - expected).max() <= 0.51
    # +Y (up) is at the top of the image
    assert m.vertex_colors[np.argmax(m.vertices[:, 1]), 1] < m.vertex_colors[np.argmin(m.vertices[:, 1]), 1]
    # uint8 images work too, and points projecting outside are clamped to the border
    far = M.Mesh(np.array([[0, 0, 50.0], [0, 0, -50.0], [0, 0, 0]]), np.array([[0, 1, 2]]))
    img8 = np.zeros((4, 4, 3), dtype=np.uint8)
    img8[:, 0] = (10, 20, 30)
    img8[:, 3] = (40, 50, 60)
    c = M.color_from_image(far, img8, K, RT).vertex_colors
    assert tuple(c[0, :3]) == (10, 20, 30) and tuple(c[1, :3]) == (40, 50, 60)


def test_scaled(small_colored):
    s = M.scaled(small_colored, 2.5)
    np.testing.assert_allclose(s.vertices, small_colored.vertices * 2.5, rtol=1e-6)
    np.testing.assert_array_equal(s.faces, small_colored.faces)
    np.testing.assert_array_equal(s.vertex_colors, small_colored.vertex_colors)
    assert M.signed_volume(s) > 0
    for bad in (0.0, -1.0, float("nan"), 1e30):  # 1e30: coordinates past what the writers take
        with pytest.raises(UsageError):
            M.scaled(small_colored, bad)
    edge = M.Mesh(np.array([[0.22063753008842468, 0, 0], [0, 1e-3, 0], [0, 0, 1e-3]]), np.array([[0, 1, 2]]))
    try:  # float32 rounding of the scaled vertices could pass the check and fail the writer
        M.mesh_bytes(M.scaled(edge, 4532320442065506.0), "obj")
    except UsageError:
        pass
    huge = M.Mesh(np.array([[1e18, 1.0, 0.0], [0, 1, 0], [0, 0, 1]]), np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match="at most"):  # int64 fixed point would overflow
        M.mesh_bytes(huge, "obj")


def test_mesh_validates_indices():
    with pytest.raises(ValueError):
        M.Mesh(np.zeros((3, 3)), np.array([[0, 1, 3]]))


# ----------------------------------------------------------------------------- exporters


def load(path: Path, merge: bool = False) -> trimesh.Trimesh:
    return trimesh.load(path, process=merge, force="mesh")


@pytest.mark.parametrize("ext", sorted(M.EXPORTERS))
@pytest.mark.parametrize("colored", [True, False])
def test_exporters_round_trip(tmp_path, small_colored, ext, colored):
    m = small_colored if colored else M.Mesh(small_colored.vertices, small_colored.faces)
    exporter = M.EXPORTERS[ext]
    assert exporter.extension == ext
    path = tmp_path / f"mesh.{ext}"
    size = M.write_mesh_atomic(m, path)
    assert size == path.stat().st_size > 0
    assert path.read_bytes() == M.mesh_bytes(m, ext)
    # STL stores each triangle's corners separately: merge them back to compare
    loaded = load(path, merge=ext == "stl")
    assert len(loaded.vertices) == m.n_vertices
    assert len(loaded.faces) == m.n_faces
    np.testing.assert_allclose(loaded.bounds, as_trimesh(m).bounds, atol=1e-6)
    if ext != "stl":
        np.testing.assert_allclose(loaded.vertices, m.vertices, atol=1e-6)
        np.testing.assert_array_equal(loaded.faces, m.faces)
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(M.signed_volume(m), rel=1e-5)  # winding kept
    if colored and exporter.supports_color:
        assert loaded.visual.kind == "vertex"
        np.testing.assert_array_equal(loaded.visual.vertex_colors, m.vertex_colors)


def test_format_details(small_colored):
    ply = M.mesh_bytes(small_colored, "ply")
    header = ply[: ply.index(b"end_header")].decode()
    assert "format binary_little_endian 1.0" in header
    assert "property uchar red" in header and "property float x" in header

    glb = M.mesh_bytes(small_colored, "glb")
    assert glb[:4] == b"glTF" and struct.unpack("<I", glb[4:8])[0] == 2
    length = struct.unpack("<I", glb[12:16])[0]
    gltf = json.loads(glb[20 : 20 + length])
    attributes = gltf["meshes"][0]["primitives"][0]["attributes"]
    assert "COLOR_0" in attributes and "POSITION" in attributes
    color = gltf["accessors"][attributes["COLOR_0"]]
    assert color["type"] == "VEC4"

    stl = M.mesh_bytes(small_colored, "stl")
    assert len(stl) == 84 + 50 * small_colored.n_faces  # binary STL

    obj = M.mesh_bytes(small_colored, "obj").decode()
    first = next(line for line in obj.splitlines() if line.startswith("v "))
    assert len(first.split()) == 7  # v x y z r g b

    off = M.mesh_bytes(small_colored, "off").decode().splitlines()
    assert off[0] == "OFF"
    assert off[1] == f"{small_colored.n_vertices} {small_colored.n_faces} 0"


@pytest.mark.parametrize("scale", [1.0, 1e3, 1e-4])
def test_obj_numbers_are_exact_enough(scale):
    rng = np.random.default_rng(1)
    v = rng.uniform(-1, 1, (500, 3)) * scale
    v[0] = (0.0, -0.0, scale)
    v[1] = (-scale, 0.5 * scale, 1e-9 * scale)
    faces = rng.integers(0, len(v), (300, 3))
    faces[0] = (0, 1, 499)
    m = M.Mesh(v, faces)
    text = M.mesh_bytes(m, "obj").decode("ascii")
    verts = np.array([line.split()[1:] for line in text.splitlines() if line.startswith("v ")], dtype=float)
    fcs = np.array([line.split()[1:] for line in text.splitlines() if line.startswith("f ")], dtype=int)
    np.testing.assert_allclose(verts, m.vertices, rtol=0, atol=1e-7 * scale)
    np.testing.assert_array_equal(fcs - 1, m.faces)
    assert "-0.0 " not in text and "--" not in text


def _reference_fixed(x: float, decimals: int) -> str:
    q = int(np.rint(abs(x) * 10.0**decimals))
    return ("-" if x < 0 and q > 0 else "") + f"{q // 10**decimals}.{q % 10**decimals:0{decimals}d}"


def test_text_numbers_match_python_formatting():
    """The word-table formatter writes exactly what str() writes for integers of one to five
    base-1000 groups (the int32 and int64 paths), and for floats the fixed point of
    rint(|x| 10**d) (the writer's rounding, computed here digit by digit) for every decimals
    count d the OBJ writer uses, whole parts below and above 100 included."""
    rng = np.random.default_rng(7)
    for top in [0, 9, 999, 1000, 10**6, 2**31 - 1, 2**31 + 5, 10**13]:
        q = np.concatenate(
            [
                rng.integers(0, top + 1, 3000),
                [0, top],
                [min(top, 10**k) for k in range(14)],
                [min(top, 10**k - 1) for k in range(1, 14)],
            ]
        )
        assert M._rows(len(q), M._int_words(q, "\n")) == "".join(f"{v}\n" for v in q).encode()
    for decimals in range(1, 16):
        x = rng.normal(size=2000) * rng.choice([1e-6, 1e-2, 1.0, 50.0, 150.0, 1e4], 2000)
        x = np.concatenate([x[np.abs(x) * 10.0**decimals < 2**62], [0.0, -0.0, -1e-30, 99.5, -99.99999]])
        text = M._rows(len(x), M._float_words(x, decimals, " "))
        assert text == "".join(_reference_fixed(v, decimals) + " " for v in x).encode(), decimals


def test_format_from_path():
    assert M.format_from_path("out/chair.OBJ") == "obj"
    assert M.format_from_path(Path("a.b.glb")) == "glb"
    for bad in ("chair.xyz", "chair"):
        with pytest.raises(UsageError, match=r"\.obj, \.ply, \.glb, \.stl, \.off") as e:
            M.format_from_path(bad)
        assert e.value.exit_code == 2
    with pytest.raises(UsageError):
        M.mesh_bytes(M.Mesh(np.zeros((3, 3)), np.array([[0, 1, 2]])), "fbx")


# ----------------------------------------------------------------------------- atomic writes


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_write_refuses_existing_without_force(tmp_path, small_colored):
    path = tmp_path / "out.obj"
    path.write_bytes(b"old")
    with pytest.raises(OutputError, match="already exists; pass --force to overwrite") as e:
        M.write_mesh_atomic(small_colored, path)
    assert e.value.exit_code == 4
    assert str(e.value).startswith(str(path))
    assert path.read_bytes() == b"old"
    n = M.write_mesh_atomic(small_colored, path, force=True)
    assert path.read_bytes() == M.mesh_bytes(small_colored, "obj") and n == path.stat().st_size
    assert leftovers(tmp_path) == []
    # explicit format regardless of the extension; new files follow the umask
    other = tmp_path / "mesh.bin"
    M.write_mesh_atomic(small_colored, other, fmt="ply")
    assert other.read_bytes().startswith(b"ply\n")
    umask = os.umask(0)
    os.umask(umask)
    assert other.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.fixture
def registered(request):
    """Temporarily register exporters in the real registry (removed afterwards)."""
    added = []

    def add(ext, write):
        M.EXPORTERS[ext] = M.Exporter(ext, ext, False, write)
        added.append(ext)

    yield add
    for ext in added:
        M.EXPORTERS.pop(ext, None)


def test_no_temp_file_after_failures(tmp_path, small_colored, registered):
    def interrupted(mesh):
        raise KeyboardInterrupt

    def not_bytes(mesh):  # fails inside the write, after the temporary file exists
        return "text, not bytes"

    registered("boom", interrupted)
    registered("bad", not_bytes)
    existing = tmp_path / "keep.boom"
    existing.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        M.write_mesh_atomic(small_colored, existing, force=True)
    with pytest.raises(TypeError):
        M.write_mesh_atomic(small_colored, tmp_path / "new.bad")
    with pytest.raises(TypeError):
        M.write_mesh_atomic(small_colored, existing, fmt="bad", force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.boom"]
    assert existing.read_bytes() == b"old"


def test_file_size_limit_mid_write_gives_output_error_and_no_partial_file(tmp_path):
    # A real failure in the middle of writing: RLIMIT_FSIZE makes write() fail with EFBIG
    # (as a full disk fails with ENOSPC).  Runs in a child so the limit stays there.
    script = f"""
import resource, signal, sys
import numpy as np
from disn_cli import mesh as M
from disn_cli.errors import OutputError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
v = np.random.default_rng(0).uniform(-1, 1, (5000, 3))
m = M.Mesh(v, np.arange(15000).reshape(-1, 3) % 5000)
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
try:
    M.write_mesh_atomic(m, {str(tmp_path / "big.obj")!r})
except OutputError as e:
    print("OutputError:", e)
    sys.exit(0)
sys.exit(1)
"""
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONDONTWRITEBYTECODE="1")
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "big.obj: file too large" in done.stdout
    assert len(done.stdout.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_unwritable_destinations(tmp_path, small_colored):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="is not a directory"):
        M.write_mesh_atomic(small_colored, blocker / "out.obj")
    with pytest.raises(OutputError, match="does not exist"):
        M.write_mesh_atomic(small_colored, tmp_path / "missing" / "out.obj")
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        M.write_mesh_atomic(small_colored, tmp_path / "dir.obj", force=True)
    if os.geteuid() != 0:  # root ignores permission bits
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        try:
            with pytest.raises(OutputError, match="permission denied"):
                M.write_mesh_atomic(small_colored, locked / "out.obj")
            assert list(locked.iterdir()) == []
        finally:
            locked.chmod(0o700)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.obj", "file"]


@pytest.mark.parametrize("fmt", sorted(M.EXPORTERS))
def test_written_meshes_stay_watertight_when_a_loader_merges_vertices(tmp_path, fmt):
    """A box whose faces lie exactly on grid nodes: marching cubes puts several distinct vertices
    at (a float32 hair from) one position.  trimesh's default load (process=True) merges equal
    positions, which would pinch the surface there; the writers separate them first."""
    x = cv.grid_axis(33)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    sdf = (np.maximum(np.maximum(np.abs(X), np.abs(Y)), np.abs(Z)) - x[24]).astype(np.float32)
    mesh = M.extract_surface(sdf, 0.0)
    path = tmp_path / f"box.{fmt}"
    M.write_mesh_atomic(mesh, path)
    merged = trimesh.load(path, force="mesh")
    assert merged.is_watertight and merged.is_winding_consistent
    assert len(merged.vertices) == mesh.n_vertices
    assert abs(merged.volume - M.signed_volume(mesh)) < 1e-4 * abs(M.signed_volume(mesh))
