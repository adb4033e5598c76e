"""The data pipeline: generated layout, camera/renderer/conventions agreement, exact SDFs,
splits, atomic and resumable generation."""

import json
import os
import shutil

import numpy as np
import pytest
import trimesh
from PIL import Image

from disn_cli import camera
from models import data, sdf
from models.data import generate, split_of, view_camera
from models.data.__main__ import main as data_main
from models.shapes import CATEGORIES, make_shape
from tests.fixtures_data import TINY_CATEGORIES, tiny_dataset  # noqa: F401


def _silhouette(mesh, K, RT, size, supersample=4):
    """Independent rasteriser: every projected triangle scan-filled (skimage.draw.polygon fills
    the pixels whose centres lie inside) at ``supersample`` x, averaged to coverage per pixel."""
    from skimage.draw import polygon

    n = size * supersample
    # skimage indexes pixel centres at integers; ours are at +0.5
    uv = camera.project(np.asarray(mesh.vertices), K, RT) * supersample - 0.5
    img = np.zeros((n, n), np.float32)
    for tri in uv[np.asarray(mesh.faces)]:
        rr, cc = polygon(tri[:, 1], tri[:, 0], shape=(n, n))
        img[rr, cc] = 1.0
    return img.reshape(size, supersample, size, supersample).mean(axis=(1, 3))


def test_layout_and_splits(tiny_dataset):  # noqa: F811
    meta = json.loads((tiny_dataset / "dataset.json").read_text())
    # seeds 0-9: chairs 4 and 8 are sleds, tables 1 and 3 pedestals (held out); 9 test, 8 val
    assert meta["counts"] == {"train": 13, "val": 1, "test": 2, "heldout": 4}
    splits = json.loads((tiny_dataset / "splits.json").read_text())
    assert list(splits) == ["train", "val", "test", "heldout"]
    all_ids = [s for ids in splits.values() for s in ids]
    assert len(all_ids) == len(set(all_ids)) == 20
    assert sorted(splits["heldout"]) == [
        "chair/chair_00004",
        "chair/chair_00008",
        "table/table_00001",
        "table/table_00003",
    ]
    for sid in splits["test"]:
        assert split_of(int(sid.rsplit("_", 1)[1])) == "test"
    families = json.loads((tiny_dataset / "families.json").read_text())
    assert sorted(families) == sorted(all_ids)
    assert families["chair/chair_00004"] == make_shape("chair", 4).metadata["variant"] == "sled/slats_v"
    shape = tiny_dataset / splits["train"][0]
    for f in (
        "mesh.ply",
        "samples.npz",
        "eval.npz",
        "views.json",
        "views/00.png",
        "views/00_depth.png",
        "views/00_normal.png",
        "views/00_albedo.png",
    ):
        assert (shape / f).is_file(), f
    assert not list(tiny_dataset.glob("*/.*tmp*"))
    assert {p.name for p in tiny_dataset.iterdir() if p.is_dir()} == set(TINY_CATEGORIES)


def test_rendered_alpha_matches_projected_silhouette(tiny_dataset):  # noqa: F811
    """Renderer, stored camera and conventions agree.

    At the stored 137 px, thin legs are 1-3 px wide and the renderer's 2x2 samples per pixel
    limit any comparison, so the stored alpha is held to a soft IoU >= 0.93 (and one pixel of
    misalignment must score worse); the same renderer and stored camera at 4x the resolution
    (K scaled) must reach a hard IoU >= 0.98 with the independently rasterised silhouette.
    """
    from models.render import Renderer

    for shape in sorted(tiny_dataset.glob("*/*/views.json"))[:6]:
        mesh = trimesh.load(shape.parent / "mesh.ply", process=False)
        renderer = Renderer(mesh)
        for record in json.loads(shape.read_text())["views"]:
            K, RT, size = np.array(record["K"]), np.array(record["RT"]), record["image_size"]
            assert np.allclose(RT, view_camera(record, size)[1])
            alpha = np.asarray(Image.open(shape.parent / record["files"]["rgba"]))[..., 3] / 255.0
            sil = _silhouette(mesh, K, RT, size)
            soft = np.minimum(alpha, sil).sum() / np.maximum(alpha, sil).sum()
            assert soft >= 0.93, (shape, soft)
            shifted = np.roll(sil, 1, axis=1)
            assert np.minimum(alpha, shifted).sum() / np.maximum(alpha, shifted).sum() < soft
            K4 = K.copy()
            K4[:2] *= 4
            big = renderer.render(K4, RT, size * 4)["rgba"][..., 3] > 102  # >= 2 of 4 samples
            big_sil = _silhouette(mesh, K4, RT, size * 4, supersample=2) > 0.4  # same as alpha > 127
            iou = (big & big_sil).sum() / (big | big_sil).sum()
            assert iou >= 0.98, (shape, iou)
            border = np.concatenate([alpha[0], alpha[-1], alpha[:, 0], alpha[:, -1]]) > 0
            assert not border.any(), "object touches the border"


