"""The shipped default model, end to end as a user runs it (README's first command)."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disn_cli.runtime import DEFAULT_MODEL_DIR, read_manifest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
# the silhouette measure is scripts/score_examples.py's, which scores the examples for the model card
_spec = importlib.util.spec_from_file_location("score_examples", ROOT / "scripts" / "score_examples.py")
score_examples = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(score_examples)

pytestmark = pytest.mark.skipif(
    not (DEFAULT_MODEL_DIR / "manifest.json").exists(), reason="no shipped model in disn_cli/weights"
)


def test_manifest_checks_out_and_is_small():
    manifest = read_manifest(DEFAULT_MODEL_DIR)
    total = sum(f["bytes"] for f in manifest["files"].values())
    assert total < 50e6
    assert "sdf_points_int8.onnx" in manifest["files"]  # --precision int8 works out of the box


# Regression guards on the shipped model, as a user checks a reconstruction, at the tests' 64^3: the
# mesh against the example's own ground truth (F-score at 5 % of the cube, `disn evaluate`), its
# silhouette through its own estimated camera against the input's foreground, and the int8 point
# part against fp32.  The shipped model (0.10.0) measures F@5% 0.971 (chair) / 0.464 (sofa),
# silhouette IoU 0.74 / 0.72 (its SDF network, trained through camera errors, does not bend the
# sofa to the estimated camera's outline: docs/MODEL_CARD.md); int8 vs fp32 volume IoU 0.975
# (chair); docs/MODEL_CARD.md has the 128^3 figures.  The F-score and silhouette bounds sit
# 0.05-0.06 below, the int8 bound at about twice the shipped model's volume difference: float differences between
# machines change the field far less than the int8 weights do, and those move the chair's F@5% by
# 0.012, while a clearly worse shape network, a camera network that places the mesh wrongly or a
# broken quantisation fall below.  They are re-measured for a new shipped model.
CHAIR_MIN_FSCORE5 = 0.92
EXAMPLE_GUARDS = {  # name: (minimum F@5% against the ground truth, minimum silhouette IoU)
    "chair.png": (CHAIR_MIN_FSCORE5, 0.68),
    "sofa.jpg": (0.41, 0.66),
}
INT8_MIN_VOLUME_IOU = 0.94


@pytest.mark.parametrize("name", list(EXAMPLE_GUARDS))
def test_bundled_example_reconstructs(tmp_path, name):
    min_fscore5, min_silhouette = EXAMPLE_GUARDS[name]
    out = tmp_path / "mesh.obj"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "disn_cli",
            "reconstruct",
            str(EXAMPLES / name),
            "-o",
            str(out),
            "--resolution",
            "64",
            "--json",
            "--preview",
            str(tmp_path / "p.png"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["evaluations"] < record["dense_evaluations"]
    mesh = trimesh.load(out, force="mesh")
    assert mesh.is_watertight and len(mesh.faces) > 100
    assert (tmp_path / "p.png").is_file()
    # in 3D, against the example's ground-truth mesh (a held-out procedural shape)
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "evaluate", str(out), str(EXAMPLES / f"{Path(name).stem}_gt.ply")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["fscore"]["5"] >= min_fscore5, proc.stdout
    # seen from its estimated camera, the mesh covers the object's silhouette: the camera and
    # the mesh's place and frame (a mesh extruded from the silhouette would also score high here,
    # the F-score above catches that)
    K, RT = np.array(record["camera"]["K"]), np.array(record["camera"]["RT"])
    iou = score_examples.silhouette_iou(mesh, K, RT, EXAMPLES / name)
    assert iou >= min_silhouette, iou


def test_int8_precision_reconstructs_close_to_fp32(tmp_path):
    """--precision int8 runs the shipped int8 point part, and its mesh is the fp32 one up to
    quantisation: volume IoU against the fp32 mesh of the same image and resolution at least
    INT8_MIN_VOLUME_IOU (docs/PERFORMANCE.md has the 256^3 figures), and the chair's F@5 %
    guard against the ground truth as above."""
    from disn_cli.metrics import volume_iou

    meshes = {}
    for precision in ("fp32", "int8"):
        out = tmp_path / f"{precision}.ply"
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "disn_cli",
                "reconstruct",
                str(EXAMPLES / "chair.png"),
                "-o",
                str(out),
                "--resolution",
                "64",
                "--json",
                "--precision",
                precision,
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout)["precision"] == precision
        meshes[precision] = trimesh.load(out, force="mesh")
    assert not np.array_equal(meshes["fp32"].vertices, meshes["int8"].vertices)
    iou = volume_iou(meshes["fp32"], meshes["int8"])
    assert iou >= INT8_MIN_VOLUME_IOU, iou
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "evaluate", str(tmp_path / "int8.ply"), str(EXAMPLES / "chair_gt.ply")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["fscore"]["5"] >= CHAIR_MIN_FSCORE5, proc.stdout
