"""Training of the camera-pose and SDF networks (separately, as the paper: the SDF network uses
ground-truth cameras; both can run in one process over the same batches).

    python -m models.train --data DATA --out runs/default --preset slim --max-minutes 100
    torchrun --nproc-per-node 2 -m models.train --data DATA --out runs/ddp ...   (DDP, gloo on CPU)

A run folder holds checkpoint.pt (everything needed to resume: configs, weights, optimiser
states, step, data position), log.csv, loss_curve.png.  Rerunning the same command resumes.
Checkpoints hold only tensors and plain containers and load with torch.load(weights_only=True).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from models.dataset import ShapeViews
from models.networks import (
    EncoderConfig,
    PoseConfig,
    PoseNet,
    SDFConfig,
    SDFNet,
    camera_errors,
    camera_loss,
    sdf_loss,
    slim_encoder,
)


def _opt(default, help_text: str):
    """A config field with its command-line help."""
    return field(default=default, metadata={"help": help_text})


@dataclass
class TrainConfig:
    """Every training option; the command-line flags and their help are generated from this."""

    data: str = _opt("", "data set folder (models.data layout)")
    out: str = _opt("runs/default", "run folder (resumes if present)")
    train: str = _opt("both", "which networks: sdf | pose | both")
    preset: str = _opt("slim", "network size: slim (CPU) | paper (VGG-16)")
    variant: str = _opt("two-stream", "SDF variant: two-stream | one-stream | global | binary")
    steps: int = _opt(100000, "stop after this many optimiser steps")
    max_minutes: float = _opt(0.0, "stop (and checkpoint) after this wall time; 0 = no limit")
    batch: int = _opt(16, "images per step (per process under DDP)")
    points: int = _opt(1024, "SDF points per image per step (paper: 2048)")
    surface_points: int = _opt(512, "points per image for the camera loss")
    lr: float = _opt(1e-4, "Adam learning rate")
    beta1: float = _opt(0.9, "Adam beta1 (DISN code: 0.5)")
    lr_decay_every_samples: int = _opt(200000, "multiply lr by lr_decay every this many images (code: 0.9 / 200k)")
    lr_decay: float = _opt(0.9, "lr decay factor")
    fast: bool = _opt(
        False,
        "use the split-weight / projected-map form in training (slower at training "
        "point counts: see bench/bench_train.py)",
    )
    predict_shift: bool = _opt(False, "pose shift head (for 'hard' views)")
    seed: int = _opt(0, "seed of weights init and data order")
    threads: int = _opt(0, "torch intra-op threads; 0 = torch default")
    val_every: int = _opt(500, "validate every this many steps")
    val_items: int = _opt(96, "validation (shape, view) items")
    checkpoint_every_s: float = _opt(300.0, "checkpoint at least this often")
    max_views: int = _opt(0, "use at most this many views per shape; 0 = all")


def network_configs(cfg: TrainConfig) -> tuple[SDFConfig, PoseConfig]:
    if cfg.preset == "slim":
        sdf = SDFConfig(
            variant=cfg.variant, encoder=slim_encoder(), point_widths=(64, 128, 256), decoder_widths=(256, 128)
        )
        pose = PoseConfig(encoder=slim_encoder(), hidden=256, predict_shift=cfg.predict_shift)
    elif cfg.preset == "tiny":  # smoke tests only
        enc = EncoderConfig(width=0.125, input_size_px=64, global_dim=32, global_pool_px=2)
        sdf = SDFConfig(variant=cfg.variant, encoder=enc, point_widths=(16, 32), decoder_widths=(32, 16))
        pose = PoseConfig(encoder=enc, hidden=32, predict_shift=cfg.predict_shift)
    elif cfg.preset == "paper":
        sdf = SDFConfig(variant=cfg.variant)
        pose = PoseConfig(predict_shift=cfg.predict_shift)
    else:
        raise ValueError(f"unknown preset {cfg.preset!r}: slim | paper | tiny")
    return sdf, pose


def config_hash(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]


def parse_args(argv=None) -> TrainConfig:
    parser = argparse.ArgumentParser(prog="python -m models.train", description=__doc__.split("\n")[0])
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            parser.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=f.default, help=f.metadata.get("help")
            )
        else:
            kind = {"int": int, "float": float, "str": str}.get(f.type, str)
            parser.add_argument(flag, type=kind, default=f.default, help=f.metadata.get("help"))
    return TrainConfig(**vars(parser.parse_args(argv)))


def load_checkpoint(path: Path) -> dict:
    """Load a checkpoint safely (weights_only); a corrupt file gives a one-line error."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for corrupt files
        raise SystemExit(
            f"{path}: cannot read checkpoint ({type(exc).__name__}: {exc}); delete it to start over"
        ) from None