def test_depth_unprojects_onto_the_surface(tiny_dataset):  # noqa: F811
    shape = sorted(tiny_dataset.glob("*/*/views.json"))[0].parent
    record = json.loads((shape / "views.json").read_text())["views"][0]
    K, RT = np.array(record["K"]), np.array(record["RT"])
    depth = np.asarray(Image.open(shape / record["files"]["depth"]), dtype=np.float64) / 10000.0
    v, u = np.nonzero(depth)
    pts = camera.unproject(np.stack([u + 0.5, v + 0.5], 1), depth[v, u], K, RT)
    mesh = trimesh.load(shape / "mesh.ply", process=False)
    d = np.abs(sdf.signed_distance(mesh, pts))
    assert np.median(d) < 0.01


def test_sdf_matches_independent_reference(tiny_dataset):  # noqa: F811
    """libigl pseudonormal SDF vs point-cloud-utils' winding-number SDF (another library,
    another sign method): MAE in the near band <= 1e-3 and every sign equal."""
    for shape in sorted(tiny_dataset.glob("*/*/samples.npz"))[:4]:
        mesh = trimesh.load(shape.parent / "mesh.ply", process=False)
        assert mesh.is_watertight
        data = np.load(shape)
        pts, values = data["points"][::8], data["sdf"][::8]
        ref = sdf.signed_distance(mesh, pts, method="soup")
        near = np.abs(ref) < 0.1
        assert np.abs(values[near] - ref[near]).mean() <= 1e-3
        assert (np.sign(values) == np.sign(ref)).all()


def test_sdf_on_a_box_is_analytic():
    box = trimesh.creation.box((1.0, 0.6, 0.4))
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.8, 0.8, (5000, 3))
    q = np.abs(p) - np.array([0.5, 0.3, 0.2])
    exact = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    assert np.allclose(sdf.signed_distance(box, p), exact, atol=1e-6)


def test_sample_bands_are_stratified():
    mesh = trimesh.creation.icosphere(4, radius=0.8)
    pts, values = sdf.sample_bands(mesh, np.random.default_rng(0), points_per_shape=4096)
    bands = values[:4096]
    for low, high in sdf.SDF_BANDS:
        frac = ((bands >= low) & (bands < high)).mean()
        assert frac == pytest.approx(0.25, abs=1e-3)
    assert len(values) == 4096 + 512
    g_pts, g_vals = sdf.sample_gaussian(mesh, np.random.default_rng(0))
    assert g_pts.shape == (2048, 3) and np.abs(g_vals).mean() < 0.15


def test_generation_is_deterministic_and_resumes(tmp_path, tiny_dataset):  # noqa: F811
    generate(
        tmp_path, per_category=1, views=2, size_px=64, regime="hard", seed=3, categories=["lamp"], jobs=1, aux=False
    )
    shape = tmp_path / "lamp" / "lamp_00003"
    first = (shape / "views.json").read_text()
    mtime = (shape / "views.json").stat().st_mtime_ns
    generate(
        tmp_path, per_category=1, views=2, size_px=64, regime="hard", seed=3, categories=["lamp"], jobs=1, aux=False
    )
    assert (shape / "views.json").stat().st_mtime_ns == mtime  # finished shapes are skipped
    other = tmp_path / "again"
    generate(other, per_category=1, views=2, size_px=64, regime="hard", seed=3, categories=["lamp"], jobs=1, aux=False)
    assert (other / "lamp" / "lamp_00003" / "views.json").read_text() == first
    records = json.loads(first)["views"]
    assert any(np.abs(r["shift"]).max() > 0 for r in records)  # the hard regime shifts


def test_spawned_workers_write_what_one_process_writes(tmp_path, monkeypatch):
    """Two workers (spawned, one native thread each) write the same shapes (files byte for byte,
    arrays value for value) as one in-process job, and the caller's thread settings are left as they were."""
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    monkeypatch.delenv("IGL_NUM_THREADS", raising=False)
    kwargs = dict(per_category=2, views=2, size_px=64, regime="easy", seed=11, categories=["table"], aux=False)
    generate(tmp_path / "one", jobs=1, **kwargs)
    generate(tmp_path / "two", jobs=2, worker_threads=1, **kwargs)
    for seed in (11, 12):
        stem = f"table/table_{seed:05d}"
        for name in ("views.json", "views/00.png", "views/01.png", "mesh.ply"):
            assert (tmp_path / "one" / stem / name).read_bytes() == (tmp_path / "two" / stem / name).read_bytes(), name
        for name in ("samples.npz", "eval.npz"):  # zip entries carry their write time: compare the arrays
            one, two = np.load(tmp_path / "one" / stem / name), np.load(tmp_path / "two" / stem / name)
            assert one.files == two.files and all(np.array_equal(one[k], two[k]) for k in one.files), name
    assert os.environ["OMP_NUM_THREADS"] == "7" and "IGL_NUM_THREADS" not in os.environ


