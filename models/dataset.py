"""torch Dataset over the on-disk layout of :mod:`models.data`.

One item is one (shape, view) pair:
    image           (3, H, W) float32 in [0, 1], the RGBA view composited on BACKGROUND_RGB
    K               (3, 3) float32, RT (3, 4) float32: the view's camera for object-frame points
    points          (P, 3) float32 object frame, sdf (P,) float32 metric SDF (negative inside)
    surface_points  (S, 3) float32 object frame, for the camera loss and d_2D / d_3D
    category        int index into the data set's category list
    symmetry        (T,) bool over models.symmetry's candidate turns: the shape's turn symmetries
                    (the data set's symmetries.json; the identity alone where it has none)
Random draws (which points, the augmentation) depend only on (seed, epoch, index), so a run is
deterministic, whatever the number of DataLoader workers, and a resumed run draws what the
uninterrupted one would have.

``augment=True`` randomises the appearance (:func:`augment_appearance`): background (white, grey,
another solid colour, or a smooth noise texture) composited under the RGBA view, colour jitter of
the object, Gaussian blur, JPEG re-encoding, pixel noise.  ``framing=True`` re-crops every view
as the CLI frames its input (:func:`disn_cli.image.prepare_model_input`: the object's bounding box
centred, its longer side ``foreground_ratio`` of the image) and transforms K to match, so the
SDF network's projections stay exact; RT is unchanged, so the camera network's target would not
match the re-cropped image (models.train allows it for the SDF network only).

``camera_jitter`` (a :class:`CameraJitter`) adds to every item the draw of an error of the kind a
camera network makes (``jitter_turn`` (3, 3), ``jitter_distance`` (), ``jitter_offset`` (2,),
``jittered`` () bool): models.train feeds the SDF network the crop's rigid camera moved by it
(:func:`models.networks.perturbed_camera`) instead of the exact one, so that the network learns
to read features from where an estimated camera projects a point.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from PIL import Image, ImageFilter
from torch.utils.data import Dataset

from disn_cli import conventions as cv
from disn_cli.image import LoadedImage, prepare_model_input
from models.sdf import band_count
from models.symmetry import SYMMETRIES_FILE, symmetry_mask


def load_rgba(path: Path) -> np.ndarray:
    """RGBA view file -> (H, W, 4) float32 in [0, 1] (straight alpha)."""
    return np.asarray(Image.open(path).convert("RGBA"), dtype=np.float32) / 255.0


def composite(rgba: np.ndarray, background) -> np.ndarray:
    """(H, W, 4) straight-alpha view over a background ((3,) colour or (H, W, 3)) -> (H, W, 3)."""
    alpha = rgba[..., 3:4]
    return rgba[..., :3] * alpha + np.asarray(background, np.float32) * (1.0 - alpha)


def load_view_image(path: Path) -> np.ndarray:
    """RGBA view file -> (H, W, 3) float32 composited on the training background."""
    return composite(load_rgba(path), cv.BACKGROUND_RGB)


def reframe(rgba: np.ndarray, K: np.ndarray, foreground_ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Re-crop a view as the CLI frames its input -> (rgba (S, S, 4), K (3, 3) of the new image).

    The CLI's own :func:`disn_cli.image.prepare_model_input` does the crop (its framing is a
    scale and an offset: original_uv = model_uv * scale + offset), so K' = A K with
    A = [[1/scale, 0, -offset_u/scale], [0, 1/scale, -offset_v/scale], [0, 0, 1]]."""
    size = rgba.shape[0]
    alpha = rgba[..., 3]
    if not (alpha > 0.5).any():
        return rgba, K
    image = LoadedImage(name="view", rgb=np.ascontiguousarray(rgba[..., :3]), alpha=np.ascontiguousarray(alpha))
    rgb, mask, framing = prepare_model_input(image, alpha, foreground_ratio, size)
    bg = np.asarray(cv.BACKGROUND_RGB, np.float32)
    premultiplied = rgb - bg * (1.0 - mask[..., None])
    colour = np.where(mask[..., None] > 1e-3, premultiplied / np.maximum(mask[..., None], 1e-3), 0.0)
    a = np.array(
        [
            [1.0 / framing.scale, 0.0, -framing.offset_px[0] / framing.scale],
            [0.0, 1.0 / framing.scale, -framing.offset_px[1] / framing.scale],
            [0.0, 0.0, 1.0],
        ]
    )
    out = np.concatenate([np.clip(colour, 0.0, 1.0), mask[..., None]], -1).astype(np.float32)
    return out, (a @ np.asarray(K, np.float64)).astype(np.float32)


