"""scripts/interpolate_weights.py, run as a user runs it, on checkpoints of a real torch module."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "interpolate_weights.py"


def _checkpoint(path: Path, seed: int, step: int) -> dict:
    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Conv2d(3, 4, 3), torch.nn.BatchNorm2d(4), torch.nn.Linear(4, 2))
    net[1].num_batches_tracked += step  # an integer tensor, which is not interpolated
    ckpt = {"sdf_state": net.state_dict(), "pose_state": None, "opt_sdf": {"state": {}}, "step": step}
    torch.save(ckpt, path)
    return ckpt


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.0])
def test_interpolates_floating_tensors_and_keeps_the_tuned_checkpoint(tmp_path, alpha):
    start = _checkpoint(tmp_path / "a.pt", seed=0, step=10)
    tuned = _checkpoint(tmp_path / "b.pt", seed=1, step=25)
    out = tmp_path / "run" / "checkpoint.pt"
    proc = _run(str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--alpha", str(alpha), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    got = torch.load(out, weights_only=True)
    assert got["step"] == 25 and got["opt_sdf"] is None
    assert got["interpolation"]["alpha"] == alpha
    for name, t in got["sdf_state"].items():
        if t.is_floating_point():
            want = (1 - alpha) * start["sdf_state"][name] + alpha * tuned["sdf_state"][name]
            torch.testing.assert_close(t, want)
        else:
            assert torch.equal(t, tuned["sdf_state"][name])
    assert not list(out.parent.glob("*.tmp"))


def test_networks_of_different_shapes_are_a_one_line_error(tmp_path):
    _checkpoint(tmp_path / "a.pt", seed=0, step=1)
    torch.manual_seed(0)
    other = torch.nn.Sequential(torch.nn.Conv2d(3, 8, 3), torch.nn.BatchNorm2d(8), torch.nn.Linear(8, 2))
    torch.save({"sdf_state": other.state_dict(), "step": 2}, tmp_path / "b.pt")
    out = tmp_path / "c.pt"
    proc = _run(str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--out", str(out))
    assert proc.returncode != 0
    assert "shape" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_a_checkpoint_without_the_network_is_refused(tmp_path):
    _checkpoint(tmp_path / "a.pt", seed=0, step=1)
    _checkpoint(tmp_path / "b.pt", seed=1, step=2)
    proc = _run(str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--net", "pose", "--out", str(tmp_path / "c.pt"))
    assert proc.returncode != 0 and "holds no pose network" in proc.stderr
    proc = _run(str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--alpha", "1.5", "--out", str(tmp_path / "c.pt"))
    assert proc.returncode != 0 and "--alpha" in proc.stderr