def test_split_rule():
    assert data.SPLIT_FRACTIONS == {"train": 0.8, "val": 0.1, "test": 0.1}
    assert [split_of(n) for n in range(20)] == (["train"] * 8 + ["val", "test"]) * 2
    assert data.SPLITS == ("train", "val", "test", "heldout")
    assert set(data.HELDOUT_FAMILIES) == set(CATEGORIES)
    # a sled chair lands in heldout whatever its seed's split
    variant = make_shape("chair", 4).metadata["variant"]
    assert variant.startswith("sled/") and data.split_of_shape("chair", 4, variant) == "heldout"
    for seed in (0, 3, 9):  # legs chairs keep the seed rule
        variant = make_shape("chair", seed).metadata["variant"]
        assert data.split_of_shape("chair", seed, variant) == split_of(seed)
    cases = {
        ("table", "dining/round/pedestal"): True,
        ("table", "dining/pedestal/legs"): False,
        ("lamp", "floor/tripod/drum"): True,
        ("lamp", "tripod"): False,
        ("airplane", "fighter"): True,
        ("airplane", "fighter/x"): False,
        ("bench", "frame/solid"): True,
        ("bench", "legs/frame"): False,
        ("chair", None): False,  # imported shapes have no family
        ("giraffe", "sled/solid"): False,
    }
    for (category, variant), held in cases.items():
        assert data.is_heldout_family(category, variant) is held, (category, variant)
    assert data.split_of_shape("chair", 19, None) == "test"


def test_index_rewrites_an_existing_set(tiny_dataset, tmp_path, capsys):  # noqa: F811
    """``index`` on a copy of a generated set in the pre-family layout (splits without "heldout",
    no families.json) and one imported shape: held-out families move out, the rest keeps the
    seed rule, dataset.json keeps its other fields, and a second run reads families.json."""
    root = tmp_path / "set"
    for views in tiny_dataset.glob("*/*/views.json"):
        target = root / views.relative_to(tiny_dataset)
        target.parent.mkdir(parents=True)
        shutil.copyfile(views, target)
    imported = root / "chair" / "armchair_12349"
    imported.mkdir()
    shutil.copyfile(next(tiny_dataset.glob("chair/*/views.json")), imported / "views.json")
    old = json.loads((tiny_dataset / "dataset.json").read_text())
    old.pop("split_rule")
    old["counts"] = {"train": 16, "val": 2, "test": 2}
    (root / "dataset.json").write_text(json.dumps(old))
    (root / "splits.json").write_text(json.dumps({"train": [], "val": [], "test": []}))

    assert data_main(["index", str(root)]) == 0
    assert json.loads(capsys.readouterr().out) == {"train": 13, "val": 1, "test": 3, "heldout": 4}
    splits = json.loads((root / "splits.json").read_text())
    assert splits == {**json.loads((tiny_dataset / "splits.json").read_text()), "test": splits["test"]}
    assert sorted(splits["test"]) == ["chair/armchair_12349", "chair/chair_00009", "table/table_00009"]
    families = json.loads((root / "families.json").read_text())
    assert families["chair/armchair_12349"] is None
    assert families["table/table_00001"] == make_shape("table", 1).metadata["variant"]
    meta = json.loads((root / "dataset.json").read_text())
    assert meta["views"] == old["views"] and meta["source"] == "procedural"
    assert meta["split_rule"]["heldout_families"]["chair"] == ["prefix", "sled/"]

    # a second run takes the families from families.json (no shape is rebuilt)
    families["table/table_00002"] = "dining/rect/pedestal"
    (root / "families.json").write_text(json.dumps(families))
    assert data_main(["index", str(root)]) == 0
    assert "table/table_00002" in json.loads((root / "splits.json").read_text())["heldout"]
    assert data_main(["index", str(tmp_path / "missing")]) == 2


def _package_imports(package: str) -> dict[str, set[str]]:
    """{module: modules of the same package it imports} from the source (any nesting level)."""
    import ast
    import importlib
    from pathlib import Path

    root = Path(importlib.import_module(package).__file__).parent
    graph = {}
    for path in root.glob("*.py"):
        name = f"{package}.{path.stem}" if path.stem != "__init__" else package
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(package):
                found.add(node.module)
                found |= {f"{node.module}.{a.name}" for a in node.names if (root / f"{a.name}.py").exists()}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name.startswith(package)}
        graph[name] = {m for m in found if m != name and m != package}
    return graph


@pytest.mark.parametrize("package", ["models.data", "models.shapes"])
def test_no_import_cycle(package):
    graph = _package_imports(package)
    state: dict[str, int] = {}

    def visit(module, path):
        assert state.get(module) != 1, f"import cycle: {' -> '.join(path + [module])}"
        if state.get(module) == 2:
            return
        state[module] = 1
        for dep in graph.get(module, ()):
            visit(dep, path + [module])
        state[module] = 2

    for module in graph:
        visit(module, [])
