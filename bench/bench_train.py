"""Training speed: samples/s of one optimiser step, plain vs fast (split-weight, projected-map)
SDF decoder (with --sdf-channels-last also the plain one in channels-last layout), slim, lite0
and paper presets, and of the camera network in contiguous vs channels-last layout, on this
machine's cores.  A preset may name the encoder's input size: lite0:224 (the lite0 preset at
224 px; default 137).

    python bench/bench_train.py [--steps 4] [--points 1024 2048] [--presets slim lite0 lite0:224 paper]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, table  # noqa: E402
from disn_cli import camera  # noqa: E402
from disn_cli import conventions as cv  # noqa: E402
from models.networks import PoseNet, SDFNet, camera_loss, sdf_loss  # noqa: E402
from models.train import TrainConfig, freeze_batch_norm, network_configs  # noqa: E402


def step_seconds(net, batch, points, fast, steps, layout=torch.contiguous_format):
    """Median seconds of an SDF-network step with images (and the encoder's weights) in ``layout``."""
    net = net.to(memory_format=layout)
    K, RT = camera.from_r2n2(30, 25, 0, 0.8, object_scale=cv.VIEW_SCALE)
    K = torch.tensor(K, dtype=torch.float32)[None].repeat(batch, 1, 1)
    RT = torch.tensor(RT, dtype=torch.float32)[None].repeat(batch, 1, 1)
    images = torch.rand(batch, 3, 137, 137).contiguous(memory_format=layout)
    pts = torch.rand(batch, points, 3) * 2 - 1
    gt = torch.rand(batch, points) * 0.2 - 0.1
    opt = torch.optim.Adam(net.parameters(), 1e-4)
    times = []
    for _ in range(steps + 1):
        t = time.perf_counter()
        loss = sdf_loss(net(images, K, RT, pts, fast=fast), gt, net.config.variant)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t)
    return float(np.median(times[1:]))


def pose_step_seconds(pose, batch, layout, steps):
    """Median seconds of a camera-network step (frozen-BN training mode as models.train for a
    pretrained encoder) with images in ``layout``."""
    opt = torch.optim.Adam(pose.parameters(), 1e-4)
    images = torch.rand(batch, 3, 137, 137).contiguous(memory_format=layout)
    _, RT = camera.from_r2n2(30, 25, 0, 0.8, object_scale=cv.VIEW_SCALE)
    RT = torch.tensor(RT, dtype=torch.float32)[None].repeat(batch, 1, 1)
    pose.train()
    if pose.config.encoder.pretrained:
        freeze_batch_norm(pose.encoder)
    times = []
    for _ in range(steps + 1):
        t = time.perf_counter()
        loss = camera_loss(pose(images)["RT"], RT, torch.rand(batch, 512, 3))
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t)
    return float(np.median(times[1:]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--points", type=int, nargs="+", default=[1024, 2048])
    parser.add_argument("--presets", nargs="+", default=["slim", "lite0", "lite0:224", "paper"])
    parser.add_argument(
        "--sdf-channels-last", action="store_true", help="also the plain SDF step in channels-last layout"
    )
    args = parser.parse_args()
    rows = []
    for preset in args.presets:
        name, _, px = preset.partition(":")
        sdf_cfg, pose_cfg = network_configs(TrainConfig(preset=name, input_px=int(px or 0)))
        torch.manual_seed(0)
        net = SDFNet(sdf_cfg)
        for points in args.points:
            for fast in (False, True):
                s = step_seconds(net, args.batch, points, fast, args.steps)
                rows.append([preset, points, "fast" if fast else "plain", s, args.batch / s, args.batch * points / s])
            if args.sdf_channels_last:
                s = step_seconds(net, args.batch, points, False, args.steps, torch.channels_last)
                rows.append([preset, points, "plain, channels-last", s, args.batch / s, args.batch * points / s])
                net = net.to(memory_format=torch.contiguous_format)
        for layout in (torch.contiguous_format, torch.channels_last):  # models.train: channels-last for lite0
            torch.manual_seed(0)
            s = pose_step_seconds(PoseNet(pose_cfg).to(memory_format=layout), args.batch, layout, args.steps)
            form = "pose net" + (", channels-last" if layout == torch.channels_last else "")
            rows.append([preset, "-", form, s, args.batch / s, "-"])
    print(f"Machine: {machine()}; torch {torch.__version__}, {torch.get_num_threads()} threads; batch {args.batch}\n")
    print(table(["preset", "points/image", "form", "s/step", "images/s", "points/s"], rows))


if __name__ == "__main__":
    main()
