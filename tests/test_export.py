"""ONNX export: parity with torch on random and real rendered inputs, metadata, manifest."""

import dataclasses
import json

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from disn_cli import conventions as cv
from disn_cli.runtime import Model, read_manifest
from export.onnx_export import export_checkpoint, torch_reference
from models.dataset import ShapeViews
from models.networks import PoseNet, SDFNet
from models.train import build_models, load_checkpoint
from tests.fixtures_data import tiny_checkpoint, tiny_dataset  # noqa: F401


@pytest.fixture(scope="module")
def exported(tiny_checkpoint, tmp_path_factory):  # noqa: F811
    out = tmp_path_factory.mktemp("onnx")
    export_checkpoint(tiny_checkpoint, out)
    return out


def test_files_metadata_and_manifest(exported):
    manifest = read_manifest(exported)
    assert set(manifest["files"]) == {"pose.onnx", "sdf_image.onnx", "sdf_points.onnx", "sdf_points_int8.onnx"}
    for name in manifest["files"]:
        model = onnx.load(str(exported / name))
        assert model.opset_import[0].version >= 17
        meta = {p.key: p.value for p in model.metadata_props}
        for key in (
            "conventions_version",
            "image_size_px",
            "intrinsics",
            "normalisation",
            "iso_offset",
            "config_hash",
            "model_version",
        ):
            assert key in meta, (name, key)
        assert meta["conventions_version"] == cv.CONVENTIONS_VERSION
        assert np.allclose(json.loads(meta["intrinsics"]), cv.intrinsics(137))
    assert not list(exported.glob("*.data"))  # self-contained files


def _inputs(tiny_dataset):  # noqa: F811
    rng = np.random.default_rng(0)
    random_image = rng.random((137, 137, 3), dtype=np.float32)
    real = ShapeViews(tiny_dataset, "test")[0]["image"].numpy().transpose(1, 2, 0)
    return [random_image, np.ascontiguousarray(real)]


def test_onnxruntime_matches_torch(exported, tiny_checkpoint, tiny_dataset):  # noqa: F811
    sdf_ref, pose_ref = torch_reference(tiny_checkpoint)
    model = Model(exported)
    points = (np.random.default_rng(1).random((4000, 3), dtype=np.float32) * 2 - 1) * cv.GRID_HALF_EXTENT
    for image in _inputs(tiny_dataset):
        t_img = torch.from_numpy(image.transpose(2, 0, 1)[None].copy())
        RT = model.estimate_camera(image)
        RT_torch = pose_ref(t_img)[0].numpy()
        assert np.abs(RT - RT_torch).max() <= 1e-5
        sdf = model.sdf(points, model.K, RT, model.encode(image))
        ref = sdf_ref(
            t_img,
            torch.tensor(model.K, dtype=torch.float32)[None],
            torch.tensor(RT, dtype=torch.float32)[None],
            torch.from_numpy(points),
        ).numpy()
        assert np.abs(sdf - ref).max() <= 1e-4


def test_int8_point_part_keeps_the_coordinates_and_the_output_in_float(exported):
    """The int8 point part quantises the inner layers only: no quantiser reads the raw
    coordinates, and the layer writing the SDF is a float one."""
    model = onnx.load(str(exported / "sdf_points_int8.onnx"))
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["precision"] == "int8" and meta["role"] == "sdf_points"
    fp32 = onnx.load(str(exported / "sdf_points.onnx"))
    weights = {i.name for i in fp32.graph.initializer}
    layers = [n for n in fp32.graph.node if n.op_type in ("Gemm", "MatMul") and n.input[1] in weights]
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("MatMulInteger") == len(layers) - 4  # all but each stream's first and last
    consumers = {}
    for n in model.graph.node:
        for i in n.input:
            consumers.setdefault(i, []).append(n)
    assert all(n.op_type != "DynamicQuantizeLinear" for n in consumers["points"])
    producer = {o: n for n in model.graph.node for o in n.output}
    # walk back from the output through element-wise ops to the last layer
    node = producer[model.graph.output[0].name]
    while node.op_type not in ("MatMul", "Gemm", "MatMulInteger"):
        node = producer[node.input[0]]
    assert node.op_type in ("MatMul", "Gemm")


