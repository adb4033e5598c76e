"""torch Dataset over the on-disk layout of :mod:`models.data`.

One item is one (shape, view) pair:
    image           (3, H, W) float32 in [0, 1], the RGBA view composited on BACKGROUND_RGB
    K               (3, 3) float32, RT (3, 4) float32: the view's camera for object-frame points
    points          (P, 3) float32 object frame, sdf (P,) float32 metric SDF (negative inside)
    surface_points  (S, 3) float32 object frame, for the camera loss and d_2D / d_3D
    category        int index into the data set's category list
Random draws (which points) depend only on (seed, epoch, index), so a run is deterministic and
a resumed run draws what the uninterrupted one would have.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from PIL import Image
from torch.utils.data import Dataset

from disn_cli import conventions as cv


def load_view_image(path: Path) -> np.ndarray:
    """RGBA view file -> (H, W, 3) float32 composited on the training background."""
    rgba = np.asarray(Image.open(path).convert("RGBA"), dtype=np.float32) / 255.0
    alpha = rgba[..., 3:4]
    return rgba[..., :3] * alpha + np.asarray(cv.BACKGROUND_RGB, np.float32) * (1.0 - alpha)


class ShapeViews(Dataset):
    def __init__(
        self,
        root,
        split: str = "train",
        points_per_item: int = 1024,
        surface_points: int = 512,
        seed: int = 0,
        max_views: int | None = None,
        categories: list[str] | None = None,
    ):
        self.root = Path(root)
        splits = json.loads((self.root / "splits.json").read_text())
        shape_ids = splits[split]
        if categories:
            shape_ids = [s for s in shape_ids if s.split("/")[0] in categories]
        self.categories = sorted({s.split("/")[0] for s in splits["train"] + splits["val"] + splits["test"]})
        self.shape_ids = shape_ids
        self.items = []
        self.views = {}
        for sid in shape_ids:
            records = json.loads((self.root / sid / "views.json").read_text())["views"]
            self.views[sid] = records
            for v in range(len(records) if max_views is None else min(max_views, len(records))):
                self.items.append((sid, v))
        self.points_per_item = points_per_item
        self.surface_points = surface_points
        self.seed = seed
        self.epoch = 0
        self._samples: dict[str, tuple] = {}

    def __len__(self) -> int:
        return len(self.items)

    def shape_samples(self, sid: str):
        """(points (N,3), sdf (N,), surface (S,3)) of a shape, cached in memory."""
        cached = self._samples.get(sid)
        if cached is None:
            s = np.load(self.root / sid / "samples.npz")
            e = np.load(self.root / sid / "eval.npz")
            cached = (s["points"], s["sdf"], e["surface_points"])
            self._samples[sid] = cached
        return cached

    def __getitem__(self, index: int) -> dict:
        sid, v = self.items[index]
        rng = np.random.default_rng([self.seed, self.epoch, index])
        record = self.views[sid][v]
        image = load_view_image(self.root / sid / record["files"]["rgba"])
        points, sdf, surface = self.shape_samples(sid)
        pick = rng.integers(0, len(points), self.points_per_item)
        spick = rng.integers(0, len(surface), self.surface_points)
        return {
            "image": torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))),
            "K": torch.tensor(record["K"], dtype=torch.float32),
            "RT": torch.tensor(record["RT"], dtype=torch.float32),
            "points": torch.from_numpy(points[pick]),
            "sdf": torch.from_numpy(sdf[pick]),
            "surface_points": torch.from_numpy(surface[spick]),
            "category": self.categories.index(sid.split("/")[0]),
        }
