"""The shipped default model, end to end as a user runs it (README's first command)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from skimage.draw import polygon

from disn_cli import camera, image
from disn_cli.runtime import DEFAULT_MODEL_DIR, read_manifest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

pytestmark = pytest.mark.skipif(
    not (DEFAULT_MODEL_DIR / "manifest.json").exists(), reason="no shipped model in disn_cli/weights"
)


def test_manifest_checks_out_and_is_small():
    manifest = read_manifest(DEFAULT_MODEL_DIR)
    total = sum(f["bytes"] for f in manifest["files"].values())
    assert total < 50e6
    assert "sdf_points_int8.onnx" in manifest["files"]  # --precision int8 works out of the box


@pytest.mark.parametrize("name", ["chair.png", "sofa.jpg"])
def test_bundled_example_reconstructs(tmp_path, name):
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
    # Regression guards on what this (under-trained) model does learn, not quality claims
    # (docs/MODEL_CARD.md has the measured figures).  In 3D, against the example's own
    # ground-truth mesh (a held-out procedural shape), as a user checks it: F-score at 5 % of
    # the cube.  Model 0.4.0 scores 0.77 (chair) / 0.48 (sofa) here, model 0.3.0 0.70 / 0.42,
    # model 0.2.0 0.60 / 0.43, model 0.1.0 scored 0.22 / 0.17, so this fails on a regression to
    # the first model.
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "evaluate", str(out), str(EXAMPLES / f"{Path(name).stem}_gt.ply")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["fscore"]["5"] >= 0.35, proc.stdout
    # Seen from its estimated camera, the mesh covers most of the object's silhouette: a guard
    # against a mesh in the wrong place or frame, not a quality figure.  The better a model's
    # 3D shape, the looser this got while the camera estimate (17 px off) did not improve:
    # 0.93 / 0.93 for model 0.1.0 (an extruded silhouette), 0.67 / 0.72 for 0.2.0, 0.59 / 0.70
    # for 0.3.0, 0.61 / 0.73 for 0.4.0 (a better camera) at this resolution (docs/MODEL_CARD.md,
    # "The bundled examples").
    K, RT = np.array(record["camera"]["K"]), np.array(record["camera"]["RT"])
    uv = camera.project(np.asarray(mesh.vertices), K, RT) - 0.5
    silhouette = np.zeros((137, 137), bool)
    for tri in uv[np.asarray(mesh.faces)]:
        rr, cc = polygon(tri[:, 1], tri[:, 0], shape=silhouette.shape)
        silhouette[rr, cc] = True
    loaded = image.load_image(EXAMPLES / name)
    _, model_mask, _ = image.prepare_model_input(loaded, image.foreground_mask(loaded), 0.8, 137)
    foreground = model_mask > 0.5
    iou = (silhouette & foreground).sum() / (silhouette | foreground).sum()
    assert iou > 0.5, iou


def test_int8_precision_reconstructs_close_to_fp32(tmp_path):
    """--precision int8 runs the shipped int8 point part, and its mesh is the fp32 one up to
    quantisation: volume IoU >= 0.9 against the fp32 mesh of the same image and resolution
    (measured 0.94-0.99 at 128^3, docs/PERFORMANCE.md), and the same F@5 % guard against the
    ground truth as above."""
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
    assert iou >= 0.9, iou
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "evaluate", str(tmp_path / "int8.ply"), str(EXAMPLES / "chair_gt.ply")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["fscore"]["5"] >= 0.35, proc.stdout