def build_models(state: dict) -> tuple[SDFNet | None, PoseNet | None]:
    """Networks from a checkpoint's stored configs and weights (eval mode)."""
    sdf_net = pose_net = None
    if state.get("sdf_config") is not None:
        sdf_net = SDFNet(SDFConfig(**state["sdf_config"]))
        sdf_net.load_state_dict(state["sdf_state"])
        sdf_net.eval()
    if state.get("pose_config") is not None:
        pose_net = PoseNet(PoseConfig(**state["pose_config"]))
        pose_net.load_state_dict(state["pose_state"])
        pose_net.eval()
    return sdf_net, pose_net


class Trainer:
    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        if self.world > 1:
            torch.distributed.init_process_group("gloo")
        if cfg.threads:
            torch.set_num_threads(cfg.threads)
        self.out = Path(cfg.out)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(cfg.seed)
        sdf_cfg, pose_cfg = network_configs(cfg)
        self.sdf_cfg = sdf_cfg if cfg.train in ("sdf", "both") else None
        self.pose_cfg = pose_cfg if cfg.train in ("pose", "both") else None
        self.sdf_net = SDFNet(self.sdf_cfg) if self.sdf_cfg else None
        self.pose_net = PoseNet(self.pose_cfg) if self.pose_cfg else None
        betas = (cfg.beta1, 0.999)
        self.opt_sdf = torch.optim.Adam(self.sdf_net.parameters(), cfg.lr, betas=betas) if self.sdf_net else None
        self.opt_pose = torch.optim.Adam(self.pose_net.parameters(), cfg.lr, betas=betas) if self.pose_net else None
        self.train_set = ShapeViews(
            cfg.data, "train", cfg.points, cfg.surface_points, cfg.seed, max_views=cfg.max_views or None
        )
        self.val_set = ShapeViews(
            cfg.data, "val", cfg.points, cfg.surface_points, cfg.seed + 1, max_views=cfg.max_views or None
        )
        self.step = 0
        self.epoch = 0
        self.position = 0  # index into this epoch's permutation
        self.seconds = 0.0
        self.ckpt_path = self.out / "checkpoint.pt"
        if self.ckpt_path.exists():
            self._resume(load_checkpoint(self.ckpt_path))
        self.ddp_sdf = self._wrap(self.sdf_net)
        self.ddp_pose = self._wrap(self.pose_net)
        self.stop_requested = False

    def _wrap(self, net):
        if net is None or self.world == 1:
            return net
        return torch.nn.parallel.DistributedDataParallel(net)

    def _resume(self, state: dict) -> None:
        if state["train_config"]["preset"] != self.cfg.preset or state["train_config"]["variant"] != self.cfg.variant:
            raise SystemExit(f"{self.ckpt_path}: was trained with another preset/variant; use another --out")
        # a weights-only checkpoint (the committed one) continues with fresh optimiser moments
        if self.sdf_net is not None:
            self.sdf_net.load_state_dict(state["sdf_state"])
            if state.get("opt_sdf"):
                self.opt_sdf.load_state_dict(state["opt_sdf"])
        if self.pose_net is not None:
            self.pose_net.load_state_dict(state["pose_state"])
            if state.get("opt_pose"):
                self.opt_pose.load_state_dict(state["opt_pose"])
        self.step, self.epoch, self.position = state["step"], state["epoch"], state["position"]
        self.seconds = state.get("seconds", 0.0)
        torch.set_rng_state(state["torch_rng"])
        if self.rank == 0:
            print(f"resumed {self.ckpt_path} at step {self.step}", flush=True)

    def checkpoint(self) -> None:
        if self.rank != 0:
            return
        state = {
            "train_config": dataclasses.asdict(self.cfg),
            "sdf_config": dataclasses.asdict(self.sdf_cfg) if self.sdf_cfg else None,
            "pose_config": dataclasses.asdict(self.pose_cfg) if self.pose_cfg else None,
            "sdf_state": self.sdf_net.state_dict() if self.sdf_net else None,
            "pose_state": self.pose_net.state_dict() if self.pose_net else None,
            "opt_sdf": self.opt_sdf.state_dict() if self.opt_sdf else None,
            "opt_pose": self.opt_pose.state_dict() if self.opt_pose else None,
            "step": self.step,
            "epoch": self.epoch,
            "position": self.position,
            "seconds": self.seconds,
            "torch_rng": torch.get_rng_state(),
            "categories": self.train_set.categories,
        }
        tmp = self.ckpt_path.with_suffix(".tmp")
        torch.save(state, tmp)
        os.replace(tmp, self.ckpt_path)

    def permutation(self) -> np.ndarray:
        perm = np.random.default_rng([self.cfg.seed, self.epoch]).permutation(len(self.train_set))
        return perm[self.rank :: self.world]

    def next_batch(self) -> dict:
        perm = self.permutation()
        if self.position + self.cfg.batch > len(perm):
            self.epoch += 1
            self.position = 0
            perm = self.permutation()
        self.train_set.epoch = self.epoch
        idx = perm[self.position : self.position + self.cfg.batch]
        self.position += self.cfg.batch
        items = [self.train_set[int(i)] for i in idx]
        return {k: torch.stack([torch.as_tensor(it[k]) for it in items]) for k in items[0]}

    def lr_now(self) -> float:
        samples = self.step * self.cfg.batch * self.world
        return self.cfg.lr * self.cfg.lr_decay ** (samples // self.cfg.lr_decay_every_samples)

    def train_step(self, batch: dict) -> dict:
        losses = {}
        lr = self.lr_now()
        if self.sdf_net is not None:
            self.sdf_net.train()
            for g in self.opt_sdf.param_groups:
                g["lr"] = lr
            pred = self.ddp_sdf(batch["image"], batch["K"], batch["RT"], batch["points"], fast=self.cfg.fast)
            loss = sdf_loss(pred, batch["sdf"], self.sdf_cfg.variant)
            self.opt_sdf.zero_grad(set_to_none=True)
            loss.backward()
            self.opt_sdf.step()
            losses["sdf_loss"] = loss.item()
        if self.pose_net is not None:
            self.pose_net.train()
            for g in self.opt_pose.param_groups:
                g["lr"] = lr
            out = self.ddp_pose(batch["image"])
            loss = camera_loss(out["RT"], batch["RT"], batch["surface_points"])
            self.opt_pose.zero_grad(set_to_none=True)
            loss.backward()
            self.opt_pose.step()
            losses["cam_loss"] = loss.item()
        return losses

    @torch.no_grad()
    def validate(self) -> dict:
        metrics = {}
        n = min(self.cfg.val_items, len(self.val_set))
        if n == 0:
            return metrics
        idx = np.linspace(0, len(self.val_set) - 1, n).astype(int)
        l1, sign, d2, d3 = [], [], [], []
        for start in range(0, n, 16):
            items = [self.val_set[int(i)] for i in idx[start : start + 16]]
            b = {k: torch.stack([torch.as_tensor(it[k]) for it in items]) for k in items[0]}
            if self.sdf_net is not None:
                self.sdf_net.eval()
                out = self.sdf_net(b["image"], b["K"], b["RT"], b["points"], fast=True)
                field_pred = SDFNet.to_sdf(out, self.sdf_cfg.variant)
                if self.sdf_cfg.variant != "binary":
                    l1.append((field_pred - b["sdf"]).abs().mean().item())
                sign.append(((field_pred < 0) == (b["sdf"] < 0)).float().mean().item())
            if self.pose_net is not None:
                self.pose_net.eval()
                RT = self.pose_net(b["image"])["RT"]
                e3, e2 = camera_errors(RT, b["RT"], b["K"], b["surface_points"])
                d3 += e3.tolist()
                d2 += e2.tolist()
        if l1:
            metrics["val_sdf_l1"] = float(np.mean(l1))
        if sign:
            metrics["val_sign_acc"] = float(np.mean(sign))
        if d2:
            metrics["val_d2d_px"] = float(np.mean(d2))
            metrics["val_d3d"] = float(np.mean(d3))
        return metrics

    def log(self, row: dict) -> None:
        if self.rank != 0:
            return
        path = self.out / "log.csv"
        fields = [
            "step",
            "epoch",
            "seconds",
            "lr",
            "sdf_loss",
            "cam_loss",
            "val_sdf_l1",
            "val_sign_acc",
            "val_d2d_px",
            "val_d3d",
        ]
        new = not path.exists()
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)

    def run(self) -> None:
        cfg = self.cfg
        signal.signal(signal.SIGTERM, lambda *_: setattr(self, "stop_requested", True))
        start = time.perf_counter()
        start_seconds = self.seconds
        last_ckpt = time.perf_counter()
        running: dict[str, list] = {}
        if self.rank == 0:
            print(
                f"train items {len(self.train_set)}, val items {len(self.val_set)}, from step {self.step}", flush=True
            )
        try:
            while self.step < cfg.steps:
                losses = self.train_step(self.next_batch())
                self.step += 1
                self.seconds = start_seconds + time.perf_counter() - start
                for k, v in losses.items():
                    running.setdefault(k, []).append(v)
                if self.step % 50 == 0 and self.rank == 0:
                    print(
                        f"step {self.step} "
                        + " ".join(f"{k} {np.mean(v):.4f}" for k, v in running.items())
                        + f" {self.seconds / 60:.1f} min",
                        flush=True,
                    )
                if self.step % cfg.val_every == 0 or self.step == cfg.steps:
                    row = {
                        "step": self.step,
                        "epoch": self.epoch,
                        "seconds": round(self.seconds, 1),
                        "lr": self.lr_now(),
                        **{k: float(np.mean(v)) for k, v in running.items()},
                    }
                    if self.rank == 0:
                        row.update(self.validate())
                    running = {}
                    self.log(row)
                    if self.rank == 0:
                        plot_curves(self.out / "log.csv", self.out / "loss_curve.png")
                if time.perf_counter() - last_ckpt > cfg.checkpoint_every_s:
                    self.checkpoint()
                    last_ckpt = time.perf_counter()
                stop = self.stop_requested or bool(
                    cfg.max_minutes and self.seconds - start_seconds > cfg.max_minutes * 60
                )
                if self.world > 1:  # all ranks stop after the same step (a lone one would hang a collective)
                    flag = torch.tensor([float(stop)])
                    torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
                    stop = bool(flag.item())
                if stop:
                    break
        except KeyboardInterrupt:
            pass
        self.checkpoint()
        if self.world > 1:
            # every rank done (rank 0 validates and writes alone) before the group goes: a rank
            # that tore gloo down while the other still worked aborted once (SIGABRT, "terminate
            # called without an active exception") under a loaded test run
            torch.distributed.barrier()
            torch.distributed.destroy_process_group()