def test_int8_point_part_is_close_to_fp32(exported, tiny_dataset):  # noqa: F811
    """The opt-in int8 model's values are within a few 1e-3 of fp32's (object units) on the
    same camera and features, and never NaN."""
    fp32, int8 = Model(exported), Model(exported, precision="int8")
    assert int8.files["sdf_points"] == "sdf_points_int8.onnx" and fp32.files["sdf_points"] == "sdf_points.onnx"
    points = (np.random.default_rng(3).random((4000, 3), dtype=np.float32) * 2 - 1) * cv.GRID_HALF_EXTENT
    for image in _inputs(tiny_dataset):
        RT = fp32.estimate_camera(image)
        feats = fp32.encode(image)
        ref = fp32.sdf(points, fp32.K, RT, feats)
        got = int8.sdf(points, int8.K, RT, feats)
        bound = int8.sdf_function(int8.K, RT, feats)(points)
        assert np.isfinite(got).all() and np.array_equal(got, bound)
        err = np.abs(got - ref)
        # Absolute bounds: a two-step model's field is nearly flat (a spread of ~2e-3 units), so
        # a bound relative to its spread says nothing; relative closeness on a trained field is
        # guarded by tests/test_shipped_model.py (int8 vs fp32 volume IoU).
        assert err.max() <= 5e-3 and err.mean() <= 1e-3, (err.max(), err.mean())
        assert err.mean() <= 0.02 * np.abs(ref).mean(), (err.mean(), np.abs(ref).mean())
        assert not np.array_equal(got, ref)  # it is the quantised graph that ran


def test_point_part_takes_any_batch_size(exported):
    sess = ort.InferenceSession(str(exported / "sdf_points.onnx"))
    assert sess.get_inputs()[0].shape[0] == "n"
    model = Model(exported)
    feats = model.encode(np.ones((137, 137, 3), np.float32))
    RT = model.estimate_camera(np.ones((137, 137, 3), np.float32))
    pts = np.random.default_rng(2).random((1000, 3), dtype=np.float32) - 0.5
    whole = model.sdf(pts, model.K, RT, feats)
    parts = np.concatenate([model.sdf(pts[:7], model.K, RT, feats), model.sdf(pts[7:], model.K, RT, feats)])
    assert np.allclose(whole, parts, atol=1e-6)


def test_evaluator_writes_tables(exported, tiny_dataset, tmp_path):  # noqa: F811
    from models.evaluate import main as evaluate_main

    code = evaluate_main(
        [
            "--data",
            str(tiny_dataset),
            "--split",
            "test",
            "--model",
            str(exported),
            "--out",
            str(tmp_path),
            "--resolution",
            "32",
            "--views",
            "1",
        ]
    )
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["meta"]["shapes_per_split"] == {"test": 2} and len(results["rows"]["test"]) == 2
    row = results["rows"]["test"][0]
    assert row["d2d_px"] >= 0 and "est" in row and "gt" in row
    assert "| mean |" in (tmp_path / "results.md").read_text()


