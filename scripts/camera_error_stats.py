"""How a camera network errs, beside the simulated error ``models.train --camera-jitter`` draws.

For views of a split re-cropped as the CLI frames them, the camera network's RT (read with the
fixed model intrinsics, as the CLI reads it) is compared with the crop's rigid camera
(:func:`models.networks.reframed_camera`), split into the parts :func:`models.networks.perturbed_camera`
models: the object's turn about its origin (degrees), the distance factor and the image offset
of the object's centre (focal lengths); plus d_2D (crop pixels, mean over surface points) and,
where the data set records its shapes' turn symmetries (symmetries.json), the symmetry-aware
d_2D (the nearest of the true camera's copies turned by a symmetry, ``models.symmetry``).  The
same table for the jitter's draws (every item jittered) shows whether its sigmas match.

    python scripts/camera_error_stats.py --pose-checkpoint models/checkpoints/lite0_camera_candidate.pt \\
        --data data/v2 [--split val] [--items 480] [--jitter-turn-deg 12] [--jitter-log-distance 0.08] \\
        [--jitter-offset 0.02]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from disn_cli import conventions as cv  # noqa: E402
from models.dataset import CameraJitter, ShapeViews  # noqa: E402
from models.networks import camera_error_parts, camera_errors, perturbed_camera, reframed_camera  # noqa: E402
from models.shapes import OBJECT_CATEGORIES  # noqa: E402
from models.train import TrainConfig, build_models, collate, load_checkpoint, validation_indices  # noqa: E402


def parts_table(name: str, RT: torch.Tensor, rigid: torch.Tensor, K_model: torch.Tensor, batch: dict) -> list[str]:
    """Rows '| name | quantity | median | mean | p75 | p90 |' of RT (B, 3, 4) against rigid (B, 3, 4)."""
    parts = camera_error_parts(RT, rigid)
    d2 = camera_errors(RT, batch["RT"], batch["K"], batch["surface_points"], K_pred=K_model)[1]
    values = {
        "turn, deg": parts["turn_deg"],
        "|log distance factor|": parts["distance_factor"].log().abs(),
        "centre offset, focal lengths": parts["offset"],
        "d_2D, crop px": d2,
    }
    if "symmetry" in batch:
        values["d_2D symmetry-aware, crop px"] = camera_errors(
            RT, batch["RT"], batch["K"], batch["surface_points"], K_pred=K_model, symmetry=batch["symmetry"]
        )[1]
    rows = []
    for quantity, v in values.items():
        v = v.double().numpy()
        q = np.percentile(v, [50, 75, 90])
        rows.append(f"| {name} | {quantity} | {q[0]:.3f} | {v.mean():.3f} | {q[1]:.3f} | {q[2]:.3f} |")
    return rows


def category_table(RT: torch.Tensor, rigid: torch.Tensor, K_model: torch.Tensor, batch: dict, data) -> list[str]:
    """Per category, rows of the camera network's RT (B, 3, 4) against rigid (B, 3, 4): items,
    d_2D mean and median, the share turned by more than 45 deg; where the data set records turn
    symmetries, the symmetry-aware d_2D mean and the share of items whose shape has one."""
    d2 = camera_errors(RT, batch["RT"], batch["K"], batch["surface_points"], K_pred=K_model)[1].double().numpy()
    turned = camera_error_parts(RT, rigid)["turn_deg"].double().numpy() > 45.0
    columns = {
        "d_2D mean": lambda m: f"{d2[m].mean():.1f}",
        "d_2D median": lambda m: f"{np.median(d2[m]):.1f}",
        "turned > 45 deg": lambda m: f"{turned[m].mean():.2f}",
    }
    if "symmetry" in batch:
        aware = camera_errors(
            RT, batch["RT"], batch["K"], batch["surface_points"], K_pred=K_model, symmetry=batch["symmetry"]
        )[1].double()
        symmetric = batch["symmetry"][:, 1:].any(dim=1).numpy()
        columns["symmetry-aware d_2D mean"] = lambda m: f"{aware.numpy()[m].mean():.1f}"
        columns["shape turn-symmetric"] = lambda m: f"{symmetric[m].mean():.2f}"
    rows = ["| category | items | " + " | ".join(columns) + " |", "|---|---|" + "---|" * len(columns)]
    categories = batch["category"].numpy()
    for index in sorted(set(categories.tolist())):
        m = categories == index
        cells = " | ".join(cell(m) for cell in columns.values())
        rows.append(f"| {data.categories[index]} | {int(m.sum())} | {cells} |")
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pose-checkpoint", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--items", type=int, default=480, help="(shape, view) items, shapes evenly spread")
    parser.add_argument("--views", type=int, default=4, help="views per shape, a seeded draw")
    defaults = TrainConfig()  # the jitter's sigmas default to models.train's
    parser.add_argument("--jitter-turn-deg", type=float, default=defaults.jitter_turn_deg)
    parser.add_argument("--jitter-log-distance", type=float, default=defaults.jitter_log_distance)
    parser.add_argument("--jitter-offset", type=float, default=defaults.jitter_offset)
    args = parser.parse_args(argv)
    _, pose_net = build_models(load_checkpoint(Path(args.pose_checkpoint)))
    if pose_net is None:
        raise SystemExit(f"{args.pose_checkpoint}: no camera network in this checkpoint")
    pose_net.eval()
    data = ShapeViews(args.data, args.split, 16, 512, seed=1, framing=True, categories=list(OBJECT_CATEGORIES))
    indices = validation_indices(data, args.items, args.views, seed=0)
    K_model = torch.tensor(cv.intrinsics(pose_net.config.image_size_px), dtype=torch.float32)
    jitter = CameraJitter(1.0, args.jitter_turn_deg, args.jitter_log_distance, args.jitter_offset)
    predicted, simulated, truth, batches = [], [], [], []
    with torch.no_grad():
        for start in range(0, len(indices), 32):
            batch = collate([data.item(int(i), 0) for i in indices[start : start + 32]])
            rigid = reframed_camera(batch["RT"], K_model, batch["K"])
            draws = collate([jitter.draw(np.random.default_rng([0, int(i), 2])) for i in indices[start : start + 32]])
            predicted.append(pose_net(batch["image"])["RT"])
            simulated.append(
                perturbed_camera(rigid, draws["jitter_turn"], draws["jitter_distance"], draws["jitter_offset"])
            )
            truth.append(rigid)
            batches.append(batch)
    keys = ("surface_points", "K", "RT", "category") + (("symmetry",) if data.symmetries is not None else ())
    batch = {k: torch.cat([b[k] for b in batches]) for k in keys}
    rigid = torch.cat(truth)
    print(f"{len(indices)} items of {args.data} {args.split} (object categories), re-cropped as the CLI frames them")
    print(f"camera network: {args.pose_checkpoint}")
    print(
        f"jitter: turn |N(0, {args.jitter_turn_deg} deg)|, log distance N(0, {args.jitter_log_distance}), "
        f"offset N(0, {args.jitter_offset}) per axis\n"
    )
    print("| camera | quantity | median | mean | p75 | p90 |")
    print("|---|---|---|---|---|---|")
    for row in parts_table("camera network", torch.cat(predicted), rigid, K_model, batch):
        print(row)
    for row in parts_table("jitter", torch.cat(simulated), rigid, K_model, batch):
        print(row)
    print()
    for row in category_table(torch.cat(predicted), rigid, K_model, batch, data):
        print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
