"""The shipped default model, end to end as a user runs it (README's first command)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disn_cli import metrics
from disn_cli.runtime import DEFAULT_MODEL_DIR, read_manifest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

pytestmark = pytest.mark.skipif(not (DEFAULT_MODEL_DIR / "manifest.json").exists(),
                                reason="no shipped model in disn_cli/weights")


def test_manifest_checks_out_and_is_small():
    manifest = read_manifest(DEFAULT_MODEL_DIR)
    total = sum(f["bytes"] for f in manifest["files"].values())
    assert total < 50e6


@pytest.mark.parametrize("name", ["chair.png", "sofa.jpg"])
def test_bundled_example_reconstructs(tmp_path, name):
    out = tmp_path / "mesh.obj"
    proc = subprocess.run([sys.executable, "-m", "disn_cli", "reconstruct", str(EXAMPLES / name), "-o", str(out),
                           "--resolution", "128", "--json", "--preview", str(tmp_path / "p.png")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["evaluations"] < record["dense_evaluations"] / 5
    mesh = trimesh.load(out, force="mesh")
    assert mesh.is_watertight and len(mesh.faces) > 100
    assert (tmp_path / "p.png").is_file()
    # a regression guard, not a quality claim (see docs/MODEL_CARD.md for the measured figures):
    # the mesh overlaps the ground truth far more than a same-sized sphere does
    gt = trimesh.load(EXAMPLES / name.replace(".png", "_gt.ply").replace(".jpg", "_gt.ply"), process=False)
    iou = metrics.volume_iou((np.asarray(mesh.vertices), np.asarray(mesh.faces)),
                             (np.asarray(gt.vertices), np.asarray(gt.faces)), resolution=64)
    sphere = trimesh.creation.icosphere(3, radius=0.5)
    baseline = metrics.volume_iou((sphere.vertices, sphere.faces), (gt.vertices, gt.faces), resolution=64)
    assert iou > baseline, (iou, baseline)