@pytest.mark.parametrize("merge", ["lattice", True, False], ids=["lattice", "merged", "separate"])
@pytest.mark.parametrize("raw", [None, (), (0, 1, 2, 3, 4)], ids=["default-raw", "all-projected", "all-raw"])
@pytest.mark.parametrize("variant", ["two-stream", "one-stream", "global", "binary"])
def test_point_part_matches_plain_form_for_every_variant(variant, raw, merge, tmp_path):
    """Every split of the maps into sampled-raw and projected (the default: fewer channels than
    half the decoder width, here map0 only), with the projected maps merged into one map on
    their union grid, conv2-conv5 merged on their lattice (the shipped form) or every map
    sampled apart, computes the plain form's function - also for points that project outside
    the image (clamped to its border)."""
    from export.onnx_export import SDFImagePart, SDFPointPart, _export, raw_map_indices
    from models.networks import EncoderConfig, SDFConfig, SDFNet

    torch.manual_seed(3)
    enc = EncoderConfig(width=0.125, input_size_px=137, global_dim=32, global_pool_px=2)
    net = SDFNet(SDFConfig(variant=variant, encoder=enc, point_widths=(16, 32), decoder_widths=(32, 16))).eval()
    image = torch.rand(1, 3, 137, 137)
    K = torch.tensor(cv.intrinsics(137), dtype=torch.float32)[None]
    from disn_cli import camera

    RT = torch.tensor(camera.from_r2n2(30, 25, 0, 0.8, object_scale=cv.VIEW_SCALE)[1], dtype=torch.float32)[None]
    points = torch.rand(700, 3) * 2 - 1
    points[:50] *= 3.0  # some project outside the image
    assert raw_map_indices(net) == ((0,) if variant != "global" else ())
    with torch.no_grad():
        feats = SDFImagePart(net, raw, merge)(image)
        names = ["points", "K", "RT", "global_term"] + [f"map{i}" for i in range(5)]
        _export(
            SDFPointPart(net, raw, merge),
            (points, K, RT, *feats),
            tmp_path / "p.onnx",
            names,
            ["sdf"],
            {"points": {0: "n"}, "sdf": {0: "n"}},
        )
        ref = SDFNet.to_sdf(net(image, K, RT, points[None], fast=False), variant)[0].numpy()
    sess = ort.InferenceSession(str(tmp_path / "p.onnx"))
    feeds = dict(zip(names, [points.numpy(), K.numpy(), RT.numpy(), *[f.numpy() for f in feats]]))
    used = {i.name for i in sess.get_inputs()}  # unused inputs (the global variant's maps) are pruned
    got = sess.run(None, {k: v for k, v in feeds.items() if k in used})[0]
    assert got.shape == (700,)
    # relative to the field's own range (this small random network's SDF spans ~0.01): a
    # shifted union table or a transposed merged map is off by 1e-5 - 1e-4 here
    assert np.abs(got - ref).max() <= 1e-6 + 1e-4 * np.abs(ref).max(), np.abs(got - ref).max()
    if merge == "lattice" and variant != "global":
        part = SDFPointPart(net, raw, merge)
        assert part.merged == (1, 2, 3, 4) and part.raw == ((0,) if raw is None or raw else ())
        assert used.isdisjoint({"map2", "map3", "map4"}) and feats[2].shape == (1, 32, 129, 129)
    elif merge and raw != (0, 1, 2, 3, 4) and variant != "global":
        assert "map4" not in used and feats[5].shape == (1, 1, 1, 1)  # merged into the first slot


def test_lattice_tables_and_interpolation_matrices():
    """The lattice of the slim maps' pixel centres, the point part's remap onto the union grid
    (table lookup) against interpolation over the union positions, and the separable
    interpolation matrices that build the merged map, against GridSample."""
    import torch.nn.functional as F

    from export.onnx_export import interpolation_matrix, lattice_cells, union_positions

    sizes = [68, 34, 17, 8]
    assert lattice_cells(sizes) == 272 and lattice_cells([137, 68]) == 18632
    pos = union_positions(sizes)
    assert len(pos) == 68 + 34 + 17 + 8 + 2  # no two maps share a pixel centre here
    assert np.allclose(np.round((pos + 1) * 136), (pos + 1) * 136)  # every position a lattice node
    # the point part's remap: union-grid pixel of a normalised coordinate, by table lookup,
    # against linear interpolation of the pixel index over the union positions
    from export.onnx_export import SDFPointPart
    from models.networks import EncoderConfig, SDFConfig, SDFNet

    enc = EncoderConfig(width=0.125, input_size_px=137, global_dim=32, global_pool_px=2)
    part = SDFPointPart(SDFNet(SDFConfig(encoder=enc, point_widths=(16, 32), decoder_widths=(32, 16))), merge="lattice")
    assert part.merged == (1, 2, 3, 4) and part.lattice_cells == 272
    rng = np.random.default_rng(0)
    g = np.concatenate([rng.uniform(-1, 1, 2000), pos, np.nextafter(pos, -2), np.nextafter(pos, 2)])
    g = np.clip(g, -1, 1).astype(np.float32)
    grid = torch.from_numpy(np.stack([g, g[::-1]], -1)[None, None])
    got = part._union_grid(grid).reshape(-1, 2).numpy()
    m = len(pos)
    for axis, coords in enumerate((g, g[::-1])):
        pixel = np.interp(coords.astype(np.float64), pos, np.arange(m))
        assert np.abs(got[:, axis] - ((2 * pixel + 1) / m - 1)).max() < 1e-5
    maps = [torch.from_numpy(rng.standard_normal((1, 5, s, s)).astype(np.float32)) for s in sizes]
    y, x = np.meshgrid(pos, pos, indexing="ij")
    grid = torch.from_numpy(np.stack([x, y], -1)[None].astype(np.float32))
    for s, m in zip(sizes, maps):
        a = torch.from_numpy(interpolation_matrix(s, pos).astype(np.float32))
        want = F.grid_sample(m, grid, mode="bilinear", align_corners=False)
        assert torch.allclose(a @ m @ a.t(), want, atol=1e-4)  # float32 grid coordinates: ~2e-5