def random_background(rng: np.random.Generator, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) float32: white (35 %), grey (25 %), another solid colour (25 %) or a smooth
    colour-noise texture (15 %)."""
    h, w = size
    r = rng.random()
    if r < 0.35:
        colour = np.ones(3)
    elif r < 0.6:
        colour = np.full(3, rng.uniform(0.3, 0.95))
    elif r < 0.85:
        colour = rng.uniform(0.05, 1.0, 3)
    else:
        cells = int(rng.integers(2, 17))
        low = (rng.uniform(0.0, 1.0, (cells, cells, 3)) * 255).astype(np.uint8)
        texture = np.asarray(Image.fromarray(low).resize((w, h), Image.BICUBIC), np.float32) / 255.0
        base = rng.uniform(0.2, 1.0, 3)
        return np.clip(base + (texture - 0.5) * rng.uniform(0.2, 1.0), 0.0, 1.0).astype(np.float32)
    return np.broadcast_to(colour.astype(np.float32), (h, w, 3)).copy()


def augment_appearance(rgba: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(H, W, 4) straight-alpha view -> (H, W, 3) float32 in [0, 1] with a random appearance:
    colour jitter of the object (brightness, contrast, saturation; 80 %), composited over
    :func:`random_background`, Gaussian blur (radius 0.3-1.0 px, 25 %), JPEG re-encoding
    (quality 30-95, 30 %), Gaussian pixel noise (sigma 0.005-0.03, 30 %)."""
    colour = rgba[..., :3]
    alpha = rgba[..., 3:4]
    if rng.random() < 0.8:
        weight = np.maximum(alpha, 1e-6)
        mean = (colour * weight).sum((0, 1)) / weight.sum((0, 1))
        colour = colour * rng.uniform(0.75, 1.25)  # brightness
        colour = mean + (colour - mean) * rng.uniform(0.75, 1.25)  # contrast
        grey = colour.mean(-1, keepdims=True)
        colour = grey + (colour - grey) * rng.uniform(0.7, 1.3)  # saturation
        colour = np.clip(colour, 0.0, 1.0)
    image = colour * alpha + random_background(rng, rgba.shape[:2]) * (1.0 - alpha)
    blur, jpeg = rng.random() < 0.25, rng.random() < 0.3
    if blur or jpeg:
        picture = Image.fromarray((np.clip(image, 0.0, 1.0) * 255 + 0.5).astype(np.uint8))
        if blur:
            picture = picture.filter(ImageFilter.GaussianBlur(rng.uniform(0.3, 1.0)))
        if jpeg:
            buffer = io.BytesIO()
            picture.save(buffer, format="JPEG", quality=int(rng.integers(30, 96)))
            picture = Image.open(io.BytesIO(buffer.getvalue())).convert("RGB")
        image = np.asarray(picture, np.float32) / 255.0
    if rng.random() < 0.3:
        image = image + rng.normal(0.0, rng.uniform(0.005, 0.03), image.shape)
    return np.clip(image, 0.0, 1.0).astype(np.float32)


