"""models.data.importers: import-meshes and import-shapenet (+ 3D-R2N2 renderings) on real files.

The fake ShapeNet tree and its 3D-R2N2 renderings are built here in tmp_path: meshes from
trimesh.creation (and the odedstein cube of ../shared/data when present, read in place), views
rendered by models.render through camera.from_r2n2 on the RAW coordinates, as 3D-R2N2 did.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy import ndimage
from scipy.spatial import cKDTree

from disn_cli import camera
from disn_cli import conventions as cv
from models import data
from models.data import importers
from models.data.__main__ import main as data_main
from models.render import Lighting, Renderer

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
MESHES = SHARED / "meshes"
CAR = SHARED / "camera_convention" / "pixel2mesh_car_02958343_1a0bc9ab"

#: 3D-R2N2 metadata rows of the fake renderings (azimuth, elevation, in-plane, ratio, "25").
ROWS = [(30.0, 25.0, 0.0, 0.8, 25), (150.0, 20.0, 0.0, 0.7, 25), (260.0, 28.0, 0.0, 0.9, 25)]
BOX_EXTENTS = np.array([0.5, 0.7, 0.35])
BOX_OFFSET = np.array([0.04, -0.03, 0.02])
CYL_RADIUS, CYL_HALF, CYL_OFFSET = 0.18, 0.4, np.array([-0.03, 0.02, 0.05])


def _run(argv, capsys) -> tuple[int, str, str]:
    rc = data_main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def _alpha(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))[..., 3]


def _inside_fraction(points: np.ndarray, K, RT, alpha: np.ndarray, tolerance_px: int = 0) -> float:
    """Fraction of points projecting into the mask (grown by ``tolerance_px``).

    A tolerance of 1 px absorbs silhouette pixels whose 2 x 2 supersamples all missed a sliver of
    a face seen edge-on, while the surface point in that pixel is still there.
    """
    mask = alpha > 0
    if tolerance_px:
        mask = ndimage.binary_dilation(mask, iterations=tolerance_px)
    uv = camera.project(points, K, RT)
    px = np.floor(uv).astype(int)
    h, w = mask.shape
    ok = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    hit = np.zeros(len(points), bool)
    hit[ok] = mask[px[ok, 1], px[ok, 0]]
    return float(hit.mean())


def _hidden_entries(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.name.startswith(".")]


# ---------------------------------------------------------------------------------------------
# the fake ShapeNet v1 tree


def _raw_meshes() -> dict[tuple[str, str], tuple[trimesh.Trimesh, bool]]:
    """{(synset, model_id): (raw mesh in ShapeNet v1-like coordinates, has renderings)}."""
    box = trimesh.creation.box(extents=BOX_EXTENTS)
    box.apply_translation(BOX_OFFSET)
    cyl = trimesh.creation.cylinder(radius=CYL_RADIUS, height=2 * CYL_HALF, sections=48)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))  # axis X
    cyl.apply_translation(CYL_OFFSET)
    meshes = {
        ("03001627", "1a2b3c4d"): (box, True),
        ("02958343", "9f8e7d6c"): (cyl, True),
        ("02958343", "norender01"): (trimesh.creation.capsule(height=0.5, radius=0.15), False),
    }
    cube = MESHES / "odedstein" / "cube" / "cube.obj"
    if cube.is_file():  # a real file, read in place, written only into tmp_path
        real = trimesh.load(cube, force="mesh")
        real.apply_scale(0.22)
        real.apply_translation([-0.02, 0.05, 0.0])
        meshes[("03001627", "realcube")] = (real, True)
    return meshes


def _write_fake_r2n2(mesh: trimesh.Trimesh, folder: Path) -> None:
    folder.mkdir(parents=True)
    renderer = Renderer(mesh)
    for i, (az, el, inplane, ratio, _) in enumerate(ROWS):
        K, RT = camera.from_r2n2(az, el, inplane, ratio, image_size=cv.IMAGE_SIZE_PX, object_scale=1.0)
        images = renderer.render(K, RT, cv.IMAGE_SIZE_PX, Lighting.default())
        Image.fromarray(images["rgba"]).save(folder / f"{i:02d}.png")
    (folder / "rendering_metadata.txt").write_text("".join(" ".join(str(x) for x in row) + "\n" for row in ROWS))


@pytest.fixture(scope="module")
def shapenet(tmp_path_factory):
    root = tmp_path_factory.mktemp("shapenet")
    sn, r2n2, out = root / "ShapeNetCore.v1", root / "ShapeNetRendering", root / "data"
    meshes = _raw_meshes()
    for (synset, model_id), (mesh, rendered) in meshes.items():
        (sn / synset / model_id).mkdir(parents=True)
        mesh.export(sn / synset / model_id / "model.obj")
        if rendered:
            _write_fake_r2n2(mesh, r2n2 / synset / model_id / "rendering")
    (sn / "03001627" / "emptyfolder").mkdir()  # a model folder without a mesh: skipped
    # a v2-layout model with renderings: 3D-R2N2 cameras are for v1, so views get rendered
    v2 = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    (sn / "04379243" / "v2model" / "models").mkdir(parents=True)
    v2.export(sn / "04379243" / "v2model" / "models" / "model_normalized.obj")
    _write_fake_r2n2(v2, r2n2 / "04379243" / "v2model" / "rendering")
    return {"sn": sn, "r2n2": r2n2, "out": out, "meshes": meshes}


@pytest.fixture(scope="module")
def imported(shapenet):
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = data_main(
            [
                "import-shapenet",
                str(shapenet["sn"]),
                "--renderings",
                str(shapenet["r2n2"]),
                "--out",
                str(shapenet["out"]),
                "--views",
                "3",
                "--size",
                "64",
                "--jobs",
                "2",
            ]
        )
    return rc, err.getvalue()


def _shape_dir(out: Path, category: str, model_id: str) -> Path:
    return out / category / importers.shape_folder_name(model_id)


def test_shapenet_layout_and_splits(shapenet, imported):
    rc, err = imported
    assert rc == 0, err
    assert "emptyfolder" in err and "v1 coordinates" in err
    out, meshes = shapenet["out"], dict(shapenet["meshes"])
    meshes[("04379243", "v2model")] = (None, False)
    names = importers.synset_names()
    assert names["03001627"] == "chair" and names["02958343"] == "car"
    assert names["04379243"] == "table"
    ids = set()
    for (synset, model_id), (_, rendered) in meshes.items():
        shape_dir = _shape_dir(out, names[synset], model_id)
        for f in ("mesh.ply", "samples.npz", "eval.npz", "views.json"):
            assert (shape_dir / f).is_file(), shape_dir / f
        records = json.loads((shape_dir / "views.json").read_text())["views"]
        assert len(records) == 3
        for r in records:
            for key in (
                "azimuth_deg",
                "elevation_deg",
                "inplane_deg",
                "distance_ratio",
                "shift",
                "files",
                "image_size",
                "object_scale",
                "K",
                "RT",
            ):
                assert key in r
            for f in r["files"].values():
                assert (shape_dir / f).is_file()
            assert set(r["files"]) == {"rgba", "depth", "normal", "albedo"}
            assert r["image_size"] == (cv.IMAGE_SIZE_PX if rendered else 64)
            assert r.get("source") == ("r2n2" if rendered else None)
        ids.add(f"{names[synset]}/{shape_dir.name}")
    splits = json.loads((out / "splits.json").read_text())
    sets = {k: set(v) for k, v in splits.items()}
    assert set().union(*sets.values()) == ids
    assert sum(len(v) for v in splits.values()) == len(ids)  # disjoint
    for k, v in sets.items():
        for shape_id in v:
            assert importers.split_of_stem(shape_id.split("/")[1].rsplit("_", 1)[0]) == k
    meta = json.loads((out / "dataset.json").read_text())
    assert meta["source"] == "shapenet" and meta["import_counts_last_run"]["skipped"] == 1
    assert not _hidden_entries(out)


def test_shapenet_cameras_follow_the_normalised_mesh(shapenet, imported):
    out, names = shapenet["out"], importers.synset_names()
    checked = 0
    for (synset, model_id), (raw, rendered) in shapenet["meshes"].items():
        if not rendered:
            continue
        shape_dir = _shape_dir(out, names[synset], model_id)
        stored = trimesh.load(shape_dir / "mesh.ply", process=False)
        assert np.linalg.norm(stored.vertices, axis=1).max() == pytest.approx(1.0, abs=1e-6)
        centre, scale = cv.normalization(raw.vertices, raw.faces)
        # the stored mesh is the raw one normalised
        expected = (raw.vertices - centre) * scale
        assert cKDTree(expected).query(stored.vertices)[0].max() < 1e-5
        assert cKDTree(stored.vertices).query(expected)[0].max() < 1e-5
        surface = stored.sample(3000, return_index=False)
        records = json.loads((shape_dir / "views.json").read_text())["views"]
        for i, r in enumerate(records):
            K, RT = np.array(r["K"]), np.array(r["RT"])
            az, el, inplane, ratio, _ = ROWS[i]
            K_raw, RT_raw = camera.from_r2n2(az, el, inplane, ratio, object_scale=1.0)
            assert np.allclose(K, K_raw)
            # the same camera point for a raw point and its normalised image
            p_raw = raw.vertices
            assert np.allclose(
                camera.to_camera((p_raw - centre) * scale, RT), camera.to_camera(p_raw, RT_raw), atol=1e-6
            )
            # the stored parameters reproduce RT through from_r2n2
            _, RT_again = camera.from_r2n2(
                r["azimuth_deg"],
                r["elevation_deg"],
                r["inplane_deg"],
                r["distance_ratio"],
                image_size=r["image_size"],
                shift=np.array(r["shift"]),
                object_scale=r["object_scale"],
            )
            assert np.allclose(RT_again, RT, atol=1e-12)
            assert r["object_scale"] == pytest.approx(1.0 / scale)
            alpha = _alpha(shape_dir / r["files"]["rgba"])
            assert _inside_fraction(surface, K, RT, alpha, tolerance_px=1) >= 0.99
            # vertices are the silhouette's corners: a sharp one can be 2 px from any sample hit
            assert _inside_fraction(stored.vertices, K, RT, alpha, tolerance_px=2) >= 0.99
            assert _inside_fraction(surface, K, RT, alpha) >= 0.95
            # the raw camera applied to the normalised mesh (the frame mistake) does not fit
            assert _inside_fraction(surface, K, RT_raw, alpha, tolerance_px=1) < 0.9
            assert r["mask_iou"] >= 0.95
            checked += 1
    assert checked >= 6


def test_shapenet_sdf_signs_match_containment(shapenet, imported):
    out = shapenet["out"]
    # the box: axis-aligned in both frames, containment is analytic
    box_dir = _shape_dir(out, "chair", "1a2b3c4d")
    stored = trimesh.load(box_dir / "mesh.ply", process=False)
    lo, hi = stored.bounds
    samples = np.load(box_dir / "samples.npz")
    pts, sdf = samples["points"].astype(np.float64), samples["sdf"]
    far = np.abs(sdf) > 1e-3
    inside = np.all((pts > lo) & (pts < hi), axis=1)
    assert np.mean((sdf[far] < 0) == inside[far]) >= 0.999
    ev = np.load(box_dir / "eval.npz")
    inside = np.all((ev["occupancy_points"] > lo) & (ev["occupancy_points"] < hi), axis=1)
    assert np.mean(ev["occupancy"] == inside) >= 0.999
    assert 0.01 < ev["occupancy"].mean() < 0.5
    # the cylinder: analytic in the raw frame, p_raw = p / scale + centre
    raw = shapenet["meshes"][("02958343", "9f8e7d6c")][0]
    centre, scale = cv.normalization(raw.vertices, raw.faces)
    samples = np.load(_shape_dir(out, "car", "9f8e7d6c") / "samples.npz")
    p = samples["points"] / scale + centre - CYL_OFFSET
    sdf = samples["sdf"]
    inscribed = CYL_RADIUS * np.cos(np.pi / 48)  # the 48-gon lies between the two circles
    radial = np.hypot(p[:, 1], p[:, 2])
    sure_in = (np.abs(p[:, 0]) < CYL_HALF) & (radial < inscribed)
    sure_out = (np.abs(p[:, 0]) > CYL_HALF) | (radial > CYL_RADIUS)
    far = np.abs(sdf) > 2e-3
    assert np.mean(sdf[far & sure_in] < 0) >= 0.999
    assert np.mean(sdf[far & sure_out] > 0) >= 0.999
    assert (far & sure_in).sum() > 1000 and (far & sure_out).sum() > 1000


def test_shapenet_rerun_skips_done_shapes(shapenet, imported, capsys):
    rc, out, err = _run(
        [
            "import-shapenet",
            str(shapenet["sn"]),
            "--renderings",
            str(shapenet["r2n2"]),
            "--out",
            str(shapenet["out"]),
            "--views",
            "3",
            "--size",
            "64",
            "--categories",
            "chair",
            "02958343",
        ],
        capsys,
    )
    assert rc == 0
    n = len(shapenet["meshes"])
    assert f"imported 0, already present {n}, skipped 1, failed 0" in out
    assert "emptyfolder" in err


@pytest.mark.skipif(not (CAR / "model.xyz").is_file(), reason="shared car data absent")
def test_normalised_camera_on_real_r2n2_views():
    """The original 3D-R2N2 car views: raw points -> any normalisation -> same pixels."""
    pts = np.loadtxt(CAR / "model.xyz")[:, :3]
    centre, scale = pts.mean(axis=0) + [0.01, -0.02, 0.03], 1.0 / np.linalg.norm(pts, axis=1).max()
    p_norm = (pts - centre) * scale
    rows = camera.read_r2n2_metadata(CAR / "rendering" / "rendering_metadata.txt")
    fractions = []
    for i, (az, el, inplane, ratio) in enumerate(rows[:6]):
        K, RT_raw = camera.from_r2n2(az, el, inplane, ratio, object_scale=1.0)
        RT = importers.normalised_camera(RT_raw, centre, scale)
        alpha = _alpha(CAR / "rendering" / f"{i:02d}.png")
        fractions.append(_inside_fraction(p_norm, K, RT, alpha))
    assert min(fractions) >= 0.99


# ---------------------------------------------------------------------------------------------
# import-meshes


@pytest.mark.skipif(not MESHES.is_dir(), reason="../shared/data/meshes absent")
def test_import_real_meshes(tmp_path, capsys):
    y_up, z_up = tmp_path / "in_y" / "furniture", tmp_path / "in_z" / "airplane"
    out = tmp_path / "out"
    y_up.mkdir(parents=True)
    z_up.mkdir(parents=True)
    # links, not copies: the files are read in place
    for src in (MESHES / "odedstein" / "cube" / "cube.obj", MESHES / "polyhaven_cc0" / "painted_wooden_stool_1k.gltf"):
        (y_up / src.name).symlink_to(src)
    (z_up / "airplane.ply").symlink_to(MESHES / "pyvista" / "airplane.ply")
    common = ["--out", str(out), "--views", "2", "--size", "64"]
    rc, text, err = _run(["import-meshes", str(y_up.parent), *common], capsys)
    assert rc == 0, err
    assert "imported 2, already present 0, skipped 0, failed 0" in text
    assert "furniture/cube_" in text and "watertight SDF" in text  # seams merged: closed cube
    rc, text, err = _run(["import-meshes", str(z_up.parent), *common, "--up", "z"], capsys)
    assert rc == 0, err
    print(text)  # per-shape timings, visible with -s
    dirs = sorted(out.glob("*/*/views.json"))
    assert len(dirs) == 3
    for views_file in dirs:
        shape_dir = views_file.parent
        mesh = trimesh.load(shape_dir / "mesh.ply", process=False)
        radius = np.linalg.norm(mesh.vertices, axis=1)
        assert radius.max() == pytest.approx(1.0, abs=1e-6)
        assert len(mesh.visual.face_colors) == len(mesh.faces)
        records = json.loads(views_file.read_text())["views"]
        assert len(records) == 2 and records[0]["image_size"] == 64
        assert _alpha(shape_dir / records[0]["files"]["rgba"]).any()
        for f in ("samples.npz", "eval.npz"):
            assert (shape_dir / f).is_file()
    plane = trimesh.load(next(out.glob("airplane/airplane_*/mesh.ply")), process=False)
    assert np.argmin(plane.extents) == 1  # Z-up input rotated: the plane is flat along Y
    splits = json.loads((out / "splits.json").read_text())
    assert sum(len(v) for v in splits.values()) == 3
    assert not _hidden_entries(out)


def test_broken_meshes_are_skipped(tmp_path, capsys):
    bad = tmp_path / "in" / "bad"
    bad.mkdir(parents=True)
    (bad / "garbage.obj").write_bytes(b"this is not a mesh\n\x00\x01\x02 garbage\n")
    (bad / "empty.ply").write_bytes(b"")
    (bad / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 1 0 0\nf 1 2 3\nf 1 2 4\n")
    (bad / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    trimesh.creation.box(extents=(1.0, 0.5, 0.3)).export(bad / "good box.stl")
    out = tmp_path / "out"
    rc, text, err = _run(
        ["import-meshes", str(tmp_path / "in"), "--out", str(out), "--views", "1", "--size", "48"], capsys
    )
    assert rc == 0
    assert "imported 1, already present 0, skipped 4, failed 0" in text
    for name in ("garbage.obj", "empty.ply", "flat.obj", "nan.obj"):
        lines = [line for line in err.splitlines() if name in line]
        assert len(lines) == 1 and lines[0].startswith("skipped "), err
    assert [p.name for p in (out / "bad").iterdir()] == [importers.shape_folder_name("good_box")]
    assert not _hidden_entries(out)
    # only bad input: nothing to train on -> non-zero exit status
    (bad / "good box.stl").unlink()
    rc, text, err = _run(
        ["import-meshes", str(bad), "--out", str(tmp_path / "out2"), "--views", "1", "--size", "48"], capsys
    )
    assert rc == 1 and "skipped 4" in text
    assert not [p for p in (tmp_path / "out2").iterdir() if p.is_dir()]


# ---------------------------------------------------------------------------------------------
# units


def test_ids_are_sanitised_unique_and_split_by_crc32(tmp_path):
    root = tmp_path / "meshes"
    files = [
        root / "chairs" / "My Chair (v2).obj",
        root / "chairs" / "a" / "x.obj",
        root / "chairs" / "b" / "x.obj",
        root / "tables" / "x.ply",
    ]
    ids = importers.assign_shape_ids(files, root, None)
    assert ids[0].startswith("chairs/My_Chair_v2_")
    assert ids[1].split("/")[0] == "a" and ids[2].split("/")[0] == "b"  # parent folder names
    same = importers.assign_shape_ids(files[1:3], root, "chair")  # one category: collision
    assert same[0] != same[1] and all(s.startswith("chair/") for s in same)
    assert len(set(importers.assign_shape_ids(files, root, "all"))) == len(files)
    pair = importers.assign_shape_ids([root / "c" / "arm.obj", root / "c" / "arm.gltf"], root, None)
    assert [s.rsplit("_", 1)[0] for s in pair] == ["c/arm_obj", "c/arm_gltf"]
    for shape_id in ids:
        folder = shape_id.split("/")[1]
        stem, number = folder.rsplit("_", 1)
        assert len(number) == 5 and int(number) == importers.shape_number(stem)
        assert data.split_of(int(number)) == importers.split_of_stem(stem)
    counts = {"train": 0, "val": 0, "test": 0}
    for i in range(2000):
        counts[importers.split_of_stem(f"model{i}")] += 1
    assert 0.75 < counts["train"] / 2000 < 0.85 and 0.07 < counts["test"] / 2000 < 0.13


def test_texture_and_vertex_colours_become_face_colours(tmp_path):
    # two separate triangles, one in the red half of the texture and one in the blue half
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float)
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    uv = np.array([[0.1, 0.2], [0.3, 0.2], [0.1, 0.8], [0.7, 0.2], [0.9, 0.2], [0.7, 0.8]])
    texture = np.zeros((8, 8, 3), np.uint8)
    texture[:, :4] = (255, 0, 0)
    texture[:, 4:] = (0, 0, 255)
    material = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(texture), diffuse=[255, 255, 255, 255])
    mesh = trimesh.Trimesh(
        vertices, faces, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, material=material)
    )
    mesh.export(tmp_path / "tex.glb")
    colors = importers.load_mesh(tmp_path / "tex.glb").visual.face_colors
    assert colors[0, :3].tolist() == [255, 0, 0] and colors[1, :3].tolist() == [0, 0, 255]
    # vertex colours (PLY): averaged per face; none at all: neutral grey
    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([10, 200, 30, 255], (len(box.vertices), 1))
    box.export(tmp_path / "vc.ply")
    vc = importers.load_mesh(tmp_path / "vc.ply").visual.face_colors
    assert (vc[:, :3] == [10, 200, 30]).all()
    trimesh.creation.box().export(tmp_path / "plain.off")
    plain = importers.load_mesh(tmp_path / "plain.off").visual.face_colors
    assert (plain == importers.NEUTRAL_GREY).all()


def test_z_up_rotation_and_sdf_method(tmp_path):
    tall_in_z = trimesh.creation.box(extents=(0.2, 0.3, 1.0))
    tall_in_z.export(tmp_path / "tall.stl")
    mesh = importers.load_mesh(tmp_path / "tall.stl", up="z")
    assert np.argmax(mesh.extents) == 1
    normed, centre, scale, method = importers.normalise(mesh)
    assert method == "watertight" and normed.volume > 0
    assert np.linalg.norm(normed.vertices, axis=1).max() == pytest.approx(1.0)
    # inward-wound closed mesh: flipped; an open mesh or two bodies: soup
    inward = trimesh.creation.box()
    inward.invert()
    assert importers.normalise(inward)[0].volume > 0
    open_box = trimesh.creation.box()
    open_box.update_faces(np.arange(10))
    assert importers.normalise(open_box)[3] == "soup"
    two = trimesh.util.concatenate([trimesh.creation.box(), trimesh.creation.box().apply_translation([0.5, 0, 0])])
    assert importers.normalise(two)[3] == "soup"