def test_pose_from_another_run_and_weights_only_checkpoint(tiny_checkpoint, tmp_path):  # noqa: F811
    """--pose-checkpoint ships another run's camera network (its steps in the manifest), and
    the weights-only checkpoint of what was shipped re-exports to the same networks."""
    from export.onnx_export import weights_only_checkpoint
    from models.train import load_checkpoint

    state = load_checkpoint(tiny_checkpoint)
    other = {
        **state,
        "step": state["step"] + 999,
        "pose_state": {k: v + 0.01 if v.is_floating_point() else v for k, v in state["pose_state"].items()},
    }
    pose_path = tmp_path / "pose_run.pt"
    torch.save(other, pose_path)

    out = tmp_path / "swapped"
    manifest = export_checkpoint(tiny_checkpoint, out, pose_checkpoint=pose_path)
    assert manifest["training_steps"] == state["step"]
    assert manifest["pose_training_steps"] == state["step"] + 999
    image = np.random.default_rng(3).random((137, 137, 3), dtype=np.float32)
    t_img = torch.from_numpy(image.transpose(2, 0, 1)[None].copy())
    RT = Model(out).estimate_camera(image)
    assert np.abs(RT - torch_reference(pose_path)[1](t_img)[0].numpy()).max() <= 1e-5
    assert np.abs(RT - torch_reference(tiny_checkpoint)[1](t_img)[0].numpy()).max() > 1e-4

    combined = tmp_path / "default.pt"
    weights_only_checkpoint(tiny_checkpoint, combined, pose_path)
    saved = load_checkpoint(combined)
    assert saved["opt_sdf"] is None and saved["opt_pose"] is None
    assert saved["pose_step"] == state["step"] + 999 and saved["step"] == state["step"]
    assert all(torch.equal(saved["pose_state"][k], other["pose_state"][k]) for k in other["pose_state"])
    assert all(torch.equal(saved["sdf_state"][k], state["sdf_state"][k]) for k in state["sdf_state"])
    again = export_checkpoint(combined, tmp_path / "again")
    assert again["pose_training_steps"] == state["step"] + 999
    assert np.abs(Model(tmp_path / "again").estimate_camera(image) - RT).max() <= 1e-6


def _lite0_checkpoint(path, input_px: int, variant: str = "two-stream"):
    """A checkpoint of the lite0 preset's two networks with random weights (BatchNorm statistics
    randomised too, so that eval-mode BN is not the identity)."""
    from models.train import TrainConfig, network_configs

    cfg = TrainConfig(preset="lite0", input_px=input_px, variant=variant)
    sdf_cfg, pose_cfg = network_configs(cfg)
    torch.manual_seed(5)
    nets = [SDFNet(sdf_cfg), PoseNet(pose_cfg)]
    for net in nets:
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.1, 0.1)
                m.running_var.uniform_(0.5, 1.5)
    state = {
        "train_config": dataclasses.asdict(cfg),
        "sdf_config": dataclasses.asdict(sdf_cfg),
        "pose_config": dataclasses.asdict(pose_cfg),
        "sdf_state": nets[0].state_dict(),
        "pose_state": nets[1].state_dict(),
        "step": 7,
        "categories": ["chair"],
    }
    torch.save(state, path)
    return path