@dataclass(frozen=True)
class CameraJitter:
    """The distribution of a simulated camera error: a ``share`` of items get a turn of the
    object about its origin (uniform axis, angle |N(0, turn_deg)| degrees), a distance factor
    exp(N(0, log_distance)) and an image offset of the object's centre N(0, offset) per axis
    (focal lengths); the others keep the exact camera (identity turn, factor 1, no offset)."""

    share: float
    turn_deg: float
    log_distance: float
    offset: float

    def __post_init__(self):
        if not 0.0 <= self.share <= 1.0:
            raise ValueError(f"camera jitter share must be in [0, 1], got {self.share}")
        if min(self.turn_deg, self.log_distance, self.offset) < 0.0:
            raise ValueError("camera jitter scales must be >= 0")

    def draw(self, rng: np.random.Generator) -> dict:
        """One item's draw: jitter_turn (3, 3) float32 rotation, jitter_distance () and
        jitter_offset (2,) float32, jittered () bool."""
        on = bool(rng.random() < self.share)
        axis = rng.normal(size=3)
        axis /= max(np.linalg.norm(axis), 1e-12)
        angle = np.deg2rad(abs(rng.normal(0.0, self.turn_deg))) if on else 0.0
        cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        turn = np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross  # Rodrigues
        distance = float(np.exp(rng.normal(0.0, self.log_distance))) if on else 1.0
        offset = rng.normal(0.0, self.offset, 2) if on else np.zeros(2)
        return {
            "jitter_turn": torch.from_numpy(turn.astype(np.float32)),
            "jitter_distance": torch.tensor(distance, dtype=torch.float32),
            "jitter_offset": torch.from_numpy(offset.astype(np.float32)),
            "jittered": torch.tensor(on),
        }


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
        augment: bool = False,
        framing: bool = False,
        foreground_ratio: float = 0.8,
        uniform_share: float | None = None,
        camera_jitter: CameraJitter | None = None,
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
        self.augment = augment
        self.framing = framing
        self.foreground_ratio = foreground_ratio
        if uniform_share is not None and not 0.0 <= uniform_share <= 1.0:
            raise ValueError(f"uniform_share must be in [0, 1], got {uniform_share}")
        self.uniform_share = uniform_share
        self.camera_jitter = camera_jitter
        # the shapes' turn symmetries (models.symmetry), None for a data set indexed before they were
        symmetries_path = self.root / SYMMETRIES_FILE
        self.symmetries = json.loads(symmetries_path.read_text()) if symmetries_path.exists() else None
        self._samples: dict[str, tuple] = {}

    def __len__(self) -> int:
        return len(self.items)

    def shape_samples(self, sid: str):
        """(points (N,3), sdf (N,), surface (S,3), band points B) of a shape, cached in memory.

        A 'bands' file holds its B band points first and its uniform cube points after them;
        B is None for other schemes."""
        cached = self._samples.get(sid)
        if cached is None:
            s = np.load(self.root / sid / "samples.npz")
            e = np.load(self.root / sid / "eval.npz")
            cached = (s["points"], s["sdf"], e["surface_points"], band_count(s))
            self._samples[sid] = cached
        return cached

    def _draw_points(self, rng: np.random.Generator, total: int, bands: int | None) -> np.ndarray:
        """(points_per_item,) indices into a shape's samples: alike from all of them, or with
        ``uniform_share`` of them from the uniform block of a 'bands' file."""
        if self.uniform_share is None or bands is None or bands >= total:
            return rng.integers(0, total, self.points_per_item)
        far = int(round(self.uniform_share * self.points_per_item))
        return np.concatenate([rng.integers(0, bands, self.points_per_item - far), rng.integers(bands, total, far)])

    def __getitem__(self, index: int) -> dict:
        return self.item(index, self.epoch)

    def item(self, index: int, epoch: int) -> dict:
        """Item ``index`` as drawn in ``epoch`` (what ``self[index]`` gives at self.epoch = epoch)."""
        sid, v = self.items[index]
        rng = np.random.default_rng([self.seed, epoch, index])
        record = self.views[sid][v]
        points, sdf, surface, bands = self.shape_samples(sid)
        pick = self._draw_points(rng, len(points), bands)
        spick = rng.integers(0, len(surface), self.surface_points)
        rgba = load_rgba(self.root / sid / record["files"]["rgba"])
        K = np.asarray(record["K"], np.float32)
        if self.framing:
            rgba, K = reframe(rgba, K, self.foreground_ratio)
        if self.augment:  # its own stream: the point draws stay those of the plain data set
            image = augment_appearance(rgba, np.random.default_rng([self.seed, epoch, index, 1]))
        else:
            image = composite(rgba, cv.BACKGROUND_RGB)
        jitter = {}
        if self.camera_jitter is not None:  # its own stream, as the augmentation's
            jitter = self.camera_jitter.draw(np.random.default_rng([self.seed, epoch, index, 2]))
        return {
            **jitter,
            "image": torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))),
            "K": torch.from_numpy(np.ascontiguousarray(K, dtype=np.float32)),
            "RT": torch.tensor(record["RT"], dtype=torch.float32),
            "points": torch.from_numpy(points[pick]),
            "sdf": torch.from_numpy(sdf[pick]),
            "surface_points": torch.from_numpy(surface[spick]),
            "category": self.categories.index(sid.split("/")[0]),
            "symmetry": torch.from_numpy(symmetry_mask((self.symmetries or {}).get(sid, [0]))),
        }
