"""Analytic model directories: real ONNX graphs with the shipped model's interface whose SDF is
an exact sphere / torus / thin box, and whose pose network returns a fixed camera.

They let tests run the CLI and the octree end to end through real onnxruntime sessions with a
known answer, independently of any training.  Needs only the ``onnx`` package.

Also the one writer of what every model directory carries, for these models and the trained
ones (export/onnx_export.py): :func:`conventions_metadata` (the ONNX metadata that
disn_cli.runtime checks) and :func:`write_manifest` (manifest.json with each file's sha256).

    python -m export.analytic --shape torus --out /tmp/torus_model
    python -m export.analytic --committed     # rewrite tests/data/analytic/ (the tests' copies)

The three models are committed under tests/data/analytic/ so that the CLI's tests run with the
CLI alone installed (no onnx); tests/test_export.py checks the committed files equal a fresh
build byte for byte.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

try:  # building the graphs needs onnx; CAMERA, SHAPES and the committed models do not
    import onnx
    from onnx import TensorProto, helper, numpy_helper
except ImportError:  # pragma: no cover - exercised by an install without the train extra
    onnx = None

from disn_cli import camera
from disn_cli import conventions as cv
from disn_cli.runtime import manifest_entry

OPSET = 17
HIDDEN = 4
#: The fixed camera the analytic pose network returns.
CAMERA = {"azimuth_deg": 40.0, "elevation_deg": 25.0, "inplane_deg": 0.0, "distance_ratio": 0.8}

#: The committed copies of the three models (the CLI's tests read them; no onnx needed).
COMMITTED_DIR = Path(__file__).resolve().parents[1] / "tests" / "data" / "analytic"

SHAPES = {
    "sphere": {"radius": 0.6},
    "torus": {"major": 0.55, "minor": 0.18},  # around the y axis
    "plate": {"half_size": [0.7, 0.012, 0.5]},  # 0.024 thick: ~3 cells at 256, < a cell at 32
}


def conventions_metadata(image_size_px: int, model_version: str, **extra) -> dict:
    """The metadata every ONNX file of a model directory carries (disn_cli.runtime checks the
    conventions version, intrinsics and image size), plus ``extra`` keys."""
    return {
        "conventions_version": cv.CONVENTIONS_VERSION,
        "image_size_px": image_size_px,
        "intrinsics": json.dumps(cv.intrinsics(image_size_px).tolist()),
        "view_scale": cv.VIEW_SCALE,
        "iso_offset": 0.0,
        "model_version": model_version,
        **extra,
    }


def write_manifest(
    out: Path, files, model_version: str, variant: str, image_size_px: int, multiview: bool = False, **extra
) -> dict:
    """Write ``out``/manifest.json listing ``files`` (names in ``out``) with sha256 and size
    (:func:`disn_cli.runtime.manifest_entry`); ``extra`` keys (e.g. training_steps) are added.
    Returns the manifest."""
    manifest = {
        "model_version": model_version,
        "conventions_version": cv.CONVENTIONS_VERSION,
        "variant": variant,
        "multiview": multiview,
        "image_size_px": image_size_px,
        **extra,
        "files": {name: manifest_entry(Path(out) / name) for name in files},
    }
    (Path(out) / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def _const(name, array):
    return helper.make_node("Constant", [], [name], value=numpy_helper.from_array(np.asarray(array, np.float32), name))


def _sdf_nodes(shape: str) -> list:
    """Nodes mapping 'points' (N, 3) to 'sdf' (N,)."""
    p = SHAPES[shape]
    if shape == "sphere":
        return [
            helper.make_node("Mul", ["points", "points"], ["sq"]),
            helper.make_node("ReduceSum", ["sq", "axis1"], ["r2"], keepdims=0),
            helper.make_node("Sqrt", ["r2"], ["r"]),
            _const("radius", p["radius"]),
            helper.make_node("Sub", ["r", "radius"], ["sdf"]),
        ]
    if shape == "torus":
        return [
            _const("xz_mask", [1.0, 0.0, 1.0]),
            _const("y_mask", [0.0, 1.0, 0.0]),
            helper.make_node("Mul", ["points", "points"], ["sq"]),
            helper.make_node("Mul", ["sq", "xz_mask"], ["sq_xz"]),
            helper.make_node("ReduceSum", ["sq_xz", "axis1"], ["r2_xz"], keepdims=0),
            helper.make_node("Sqrt", ["r2_xz"], ["r_xz"]),
            _const("major", p["major"]),
            helper.make_node("Sub", ["r_xz", "major"], ["qx"]),
            helper.make_node("Mul", ["sq", "y_mask"], ["sq_y"]),
            helper.make_node("ReduceSum", ["sq_y", "axis1"], ["qy2"], keepdims=0),
            helper.make_node("Mul", ["qx", "qx"], ["qx2"]),
            helper.make_node("Add", ["qx2", "qy2"], ["q2"]),
            helper.make_node("Sqrt", ["q2"], ["q"]),
            _const("minor", p["minor"]),
            helper.make_node("Sub", ["q", "minor"], ["sdf"]),
        ]
    if shape == "plate":  # exact box SDF: |max(q, 0)| + min(max_i q_i, 0), q = |p| - b
        return [
            helper.make_node("Abs", ["points"], ["ap"]),
            _const("half", p["half_size"]),
            helper.make_node("Sub", ["ap", "half"], ["q"]),
            _const("zero", 0.0),
            helper.make_node("Max", ["q", "zero"], ["qpos"]),
            helper.make_node("Mul", ["qpos", "qpos"], ["qpos2"]),
            helper.make_node("ReduceSum", ["qpos2", "axis1"], ["out2"], keepdims=0),
            helper.make_node("Sqrt", ["out2"], ["outside"]),
            helper.make_node("ReduceMax", ["q"], ["qmax"], axes=[1], keepdims=0),
            helper.make_node("Min", ["qmax", "zero"], ["inside"]),
            helper.make_node("Add", ["outside", "inside"], ["sdf"]),
        ]
    raise ValueError(f"unknown analytic shape {shape!r}: {sorted(SHAPES)}")


def _save(graph, path: Path, meta: dict) -> None:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 8
    for k, v in meta.items():
        e = model.metadata_props.add()
        e.key, e.value = k, str(v)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def make_analytic_model(out: Path, shape: str = "sphere", image_size_px: int = cv.IMAGE_SIZE_PX) -> Path:
    """Write pose.onnx, sdf_image.onnx, sdf_points.onnx and manifest.json to ``out``."""
    if onnx is None:
        raise SystemExit("building analytic models needs onnx: pip install -c constraints.txt -e '.[train]'")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    S = image_size_px
    _, RT = camera.from_r2n2(**CAMERA, image_size=S, object_scale=cv.VIEW_SCALE)
    meta = conventions_metadata(S, f"analytic-{shape}", variant="analytic", config_hash=shape, multiview="false")
    image = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, S, S])

    # pose: RT = constant + 0 * mean(image) (keeps the input used)
    pose_nodes = [
        helper.make_node("ReduceMean", ["image"], ["m"], keepdims=0),
        _const("zero", 0.0),
        helper.make_node("Mul", ["m", "zero"], ["z"]),
        _const("rt", RT[None].astype(np.float32)),
        helper.make_node("Add", ["rt", "z"], ["RT"]),
    ]
    _save(
        helper.make_graph(
            pose_nodes, "pose", [image], [helper.make_tensor_value_info("RT", TensorProto.FLOAT, [1, 3, 4])]
        ),
        out / "pose.onnx",
        {**meta, "role": "pose"},
    )

    # image part: zero features of the right rank
    map_names = [f"map{i}" for i in range(5)]
    img_nodes = [
        helper.make_node("ReduceMean", ["image"], ["m"], keepdims=0),
        _const("zero", 0.0),
        helper.make_node("Mul", ["m", "zero"], ["z"]),
        _const("g0", np.zeros((1, 1, HIDDEN))),
        helper.make_node("Add", ["g0", "z"], ["global_term"]),
    ]
    outputs = [helper.make_tensor_value_info("global_term", TensorProto.FLOAT, [1, 1, HIDDEN])]
    for i, name in enumerate(map_names):
        side = max(1, S >> i)
        img_nodes += [
            _const(f"c{i}", np.zeros((1, HIDDEN, side, side))),
            helper.make_node("Add", [f"c{i}", "z"], [name]),
        ]
        outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, [1, HIDDEN, side, side]))
    _save(
        helper.make_graph(img_nodes, "sdf_image", [image], outputs),
        out / "sdf_image.onnx",
        {**meta, "role": "sdf_image"},
    )

    # point part: the analytic SDF of 'points'; camera and features accepted and unused
    inputs = [
        helper.make_tensor_value_info("points", TensorProto.FLOAT, ["n", 3]),
        helper.make_tensor_value_info("K", TensorProto.FLOAT, [1, 3, 3]),
        helper.make_tensor_value_info("RT", TensorProto.FLOAT, [1, 3, 4]),
        helper.make_tensor_value_info("global_term", TensorProto.FLOAT, [1, 1, HIDDEN]),
    ]
    inputs += [
        helper.make_tensor_value_info(n, TensorProto.FLOAT, [1, HIDDEN, max(1, S >> i), max(1, S >> i)])
        for i, n in enumerate(map_names)
    ]
    nodes = [helper.make_node("Constant", [], ["axis1"], value=numpy_helper.from_array(np.array([1], np.int64)))]
    nodes += _sdf_nodes(shape)
    _save(
        helper.make_graph(
            nodes, "sdf_points", inputs, [helper.make_tensor_value_info("sdf", TensorProto.FLOAT, ["n"])]
        ),
        out / "sdf_points.onnx",
        {**meta, "role": "sdf_points"},
    )

    write_manifest(out, ("pose.onnx", "sdf_image.onnx", "sdf_points.onnx"), meta["model_version"], "analytic", S)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m export.analytic", description=__doc__.split("\n")[0])
    parser.add_argument("--shape", choices=sorted(SHAPES), default="sphere")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--committed", action="store_true", help=f"rewrite every shape under {COMMITTED_DIR}")
    args = parser.parse_args(argv)
    if args.committed:
        for shape in SHAPES:
            print(make_analytic_model(COMMITTED_DIR / shape, shape))
        return 0
    if args.out is None:
        parser.error("--out is required (or --committed)")
    print(make_analytic_model(args.out, args.shape))
    return 0


if __name__ == "__main__":
    sys.exit(main())
