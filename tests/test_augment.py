"""Training-data appearance augmentation and the CLI's re-crop framing (models/dataset.py)."""

import numpy as np
import torch
from scipy.ndimage import binary_dilation

from disn_cli import camera
from models.dataset import ShapeViews, augment_appearance, load_rgba, reframe
from tests.fixtures_data import tiny_dataset  # noqa: F401


def test_augmentation_is_seeded_and_keeps_points_and_camera(tiny_dataset):  # noqa: F811
    plain = ShapeViews(tiny_dataset, "train")
    aug = ShapeViews(tiny_dataset, "train", augment=True)
    a, b, c = plain.item(3, 0), aug.item(3, 0), aug.item(3, 0)
    assert torch.equal(b["image"], c["image"])  # deterministic per (seed, epoch, index)
    assert not torch.equal(a["image"], b["image"])
    for key in ("points", "sdf", "K", "RT", "surface_points"):
        assert torch.equal(a[key], b[key]), key
    assert not torch.equal(aug.item(3, 1)["image"], b["image"])
    images = torch.stack([aug.item(i, 0)["image"] for i in range(len(aug))])
    assert images.min() >= 0 and images.max() <= 1 and images.dtype == torch.float32
    corners = images[:, :, 0, 0]
    assert (corners < 0.98).any(dim=1).float().mean() > 0.3  # many backgrounds are not white


def test_augment_appearance_leaves_the_object_silhouette():
    rng = np.random.default_rng(0)
    rgba = np.zeros((64, 64, 4), np.float32)
    rgba[16:48, 16:48] = (0.8, 0.2, 0.2, 1.0)
    for seed in range(20):
        out = augment_appearance(rgba, np.random.default_rng(seed))
        assert out.shape == (64, 64, 3)
        inside = out[24:40, 24:40].mean((0, 1))
        assert inside[0] > inside[1] + 0.2, seed  # still a red object
    assert rng is not None


def test_reframing_transforms_k_so_projections_stay_on_the_object(tiny_dataset):  # noqa: F811
    data = ShapeViews(tiny_dataset, "train")
    for index in (0, 5, 11):
        sid, v = data.items[index]
        record = data.views[sid][v]
        rgba = load_rgba(data.root / sid / record["files"]["rgba"])
        K = np.asarray(record["K"], np.float64)
        RT = np.asarray(record["RT"], np.float64)
        out, K2 = reframe(rgba, K, 0.8)
        mask = out[..., 3] > 0.5
        rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
        longer = max(rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1)
        assert abs(longer - 0.8 * 137) <= 2  # the CLI's framing
        _, _, surface, _ = data.shape_samples(sid)
        uv = camera.project(surface.astype(np.float64), K2, RT)
        px = np.clip(np.floor(uv).astype(int), 0, 136)
        uv0 = camera.project(surface.astype(np.float64), K, RT)
        near = binary_dilation(mask, iterations=1)  # points on the silhouette's rim
        assert near[px[:, 1], px[:, 0]].mean() > 0.995  # surface points land on the re-cropped object
        scale = K2[0, 0] / K[0, 0]
        assert np.allclose(uv - uv.mean(0), (uv0 - uv0.mean(0)) * scale, atol=1e-3)


def test_framing_dataset_items_carry_the_new_k(tiny_dataset):  # noqa: F811
    plain = ShapeViews(tiny_dataset, "train")
    framed = ShapeViews(tiny_dataset, "train", framing=True)
    a, b = plain.item(2, 0), framed.item(2, 0)
    assert (
        not torch.allclose(a["K"], b["K"]) and torch.equal(a["RT"], b["RT"]) and torch.equal(a["points"], b["points"])
    )
    assert b["K"][2].tolist() == [0.0, 0.0, 1.0] and b["K"][0, 0] == b["K"][1, 1]


def test_uniform_share_draws_that_share_from_the_far_field(tiny_dataset):  # noqa: F811
    plain = ShapeViews(tiny_dataset, "train", points_per_item=2000)
    far = ShapeViews(tiny_dataset, "train", points_per_item=2000, uniform_share=0.5)
    sid = plain.items[0][0]
    points, sdf, _, bands = plain.shape_samples(sid)
    assert bands is not None and 0 < bands < len(sdf)
    assert np.abs(sdf[:bands]).max() <= 0.1 + 1e-6  # the band block: near the surface only
    in_plain = plain.item(0, 0)["sdf"].numpy()
    in_far = far.item(0, 0)["sdf"].numpy()
    share_far = (np.abs(sdf[bands:]) > 0.1).mean()  # of the uniform block, the far points
    assert abs((np.abs(in_far) > 0.1).mean() - 0.5 * share_far) < 0.05
    assert (np.abs(in_plain) > 0.1).mean() < 0.2 * share_far + 0.05  # 1/9 of the draws
    for key in ("image", "K", "RT", "surface_points"):
        assert torch.equal(plain.item(0, 0)[key], far.item(0, 0)[key]), key