def plot_curves(csv_path: Path, png_path: Path) -> None:
    """Loss and validation curves as a PNG (PIL only), one panel per logged series."""
    from PIL import Image, ImageDraw

    rows = list(csv.DictReader(open(csv_path)))
    series = [
        k for k in ("sdf_loss", "cam_loss", "val_sdf_l1", "val_sign_acc", "val_d2d_px") if any(r.get(k) for r in rows)
    ]
    if not rows or not series:
        return
    W, H, pad = 420, 220, 40
    img = Image.new("RGB", (W * len(series), H), "white")
    draw = ImageDraw.Draw(img)
    for i, key in enumerate(series):
        pts = [(float(r["step"]), float(r[key])) for r in rows if r.get(key)]
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        x0, x1 = min(xs), max(xs) if max(xs) > min(xs) else min(xs) + 1
        lo, hi = min(ys), max(ys) if max(ys) > min(ys) else min(ys) + 1e-9
        ox = i * W
        draw.rectangle([ox + pad, pad // 2, ox + W - 10, H - pad], outline="black")
        line = [
            (ox + pad + (x - x0) / (x1 - x0) * (W - pad - 10), H - pad - (y - lo) / (hi - lo) * (H - 1.5 * pad))
            for x, y in pts
        ]
        if len(line) > 1:
            draw.line(line, fill=(200, 40, 40), width=2)
        draw.text((ox + pad, 2), f"{key}  last {ys[-1]:.4g}", fill="black")
        draw.text((ox + pad, H - pad + 4), f"step {int(x0)} .. {int(x1)}   [{lo:.3g}, {hi:.3g}]", fill="black")
    img.save(png_path)


def main(argv=None) -> int:
    cfg = parse_args(argv)
    if not cfg.data:
        raise SystemExit("--data is required")
    Trainer(cfg).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