@pytest.mark.parametrize(
    "input_px, merge, merged",
    [(137, "lattice", (2, 3, 4)), (137, False, ()), (137, True, ()), (224, "lattice", (0, 1, 2, 3, 4))],
    ids=["137-lattice", "137-separate", "137-projected", "224-lattice"],
)
def test_lite0_export_matches_torch(tmp_path, input_px, merge, merged):
    """A lite0 checkpoint exports to the CLI's interface (pose, image part, point part with the
    five map slots) and onnxruntime computes what torch does; the lattice merge follows the
    lite0 map sizes (137 px: 18, 9, 5 merged on a 180-cell lattice; 69 and 35 would need 1260
    cells; 224 px: all five, lattice 224); the files stay under 40 MB."""
    from export.onnx_export import SDFImagePart

    checkpoint = _lite0_checkpoint(tmp_path / "lite0.pt", input_px)
    out = tmp_path / "model"
    manifest = export_checkpoint(checkpoint, out, merge=merge)
    assert sum(entry["bytes"] for entry in manifest["files"].values()) < 40e6
    sdf_ref, pose_ref = torch_reference(checkpoint)
    net, _ = build_models(load_checkpoint(checkpoint))
    assert SDFImagePart(net, merge=merge).merged == merged
    model = Model(out)
    meta = {p.key: p.value for p in onnx.load(str(out / "sdf_points.onnx")).metadata_props}
    assert meta["encoder"] == "lite0" and json.loads(meta["merge"])["merged"] == list(merged)
    rng = np.random.default_rng(4)
    points = (rng.random((3000, 3), dtype=np.float32) * 2 - 1) * cv.GRID_HALF_EXTENT
    for image in (rng.random((137, 137, 3), dtype=np.float32), np.ones((137, 137, 3), np.float32)):
        t_img = torch.from_numpy(image.transpose(2, 0, 1)[None].copy())
        RT = model.estimate_camera(image)
        assert np.abs(RT - pose_ref(t_img)[0].numpy()).max() <= 1e-5
        sdf = model.sdf(points, model.K, RT, model.encode(image))
        K = torch.tensor(model.K, dtype=torch.float32)[None]
        ref = sdf_ref(t_img, K, torch.tensor(RT, dtype=torch.float32)[None], torch.from_numpy(points)).numpy()
        assert np.abs(sdf - ref).max() <= 1e-6 + 1e-4 * np.abs(ref).max(), np.abs(sdf - ref).max()


def test_committed_analytic_models_equal_a_fresh_build(tmp_path):
    """tests/data/analytic/ (read by the CLI's tests, which need no onnx) is what
    export/analytic.py builds today, byte for byte: rewrite it with
    ``python -m export.analytic --committed`` when the graphs change."""
    from export.analytic import COMMITTED_DIR, SHAPES, make_analytic_model

    for shape in SHAPES:
        fresh = make_analytic_model(tmp_path / shape, shape)
        names = sorted(p.name for p in (COMMITTED_DIR / shape).iterdir())
        assert names == sorted(p.name for p in fresh.iterdir()), shape
        for name in names:
            assert (COMMITTED_DIR / shape / name).read_bytes() == (fresh / name).read_bytes(), (shape, name)


def test_combined_state_keeps_the_pose_networks_own_step(tmp_path):
    """The camera network taken from a combined checkpoint (the shipped one) keeps its own step."""
    from export.onnx_export import combined_state

    sdf = {"step": 5200, "sdf_config": {}, "sdf_state": {}, "pose_config": None, "pose_state": None}
    shipped = {"step": 16824, "pose_step": 19348, "pose_config": {"hidden": 1}, "pose_state": {}}
    pose_run = {"step": 2500, "pose_config": {"hidden": 2}, "pose_state": {}}
    for name, state in (("sdf", sdf), ("shipped", shipped), ("pose_run", pose_run)):
        torch.save(state, tmp_path / f"{name}.pt")
    combined = combined_state(tmp_path / "sdf.pt", tmp_path / "shipped.pt")
    assert combined["step"] == 5200 and combined["pose_step"] == 19348 and combined["pose_config"] == {"hidden": 1}
    assert combined_state(tmp_path / "sdf.pt", tmp_path / "pose_run.pt")["pose_step"] == 2500


def test_the_manifest_records_the_training_framing():
    from export.onnx_export import input_framing

    assert input_framing({"framing": True, "foreground_ratio": 0.8}) == {"reframed": True, "foreground_ratio": 0.8}
    assert input_framing({"framing": False}) == {"reframed": False} == input_framing({})
