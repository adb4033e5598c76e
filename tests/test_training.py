"""Training: two steps of every variant, determinism, resume, corrupt checkpoints, DDP."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from models.networks import SDFConfig
from models.train import Trainer, load_checkpoint, parse_args
from tests.fixtures_data import tiny_checkpoint, tiny_dataset  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]


def _args(data, out, *extra):
    return parse_args(
        [
            "--data",
            str(data),
            "--out",
            str(out),
            "--preset",
            "tiny",
            "--batch",
            "4",
            "--points",
            "128",
            "--surface-points",
            "64",
            "--val-every",
            "2",
            "--val-items",
            "4",
            *extra,
        ]
    )


@pytest.mark.parametrize("variant", SDFConfig.VARIANTS)
def test_two_steps_of_every_variant(tiny_dataset, tmp_path, variant):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path, "--steps", "2", "--variant", variant)).run()
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["step"] == 2 and state["sdf_config"]["variant"] == variant
    log = (tmp_path / "log.csv").read_text().splitlines()
    assert log[0].startswith("step,") and len(log) == 2
    assert (tmp_path / "loss_curve.png").is_file()


def test_pose_only_and_shift_head(tiny_dataset, tmp_path):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path, "--steps", "1", "--train", "pose", "--predict-shift")).run()
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["sdf_state"] is None and state["pose_config"]["predict_shift"]


def test_deterministic_and_resume_equals_uninterrupted(tiny_dataset, tmp_path):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path / "a", "--steps", "4")).run()
    Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "2")).run()
    Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "4")).run()  # resumes at step 2
    a = load_checkpoint(tmp_path / "a" / "checkpoint.pt")
    b = load_checkpoint(tmp_path / "b" / "checkpoint.pt")
    assert a["step"] == b["step"] == 4
    for key in a["sdf_state"]:
        assert torch.equal(a["sdf_state"][key], b["sdf_state"][key]), key
    for key in a["pose_state"]:
        assert torch.equal(a["pose_state"][key], b["pose_state"][key]), key


def test_checkpoint_loads_weights_only(tiny_checkpoint):  # noqa: F811
    state = torch.load(tiny_checkpoint, weights_only=True)
    assert state["train_config"]["preset"] == "tiny"


def test_corrupt_checkpoint_gives_a_clear_error(tmp_path, tiny_checkpoint):  # noqa: F811
    bad = tmp_path / "checkpoint.pt"
    bad.write_bytes(tiny_checkpoint.read_bytes()[:1000])
    with pytest.raises(SystemExit, match="cannot read checkpoint"):
        load_checkpoint(bad)


def test_ddp_two_cpu_processes(tiny_dataset, tmp_path):  # noqa: F811
    """torchrun with 2 processes on the gloo backend trains and checkpoints."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc-per-node",
        "2",
        "--master-port",
        "29517",
        "-m",
        "models.train",
        "--data",
        str(tiny_dataset),
        "--out",
        str(tmp_path),
        "--preset",
        "tiny",
        "--batch",
        "2",
        "--points",
        "64",
        "--surface-points",
        "32",
        "--steps",
        "2",
        "--val-every",
        "2",
        "--val-items",
        "2",
        "--threads",
        "1",
    ]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["step"] == 2
