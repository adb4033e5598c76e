"""Training of the camera-pose and SDF networks (separately, as the paper: the SDF network uses
ground-truth cameras; both can run in one process over the same batches).

    python -m models.train --data DATA --out runs/default --preset slim --max-minutes 100
    torchrun --nproc-per-node 2 -m models.train --data DATA --out runs/ddp ...   (DDP, gloo on CPU)
    python -m models.train ... --device cuda      (a GPU; torchrun with --device cuda: one GPU a process, NCCL)

A run folder holds checkpoint.pt (everything needed to resume: configs, weights, optimiser
states, step, data position; the learning-rate schedule is a function of the step), best.pt (the
networks at the best validation so far: SDF L1, or sign accuracy for ``binary``, or the camera's
d_2D when only the camera network trains; a value measured on other validation items, as after
the data set grew, does not count), log.csv, loss_curve.png.  Rerunning the same command
resumes, so a long run is a series of ``--max-minutes`` segments.  Checkpoints hold only tensors
and plain containers and load with torch.load(weights_only=True); they hold CPU tensors whatever
``--device`` trained them, so a run moves between a CPU and a GPU machine.

Schedule (``--schedule cosine``): linear warm-up over ``--warmup-steps``, then cosine decay to
``--lr-floor`` x lr at ``--total-steps``, counted from step ``--cycle-start`` (0; a later
step restarts the cycle on a resumed run's weights); a pretrained encoder's parameters get
``--encoder-lr-scale`` x that, and its BatchNorm statistics stay frozen (``--frozen-bn``, the
default for a pretrained encoder: batches of 16 on a CPU make batch statistics noisy).
Gradients are clipped to norm ``--clip-grad``.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import hashlib
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from disn_cli import conventions as cv
from models.dataset import CameraJitter, ShapeViews
from models.encoders import load_imagenet_weights
from models.networks import (
    EncoderConfig,
    PoseConfig,
    PoseNet,
    SDFConfig,
    SDFNet,
    camera_errors,
    camera_loss,
    camera_loss_reframed,
    lite0_encoder,
    perturbed_camera,
    reframed_camera,
    sdf_loss,
    slim_encoder,
)
from models.shapes import CATEGORY_FREE, OBJECT_CATEGORIES

PRESETS = ("slim", "lite0", "paper", "tiny")
#: Splits a run never trains on (held-out shape families).
HELD_OUT_SPLITS = ("heldout", "test")


def _opt(default, help_text: str):
    """A config field with its command-line help."""
    return field(default=default, metadata={"help": help_text})


@dataclass
class TrainConfig:
    """Every training option; the command-line flags and their help are generated from this."""

    data: str = _opt("", "data set folder (models.data layout)")
    out: str = _opt("runs/default", "run folder (resumes if present)")
    train: str = _opt("both", "which networks: sdf | pose | both")
    preset: str = _opt(
        "slim",
        "networks: slim (quarter-width VGG-16 from scratch, CPU) | lite0 (ImageNet-pretrained "
        "EfficientNet-Lite0 encoder, slim decoders) | paper (VGG-16) | tiny (smoke tests)",
    )
    input_px: int = _opt(
        0, "encoder input size, px (images are resized inside the network; DISN: 224); 0 = the preset's (lite0: 137)"
    )
    variant: str = _opt("two-stream", "SDF variant: two-stream | one-stream | global | binary")
    split_train: str = _opt("train", "split to train on (never a held-out one: heldout, test)")
    split_val: str = _opt("val", "split to validate on")
    steps: int = _opt(100000, "stop after this many optimiser steps")
    max_minutes: float = _opt(0.0, "stop (and checkpoint) after this wall time; 0 = no limit")
    batch: int = _opt(16, "images per step (per process under DDP)")
    points: int = _opt(1024, "SDF points per image per step (paper: 2048)")
    surface_points: int = _opt(512, "points per image for the camera loss")
    uniform_share: float = _opt(
        0.0,
        "training only: share of each image's SDF points drawn from the uniform cube samples of a "
        "'bands' samples.npz (the far field); 0 = draw from all samples alike (1/9 uniform)",
    )
    lr: float = _opt(1e-4, "Adam learning rate (peak)")
    beta1: float = _opt(0.9, "Adam beta1 (DISN code: 0.5)")
    schedule: str = _opt("cosine", "lr schedule: cosine (warm-up, cosine decay to a floor) | step (the code's decay)")
    warmup_steps: int = _opt(500, "cosine: linear warm-up over this many steps (at most a tenth of --total-steps)")
    total_steps: int = _opt(
        0, "cosine: the step at which lr reaches the floor; 0 = --steps (give it when a later segment raises --steps)"
    )
    lr_floor: float = _opt(0.05, "cosine: final lr as a fraction of --lr")
    cycle_start: int = _opt(
        0, "cosine: the step its warm-up and decay count from (a warm restart of a resumed run); 0 = step 0"
    )
    lr_decay_every_samples: int = _opt(200000, "step: lr x lr_decay every this many images (code: 0.9 / 200k)")
    lr_decay: float = _opt(0.9, "step: lr decay factor")
    encoder_lr_scale: float = _opt(0.1, "lr factor of a pretrained encoder's parameters")
    frozen_bn: bool | None = _opt(None, "encoder BatchNorm in eval mode (frozen statistics); default: on if pretrained")
    clip_grad: float = _opt(1.0, "clip the gradient norm of each network to this; 0 = off")
    fast: bool = _opt(
        False,
        "use the split-weight / projected-map form in training (slower at training "
        "point counts: see bench/bench_train.py)",
    )
    predict_shift: bool = _opt(False, "pose shift head (for 'hard' views)")
    seed: int = _opt(0, "seed of weights init and data order")
    threads: int = _opt(0, "torch intra-op threads; 0 = torch default")
    device: str = _opt(
        "cpu",
        "where the networks train: cpu | cuda | cuda:N (batches move there after loading; checkpoints are "
        "written with CPU tensors, so a run resumes on either)",
    )
    val_every: int = _opt(500, "validate every this many steps")
    val_items: int = _opt(192, "validation (shape, view) items at most: shapes evenly spread over the split")
    val_views: int = _opt(4, "validation views per shape, a seeded uniform draw; 0 = all views")
    checkpoint_every_s: float = _opt(300.0, "checkpoint at least this often")
    max_views: int = _opt(0, "use at most this many views per shape; 0 = all")
    categories: str = _opt(
        "",
        "train and validate on these categories only (comma-separated); default: all, and for --train pose the "
        "object categories (category-free shapes have no canonical frame for a camera to learn)",
    )
    workers: int = _opt(1, "DataLoader worker processes (image decoding, augmentation); 0 = in the training process")
    augment: bool = _opt(False, "appearance augmentation (background, colour jitter, blur, JPEG, noise)")
    framing: bool = _opt(
        False,
        "re-crop views as the CLI frames its input, K transformed to match (the camera network, which reads its RT "
        "with the fixed model K, then learns the crop's rigid camera: networks.reframed_camera)",
    )
    foreground_ratio: float = _opt(0.8, "--framing: object's longer side / image side (the CLI's default)")
    camera_jitter: float = _opt(
        0.0,
        "SDF network, with --framing: share of training items read through a simulated camera error (the "
        "crop's rigid camera with the model intrinsics, moved: dataset.CameraJitter); 0 = the exact camera always",
    )
    jitter_turn_deg: float = _opt(12.0, "--camera-jitter: sigma of the object's turn about its origin, degrees")
    jitter_log_distance: float = _opt(0.08, "--camera-jitter: sigma of the log camera distance factor")
    jitter_offset: float = _opt(0.02, "--camera-jitter: sigma of the image offset of the centre, focal lengths")
    camera_symmetry: bool = _opt(
        False,
        "camera network: each item's loss takes the nearest of the true camera's copies turned by the shape's turn "
        "symmetries (the data set's symmetries.json, models.symmetry), so that turns no image can tell apart are "
        "not averaged into a half-way camera; best.pt then follows the symmetry-aware val d_2D",
    )
    validate_only: bool = _opt(
        False,
        "train nothing: print the validation metrics of the run folder's checkpoint.pt as JSON (the same subset "
        "and metrics as in training; copy another run's checkpoint there to compare on this data)",
    )


def network_configs(cfg: TrainConfig) -> tuple[SDFConfig, PoseConfig]:
    if cfg.preset == "slim":
        sdf = SDFConfig(
            variant=cfg.variant, encoder=slim_encoder(), point_widths=(64, 128, 256), decoder_widths=(256, 128)
        )
        pose = PoseConfig(encoder=slim_encoder(), hidden=256, predict_shift=cfg.predict_shift)
    elif cfg.preset == "lite0":
        sdf = SDFConfig(
            variant=cfg.variant, encoder=lite0_encoder(), point_widths=(64, 128, 256), decoder_widths=(256, 128)
        )
        pose = PoseConfig(encoder=lite0_encoder(), hidden=256, predict_shift=cfg.predict_shift)
    elif cfg.preset == "tiny":  # smoke tests only
        enc = EncoderConfig(width=0.125, input_size_px=64, global_dim=32, global_pool_px=2)
        sdf = SDFConfig(variant=cfg.variant, encoder=enc, point_widths=(16, 32), decoder_widths=(32, 16))
        pose = PoseConfig(encoder=enc, hidden=32, predict_shift=cfg.predict_shift)
    elif cfg.preset == "paper":
        sdf = SDFConfig(variant=cfg.variant)
        pose = PoseConfig(predict_shift=cfg.predict_shift)
    else:
        raise ValueError(f"unknown preset {cfg.preset!r}: {' | '.join(PRESETS)}")
    if cfg.input_px:
        sdf.encoder.input_size_px = pose.encoder.input_size_px = cfg.input_px
    if cfg.framing:
        # re-cropped views of data/v2 are seen from 0.76-1.36 x the unit distance (5-95 %), a
        # third of them nearer than the renders' nearest (0.6 x 1.75 = 1.05)
        pose.distance_ratio_range = (0.3, 1.0)
    return sdf, pose


def lr_factor(cfg: TrainConfig, step: int, world: int = 1) -> float:
    """The schedule's multiplier of --lr for the update after ``step`` completed steps."""
    if cfg.schedule == "step":
        return cfg.lr_decay ** (step * cfg.batch * world // cfg.lr_decay_every_samples)
    if cfg.schedule != "cosine":
        raise ValueError(f"unknown schedule {cfg.schedule!r}: cosine | step")
    total = (cfg.total_steps or cfg.steps) - cfg.cycle_start
    step = max(0, step - cfg.cycle_start)  # a warm restart counts from its first step
    warmup = min(cfg.warmup_steps, total // 10)  # at most a tenth of the schedule
    if step < warmup:
        return (step + 1) / warmup
    t = min(1.0, (step - warmup) / max(1, total - warmup))
    return cfg.lr_floor + (1.0 - cfg.lr_floor) * 0.5 * (1.0 + math.cos(math.pi * t))


def optimiser(net, cfg: TrainConfig) -> torch.optim.Adam:
    """Adam over two parameter groups, encoder and the rest; each group's ``lr_scale`` (x the
    schedule's lr) is --encoder-lr-scale for a pretrained encoder, else 1."""
    scale = cfg.encoder_lr_scale if net.config.encoder.pretrained else 1.0
    encoder = list(net.encoder.parameters())
    ids = {id(p) for p in encoder}
    rest = [p for p in net.parameters() if id(p) not in ids]
    groups = [{"params": encoder, "lr_scale": scale}, {"params": rest, "lr_scale": 1.0}]
    return torch.optim.Adam(groups, cfg.lr, betas=(cfg.beta1, 0.999))


def freeze_batch_norm(module: torch.nn.Module) -> None:
    """Put every BatchNorm of ``module`` in eval mode (running statistics used and kept)."""
    for m in module.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.eval()


def validation_indices(dataset: ShapeViews, items: int, views: int, seed: int) -> list[int]:
    """A fixed validation subset: shapes evenly spread over the split, and per shape all its views
    (``views`` 0) or ``views`` of them drawn uniformly without replacement (seeded), at most
    ``items`` in all.  Indices into ``dataset``."""
    by_shape: dict[str, list[int]] = {}
    for i, (sid, _) in enumerate(dataset.items):
        by_shape.setdefault(sid, []).append(i)
    shapes = list(by_shape)
    if not shapes or items <= 0:
        return []
    per_shape = views or max(len(v) for v in by_shape.values())
    n_shapes = min(len(shapes), max(1, items // per_shape))
    chosen = [shapes[int(k)] for k in np.unique(np.linspace(0, len(shapes) - 1, n_shapes).round().astype(int))]
    rng = np.random.default_rng([seed, 7])
    out = []
    for sid in chosen:
        pool = by_shape[sid]
        if views and views < len(pool):
            pool = sorted(rng.choice(pool, views, replace=False).tolist())
        out += pool
    return out[:items]


def validation_key(data: Path | str, split: str, items: list[tuple[str, int]]) -> str:
    """Names the validation items a best value was measured on: sha1 of the data folder's
    name, the split and the (shape id, view) items.  A resumed run whose key differs (the data
    set grew, another split or subset) does not compare its values with the stored best."""
    text = json.dumps([Path(data).name, split, [[sid, int(v)] for sid, v in items]])
    return hashlib.sha1(text.encode()).hexdigest()[:16]


class BatchPlan:
    """The batch sampler: lists of (epoch, item index, position after the batch) from (epoch,
    position) on, each epoch a seeded permutation (this rank's share under DDP)."""

    def __init__(self, n_items: int, batch: int, seed: int, epoch: int, position: int, rank: int = 0, world: int = 1):
        self.n, self.batch, self.seed, self.rank, self.world = n_items, batch, seed, rank, world
        self.epoch, self.position = epoch, position

    def permutation(self, epoch: int) -> np.ndarray:
        return np.random.default_rng([self.seed, epoch]).permutation(self.n)[self.rank :: self.world]

    def __iter__(self):
        epoch, position = self.epoch, self.position
        perm = self.permutation(epoch)
        if self.batch > len(perm):
            raise SystemExit(f"the training split has {len(perm)} items per process, fewer than --batch {self.batch}")
        while True:
            if position + self.batch > len(perm):
                epoch, position = epoch + 1, 0
                perm = self.permutation(epoch)
            idx = perm[position : position + self.batch]
            position += self.batch
            yield [(epoch, int(i), position) for i in idx]


class _EpochItems(torch.utils.data.Dataset):
    """ShapeViews addressed by (epoch, index, position): the item as drawn in that epoch."""

    def __init__(self, dataset: ShapeViews):
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, key):
        epoch, index, position = key
        return {**self.dataset.item(index, epoch), "epoch": epoch, "position": position}


def collate(items: list[dict]) -> dict:
    return {k: torch.stack([torch.as_tensor(it[k]) for it in items]) for k in items[0]}


def to_device(batch: dict, device: torch.device) -> dict:
    """A collated batch's tensors on ``device`` (unchanged on the CPU)."""
    if device.type == "cpu":
        return batch
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def on_cpu(value):
    """A state dict (nested dicts/lists of tensors) with every tensor on the CPU: checkpoints
    load anywhere with map_location-free readers and resume on another device."""
    if isinstance(value, torch.Tensor):
        return value.detach().cpu()
    if isinstance(value, dict):
        return {k: on_cpu(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(on_cpu(v) for v in value)
    return value


def training_device(name: str) -> torch.device:
    """--device as a torch.device; a clear error (SystemExit) when it names no usable device."""
    try:
        device = torch.device(name)
    except (RuntimeError, ValueError):
        raise SystemExit(f"--device {name}: not a device (cpu, cuda, cuda:N)") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise SystemExit(f"--device {name}: this torch build or machine has no CUDA device")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise SystemExit(f"--device {name}: only {torch.cuda.device_count()} CUDA device(s)")
        torch.backends.cuda.matmul.allow_tf32 = True  # Ampere and later: TF32 matmuls and convolutions
        torch.backends.cudnn.allow_tf32 = True
        torch.backends.cudnn.benchmark = True  # fixed input sizes
    elif device.type != "cpu":
        raise SystemExit(f"--device {name}: only cpu and cuda are supported")
    return device


def _worker_init(_):
    torch.set_num_threads(1)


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
            if f.type == "bool | None":
                parser.add_argument(
                    flag, action=argparse.BooleanOptionalAction, default=f.default, help=f.metadata.get("help")
                )
                continue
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


def save_checkpoint(state: dict, path: Path) -> None:
    """Write a checkpoint atomically (a temporary beside it, then a rename): never half a file."""
    tmp = path.with_suffix(".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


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
        if cfg.split_train in HELD_OUT_SPLITS:
            raise SystemExit(f"--split-train {cfg.split_train}: a held-out split is never trained on")
        if not 0.0 <= cfg.uniform_share <= 1.0:
            raise SystemExit(f"--uniform-share {cfg.uniform_share}: a share, between 0 and 1")
        if not 0.0 <= cfg.camera_jitter <= 1.0:
            raise SystemExit(f"--camera-jitter {cfg.camera_jitter}: a share, between 0 and 1")
        if cfg.camera_jitter and not cfg.framing:
            raise SystemExit("--camera-jitter needs --framing (the error is simulated on the crop's rigid camera)")
        if cfg.schedule == "cosine" and not 0 <= cfg.cycle_start < (cfg.total_steps or cfg.steps):
            raise SystemExit(f"--cycle-start {cfg.cycle_start}: a step in [0, --total-steps)")
        if min(cfg.jitter_turn_deg, cfg.jitter_log_distance, cfg.jitter_offset) < 0:
            raise SystemExit("--jitter-turn-deg, --jitter-log-distance, --jitter-offset: sigmas, >= 0")
        if cfg.threads:
            torch.set_num_threads(cfg.threads)
        self.device = training_device(cfg.device)
        if self.world > 1:
            if self.device.type == "cuda":  # one GPU a process (torchrun's LOCAL_RANK)
                self.device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
                torch.cuda.set_device(self.device)
            torch.distributed.init_process_group("nccl" if self.device.type == "cuda" else "gloo")
        self.out = Path(cfg.out)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(cfg.seed)
        sdf_cfg, pose_cfg = network_configs(cfg)
        self.sdf_cfg = sdf_cfg if cfg.train in ("sdf", "both") else None
        self.pose_cfg = pose_cfg if cfg.train in ("pose", "both") else None
        # on the device before the optimisers see their parameters
        self.sdf_net = SDFNet(self.sdf_cfg).to(self.device) if self.sdf_cfg else None
        self.pose_net = PoseNet(self.pose_cfg).to(self.device) if self.pose_cfg else None
        # the intrinsics the CLI reads the camera network's RT with (the export's K)
        self.pose_K = torch.tensor(cv.intrinsics(pose_cfg.image_size_px), dtype=torch.float32, device=self.device)
        self.opt_sdf = optimiser(self.sdf_net, cfg) if self.sdf_net else None
        self.opt_pose = optimiser(self.pose_net, cfg) if self.pose_net else None
        categories = [c for c in cfg.categories.split(",") if c] or None
        if categories is None and cfg.train == "pose":
            categories = list(OBJECT_CATEGORIES)
        data = {
            "max_views": cfg.max_views or None,
            "framing": cfg.framing,
            "foreground_ratio": cfg.foreground_ratio,
            "categories": categories,
        }
        self.train_set = ShapeViews(
            cfg.data,
            cfg.split_train,
            cfg.points,
            cfg.surface_points,
            cfg.seed,
            augment=cfg.augment,
            uniform_share=cfg.uniform_share or None,
            camera_jitter=self.jitter_config(),
            **data,
        )
        self.val_set = ShapeViews(cfg.data, cfg.split_val, cfg.points, cfg.surface_points, cfg.seed + 1, **data)
        if cfg.camera_symmetry and self.train_set.symmetries is None:
            raise SystemExit(
                f"--camera-symmetry: {cfg.data} has no symmetries.json; "
                f"write it with: python -m models.data index {cfg.data}"
            )
        self.val_indices = validation_indices(self.val_set, cfg.val_items, cfg.val_views, cfg.seed)
        self.val_key = validation_key(cfg.data, cfg.split_val, [self.val_set.items[i] for i in self.val_indices])
        self.step = 0
        self.epoch = 0
        self.position = 0  # index into this epoch's permutation
        self.seconds = 0.0
        self.best: dict | None = None  # {"metric", "value", "step"} of best.pt
        self.ckpt_path = self.out / "checkpoint.pt"
        self.best_path = self.out / "best.pt"
        if self.ckpt_path.exists():
            self._resume(load_checkpoint(self.ckpt_path))
        else:
            for net in (self.sdf_net, self.pose_net):
                if net is not None and net.config.encoder.pretrained:
                    load_imagenet_weights(net.encoder.backbone)
        for net in (self.sdf_net, self.pose_net):
            if net is not None and net.config.encoder.arch == "lite0":
                # depthwise convolutions on the CPU (batch 16, 137 px, 2 cores, bench/bench_train.py
                # --sdf-channels-last): a lite0 camera step 0.13 s channels-last against 0.21 s
                # contiguous, an SDF step (1024 points) 0.45-0.48 s against 0.55-0.58 s
                net.to(memory_format=torch.channels_last)
        self.ddp_sdf = self._wrap(self.sdf_net)
        self.ddp_pose = self._wrap(self.pose_net)
        self.stop_requested = False
        self._batches = None

    def jitter_config(self) -> CameraJitter | None:
        cfg = self.cfg
        if not cfg.camera_jitter or cfg.train == "pose":
            return None
        return CameraJitter(cfg.camera_jitter, cfg.jitter_turn_deg, cfg.jitter_log_distance, cfg.jitter_offset)

    def sdf_camera(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """(K (B, 3, 3), RT (B, 3, 4)) the SDF network reads a batch's points with: the exact camera,
        or for the items the data set jittered, the crop's rigid camera under the model
        intrinsics (what the CLI reads an estimated camera with) moved by the drawn error."""
        K, RT = batch["K"], batch["RT"]
        if "jittered" not in batch:
            return K, RT
        rigid = reframed_camera(RT, self.pose_K, K)
        moved = perturbed_camera(rigid, batch["jitter_turn"], batch["jitter_distance"], batch["jitter_offset"])
        on = batch["jittered"].bool()[:, None, None]
        return torch.where(on, self.pose_K.expand_as(K), K), torch.where(on, moved, RT)

    def frozen_bn(self, net) -> bool:
        return net.config.encoder.pretrained if self.cfg.frozen_bn is None else self.cfg.frozen_bn

    def _wrap(self, net):
        if net is None or self.world == 1:
            return net
        if self.device.type == "cuda":
            return torch.nn.parallel.DistributedDataParallel(net, device_ids=[self.device.index])
        return torch.nn.parallel.DistributedDataParallel(net)

    def _resume(self, state: dict) -> None:
        if state["train_config"]["preset"] != self.cfg.preset or state["train_config"]["variant"] != self.cfg.variant:
            raise SystemExit(f"{self.ckpt_path}: was trained with another preset/variant; use another --out")
        for name, net in (("sdf", self.sdf_net), ("pose", self.pose_net)):
            if net is not None and state.get(f"{name}_config") is not None:
                stored = state[f"{name}_config"]["encoder"]
                if stored.get("input_size_px") != net.config.encoder.input_size_px:
                    raise SystemExit(
                        f"{self.ckpt_path}: its {name} encoder takes {stored.get('input_size_px')} px "
                        f"(--input-px); use another --out"
                    )
        # a weights-only checkpoint (the committed one) continues with fresh optimiser moments
        if self.sdf_net is not None:
            self.sdf_net.load_state_dict(state["sdf_state"])
            if state.get("opt_sdf"):
                self._load_optimiser(self.opt_sdf, state["opt_sdf"])
        if self.pose_net is not None:
            self.pose_net.load_state_dict(state["pose_state"])
            if state.get("opt_pose"):
                self._load_optimiser(self.opt_pose, state["opt_pose"])
        self.step, self.epoch, self.position = state["step"], state["epoch"], state["position"]
        self.seconds = state.get("seconds", 0.0)
        self.best = state.get("best")
        torch.set_rng_state(state["torch_rng"])
        if self.rank == 0:
            print(f"resumed {self.ckpt_path} at step {self.step}", flush=True)
        if self.best is not None and self.best.get("val_key") != self.val_key:
            # a value measured on other items (a grown data set, another split or subset) is no
            # bar for this run's: selection restarts at the next validation
            if self.rank == 0:
                where = "on other validation items" if "val_key" in self.best else "on unrecorded validation items"
                print(
                    f"best.pt's {self.best['metric']} {self.best['value']:.4g} (step {self.best['step']}) was measured "
                    f"{where}; selection restarts",
                    flush=True,
                )
            self.best = None

    @staticmethod
    def _load_optimiser(opt, saved: dict) -> None:
        """Adam moments of a checkpoint; one from before the encoder/rest parameter groups (a
        single group) is regrouped by parameter order."""
        if len(saved["param_groups"]) != len(opt.param_groups):
            order = [i for g in saved["param_groups"] for i in g["params"]]
            by_param = dict(zip(order, [saved["state"].get(i) for i in order]))
            groups, state, k = [], {}, 0
            for g in opt.param_groups:
                ids = list(range(k, k + len(g["params"])))
                groups.append({**{key: v for key, v in g.items() if key != "params"}, "params": ids})
                for i in ids:
                    if by_param.get(order[i]) is not None:
                        state[i] = by_param[order[i]]
                k += len(g["params"])
            saved = {"state": state, "param_groups": groups}
        opt.load_state_dict(saved)

    def state(self, with_optimisers: bool = True) -> dict:
        return {
            "train_config": dataclasses.asdict(self.cfg),
            "sdf_config": dataclasses.asdict(self.sdf_cfg) if self.sdf_cfg else None,
            "pose_config": dataclasses.asdict(self.pose_cfg) if self.pose_cfg else None,
            "sdf_state": on_cpu(self.sdf_net.state_dict()) if self.sdf_net else None,
            "pose_state": on_cpu(self.pose_net.state_dict()) if self.pose_net else None,
            "opt_sdf": on_cpu(self.opt_sdf.state_dict()) if self.opt_sdf and with_optimisers else None,
            "opt_pose": on_cpu(self.opt_pose.state_dict()) if self.opt_pose and with_optimisers else None,
            "schedule": {
                "name": self.cfg.schedule,
                "lr": self.cfg.lr,
                "factor": lr_factor(self.cfg, self.step, self.world),
                "step": self.step,
            },
            "step": self.step,
            "epoch": self.epoch,
            "position": self.position,
            "seconds": self.seconds,
            "best": self.best,
            "torch_rng": torch.get_rng_state(),
            "categories": self.train_set.categories,
        }

    def _save(self, state: dict, path: Path) -> None:
        save_checkpoint(state, path)

    def checkpoint(self) -> None:
        if self.rank == 0:
            self._save(self.state(), self.ckpt_path)

    def permutation(self) -> np.ndarray:
        return BatchPlan(len(self.train_set), self.cfg.batch, self.cfg.seed, 0, 0, self.rank, self.world).permutation(
            self.epoch
        )

    def batches(self):
        """The training batches from the current (epoch, position) on, loaded by --workers
        processes (each with one torch thread) ahead of the step."""
        plan = BatchPlan(
            len(self.train_set), self.cfg.batch, self.cfg.seed, self.epoch, self.position, self.rank, self.world
        )
        loader = torch.utils.data.DataLoader(
            _EpochItems(self.train_set),
            batch_sampler=plan,
            num_workers=self.cfg.workers,
            collate_fn=collate,
            worker_init_fn=_worker_init if self.cfg.workers else None,
            prefetch_factor=2 if self.cfg.workers else None,
            persistent_workers=False,
            pin_memory=self.device.type == "cuda",
        )
        return iter(loader)

    def next_batch(self) -> dict:
        if self._batches is None:
            self._batches = self.batches()
        batch = next(self._batches)
        self.epoch = int(batch.pop("epoch")[0])
        self.position = int(batch.pop("position")[0])
        self.train_set.epoch = self.epoch
        return to_device(batch, self.device)

    def lr_now(self) -> float:
        return self.cfg.lr * lr_factor(self.cfg, self.step, self.world)

    def _update(self, net, opt, loss) -> float:
        """One optimiser step at this step's lr; returns the gradient norm before clipping."""
        lr = self.lr_now()
        for g in opt.param_groups:
            g["lr"] = lr * g.get("lr_scale", 1.0)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        params = [p for p in net.parameters() if p.grad is not None]
        norm = torch.nn.utils.clip_grad_norm_(params, self.cfg.clip_grad if self.cfg.clip_grad > 0 else float("inf"))
        opt.step()
        return float(norm)

    @staticmethod
    def encoder_input(net, images: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) images in ``net``'s memory layout (channels-last for a lite0 encoder)."""
        if net.config.encoder.arch == "lite0":
            return images.contiguous(memory_format=torch.channels_last)
        return images

    def has_frame(self, category: torch.Tensor) -> torch.Tensor:
        """(B,) bool of a batch's category indices: False for category-free shapes, whose
        arbitrary frame gives the camera network nothing to learn or be scored on (--train both)."""
        free = [i for i, c in enumerate(self.train_set.categories) if c in CATEGORY_FREE]
        return ~torch.isin(category, torch.tensor(free, dtype=category.dtype, device=category.device))

    def train_step(self, batch: dict) -> dict:
        losses = {}
        if self.sdf_net is not None:
            self.sdf_net.train()
            if self.frozen_bn(self.sdf_net):
                freeze_batch_norm(self.sdf_net.encoder)
            K, RT = self.sdf_camera(batch)
            image = self.encoder_input(self.sdf_net, batch["image"])
            pred = self.ddp_sdf(image, K, RT, batch["points"], fast=self.cfg.fast)
            loss = sdf_loss(pred, batch["sdf"], self.sdf_cfg.variant)
            losses["sdf_grad_norm"] = self._update(self.sdf_net, self.opt_sdf, loss)
            losses["sdf_loss"] = loss.item()
        if self.pose_net is not None:
            self.pose_net.train()
            if self.frozen_bn(self.pose_net):
                freeze_batch_norm(self.pose_net.encoder)
            keep = self.has_frame(batch["category"])
            if keep.any():
                b = {k: batch[k][keep] for k in ("image", "K", "RT", "surface_points", "symmetry")}
                out = self.ddp_pose(self.encoder_input(self.pose_net, b["image"]))
                symmetry = b["symmetry"] if self.cfg.camera_symmetry else None
                if self.cfg.framing:
                    loss = camera_loss_reframed(out["RT"], self.pose_K, b["RT"], b["K"], b["surface_points"], symmetry)
                else:
                    loss = camera_loss(out["RT"], b["RT"], b["surface_points"], symmetry)
                losses["cam_grad_norm"] = self._update(self.pose_net, self.opt_pose, loss)
                losses["cam_loss"] = loss.item()
        return losses

    @torch.no_grad()
    def validate(self) -> dict:
        """Metrics on the fixed validation subset (:func:`validation_indices`)."""
        metrics = {}
        idx = self.val_indices
        if not idx:
            return metrics
        l1, sign, d2, d3, weights, l1_jittered, d2_sym = [], [], [], [], [], [], []
        jitter = self.jitter_config()
        if jitter is not None:
            jitter = dataclasses.replace(jitter, share=1.0)
        if self.sdf_cfg is not None and self.sdf_cfg.variant == "binary":
            jitter = None
        for start in range(0, len(idx), 16):
            items = [self.val_set.item(int(i), 0) for i in idx[start : start + 16]]
            b = to_device(collate(items), self.device)
            image = b["image"] if self.sdf_net is None else self.encoder_input(self.sdf_net, b["image"])
            weights.append(len(items))
            if self.sdf_net is not None:
                self.sdf_net.eval()
                out = self.sdf_net(image, b["K"], b["RT"], b["points"], fast=True)
                field_pred = SDFNet.to_sdf(out, self.sdf_cfg.variant)
                if self.sdf_cfg.variant != "binary":
                    l1.append((field_pred - b["sdf"]).abs().mean().item())
                sign.append(((field_pred < 0) == (b["sdf"] < 0)).float().mean().item())
                if jitter is not None:  # every item through a drawn camera error, the same draws each time
                    rngs = [np.random.default_rng([self.cfg.seed + 1, 0, int(i), 2]) for i in idx[start : start + 16]]
                    draws = [jitter.draw(r) for r in rngs]
                    K, RT = self.sdf_camera({**b, **to_device(collate(draws), self.device)})
                    moved = SDFNet.to_sdf(self.sdf_net(image, K, RT, b["points"], fast=True), self.sdf_cfg.variant)
                    l1_jittered.append((moved - b["sdf"]).abs().mean().item())
            if self.pose_net is not None:
                self.pose_net.eval()
                RT = self.pose_net(self.encoder_input(self.pose_net, b["image"]))["RT"]
                K_pred = self.pose_K if self.cfg.framing else None  # framing: d_2D in the crop's pixels
                e2 = camera_errors(RT, b["RT"], b["K"], b["surface_points"], K_pred=K_pred)[1]
                # d_3D (it uses no K) against the crop's rigid camera when framed
                RT_true = reframed_camera(b["RT"], self.pose_K, b["K"]) if self.cfg.framing else b["RT"]
                e3 = camera_errors(RT, RT_true, b["K"], b["surface_points"])[0]
                framed = self.has_frame(b["category"])
                d3 += e3[framed].tolist()
                d2 += e2[framed].tolist()
                if self.val_set.symmetries is not None:
                    sym = camera_errors(RT, b["RT"], b["K"], b["surface_points"], K_pred=K_pred, symmetry=b["symmetry"])
                    d2_sym += sym[1][framed].tolist()
        if l1:
            metrics["val_sdf_l1"] = float(np.average(l1, weights=weights))
        if l1_jittered:
            metrics["val_sdf_l1_jittered"] = float(np.average(l1_jittered, weights=weights))
        if sign:
            metrics["val_sign_acc"] = float(np.average(sign, weights=weights))
        if d2:
            metrics["val_d2d_px"] = float(np.mean(d2))
            metrics["val_d3d"] = float(np.mean(d3))
        if d2_sym:
            metrics["val_d2d_sym_px"] = float(np.mean(d2_sym))
        return metrics

    def selection(self, metrics: dict) -> tuple[str, float] | None:
        """(metric, value to minimise) that selects best.pt: the SDF L1 (binary: 1 - sign
        accuracy) when an SDF network trains, else the camera's d_2D."""
        if self.sdf_net is not None:
            if "val_sdf_l1" in metrics:
                return "val_sdf_l1", metrics["val_sdf_l1"]
            if "val_sign_acc" in metrics:
                return "val_sign_error", 1.0 - metrics["val_sign_acc"]
            return None
        if self.cfg.camera_symmetry and "val_d2d_sym_px" in metrics:
            return "val_d2d_sym_px", metrics["val_d2d_sym_px"]
        if "val_d2d_px" in metrics:
            return "val_d2d_px", metrics["val_d2d_px"]
        return None

    def keep_best(self, metrics: dict) -> bool:
        chosen = self.selection(metrics)
        if chosen is None or not math.isfinite(chosen[1]):
            return False
        if self.best is not None and self.best["metric"] == chosen[0] and chosen[1] >= self.best["value"]:
            return False
        self.best = {"metric": chosen[0], "value": chosen[1], "step": self.step, "val_key": self.val_key, **metrics}
        if self.rank == 0:
            self._save(self.state(with_optimisers=False), self.best_path)
        return True

    LOG_FIELDS = (
        "step",
        "epoch",
        "seconds",
        "lr",
        "sdf_loss",
        "cam_loss",
        "val_sdf_l1",
        "val_sdf_l1_jittered",
        "val_sign_acc",
        "val_d2d_px",
        "val_d2d_sym_px",
        "val_d3d",
        "sdf_grad_norm",
        "cam_grad_norm",
        "step_s",
        "data_s",
        "best",
    )

    def log(self, row: dict) -> None:
        if self.rank != 0:
            return
        path = self.out / "log.csv"
        new = not path.exists()
        fields = list(self.LOG_FIELDS)
        if not new:  # a log begun by an older version keeps its columns
            with open(path, newline="") as f:
                fields = next(csv.reader(f), fields)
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
                f"train items {len(self.train_set)}, val items {len(self.val_indices)} of {len(self.val_set)}, "
                f"from step {self.step}",
                flush=True,
            )
        try:
            while self.step < cfg.steps:
                t0 = time.perf_counter()
                batch = self.next_batch()
                t1 = time.perf_counter()
                losses = self.train_step(batch)
                self.step += 1
                t2 = time.perf_counter()
                self.seconds = start_seconds + t2 - start
                losses["step_s"], losses["data_s"] = t2 - t0, t1 - t0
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
                        metrics = self.validate()
                        row.update(metrics)
                        row["best"] = int(self.keep_best(metrics))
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
                    flag = torch.tensor([float(stop)], device=self.device)
                    torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
                    stop = bool(flag.item())
                if stop:
                    break
        except KeyboardInterrupt:
            pass
        self._batches = None  # stops the loader's workers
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
        k
        for k in ("sdf_loss", "cam_loss", "val_sdf_l1", "val_sign_acc", "val_d2d_px", "val_d2d_sym_px")
        if any(r.get(k) for r in rows)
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
    if cfg.validate_only:
        if not (Path(cfg.out) / "checkpoint.pt").exists():
            raise SystemExit(f"--validate-only: no {Path(cfg.out) / 'checkpoint.pt'}")
        with contextlib.redirect_stdout(sys.stderr):  # stdout holds the JSON alone
            trainer = Trainer(cfg)
        print(json.dumps({"step": trainer.step, "val_items": len(trainer.val_indices), **trainer.validate()}))
        return 0
    Trainer(cfg).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
