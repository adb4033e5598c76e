"""Give a checkpoint's lookat camera network the shift head, so that training continues with it.

    python scripts/add_shift_head.py RUN/checkpoint.pt NEW_RUN/checkpoint.pt

The head's last layer gains the three shift outputs with zero weights and bias (tanh(0) = 0: the
network's cameras are unchanged until training moves them); the optimiser state is dropped
(models.train continues a weights-only checkpoint with fresh Adam moments), the step and the
schedule's position are kept and the validation best is reset (best.pt: among networks with the
head).  For a camera network trained on re-cropped views (models.train --framing): the crop
moves the object's centre off the image centre, where a lookat camera cannot follow.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models.train import load_checkpoint  # noqa: E402


def add_shift_head(src: Path, dst: Path) -> None:
    state = load_checkpoint(src)
    config = state.get("pose_config")
    if config is None or config.get("parametrisation", "lookat") != "lookat":
        raise SystemExit(f"{src}: no lookat camera network")
    if config.get("predict_shift"):
        raise SystemExit(f"{src}: its camera network has a shift head already")
    pose = dict(state["pose_state"])
    weight, bias = pose["head.4.weight"], pose["head.4.bias"]
    pose["head.4.weight"] = torch.cat([weight, torch.zeros(3, weight.shape[1])])
    pose["head.4.bias"] = torch.cat([bias, torch.zeros(3)])
    state = {
        **state,
        "pose_state": pose,
        "pose_config": {**config, "predict_shift": True},
        "train_config": {**state["train_config"], "predict_shift": True},
        "opt_pose": None,
        "best": None,  # best.pt of the new run: selected among networks with the head
    }
    dst.parent.mkdir(parents=True, exist_ok=True)
    torch.save(state, dst)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__.split("\n\n")[1].strip())
    add_shift_head(Path(sys.argv[1]), Path(sys.argv[2]))
