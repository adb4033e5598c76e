"""The networks: the fast (split-weight, projected-map) form equals the plain form for every
variant; shapes; the 6D rotation; losses."""

import numpy as np
import pytest
import torch

from disn_cli import camera
from disn_cli import conventions as cv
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
    project_points,
    reframed_camera,
    rotation_from_6d,
    sdf_loss,
)

SMALL = EncoderConfig(width=0.125, input_size_px=137, global_dim=32, global_pool_px=2)


def _camera_batch(B):
    Ks, RTs = [], []
    for i in range(B):
        K, RT = camera.from_r2n2(40 * i, 25, 0, 0.8, object_scale=cv.VIEW_SCALE)
        Ks.append(K)
        RTs.append(RT)
    return torch.tensor(np.array(Ks), dtype=torch.float32), torch.tensor(np.array(RTs), dtype=torch.float32)


@pytest.mark.parametrize("variant", SDFConfig.VARIANTS)
def test_fast_form_equals_plain_form(variant):
    torch.manual_seed(0)
    net = SDFNet(SDFConfig(variant=variant, encoder=SMALL, point_widths=(16, 32), decoder_widths=(32, 16))).eval()
    K, RT = _camera_batch(3)
    images, points = torch.rand(3, 3, 137, 137), torch.rand(3, 300, 3) * 2 - 1
    with torch.no_grad():
        fast, plain = net(images, K, RT, points, fast=True), net(images, K, RT, points, fast=False)
    expected = (3, 300, 2) if variant == "binary" else (3, 300)
    assert fast.shape == plain.shape == expected
    assert torch.allclose(fast, plain, atol=1e-5), (fast - plain).abs().max()
    # the oracle is not trivially equal: perturbing the local weights changes the output
    if variant in ("two-stream", "one-stream"):
        with torch.no_grad():
            net.local_stream.first.weight[:, net.local_stream.point_dim :] += 0.5
            assert not torch.allclose(net(images, K, RT, points, fast=True), fast, atol=1e-5)


@pytest.mark.parametrize("variant", SDFConfig.VARIANTS)
def test_lite0_fast_form_equals_plain_form(variant):
    torch.manual_seed(0)
    enc = lite0_encoder(137, global_dim=32)
    net = SDFNet(SDFConfig(variant=variant, encoder=enc, point_widths=(16, 32), decoder_widths=(32, 16))).eval()
    K, RT = _camera_batch(2)
    images, points = torch.rand(2, 3, 137, 137), torch.rand(2, 200, 3) * 2 - 1
    with torch.no_grad():
        fast, plain = net(images, K, RT, points, fast=True), net(images, K, RT, points, fast=False)
    assert torch.allclose(fast, plain, atol=1e-5), (fast - plain).abs().max()
    if net.uses_local:
        assert net.local_stream.first.in_features == 32 + (32 if variant == "one-stream" else 0) + 512


def test_configs_of_old_checkpoints_load_as_vgg():
    stored = {"width": 0.25, "input_size_px": 137, "global_dim": 256, "global_pool_px": 4, "batch_norm": True}
    config = SDFConfig(encoder=stored)
    assert config.encoder.arch == "vgg16" and not config.encoder.pretrained
    assert config.encoder.map_sizes() == [137, 68, 34, 17, 8]
    with pytest.raises(ValueError, match="unknown encoder"):
        EncoderConfig(arch="resnet")


def test_paper_size_has_the_paper_feature_sizes():
    enc = EncoderConfig()
    assert enc.local_dim == 1472 and enc.global_dim == 1024
    net = SDFNet(SDFConfig())
    assert net.global_stream.first.in_features == 512 + 1024
    assert net.local_stream.first.in_features == 512 + 1472
    assert [m.out_features for m in net.global_stream.point_mlp if hasattr(m, "out_features")] == [64, 256, 512]
    convs = [m for m in net.encoder.modules() if isinstance(m, torch.nn.Conv2d)]
    assert len(convs) == 13


def test_multiview_with_one_view_equals_single_view():
    torch.manual_seed(1)
    net = SDFNet(SDFConfig(encoder=SMALL, point_widths=(16, 32), decoder_widths=(32, 16))).eval()
    K, RT = _camera_batch(2)
    images, points = torch.rand(2, 3, 137, 137), torch.rand(2, 100, 3) - 0.5
    with torch.no_grad():
        single = net(images, K, RT, points, fast=False)
        multi = net.forward_multiview(images[:, None], K[:, None], RT[:, None], points)
        assert torch.allclose(single, multi, atol=1e-6)
        two = net.forward_multiview(
            torch.stack([images, images.flip(-1)], 1), torch.stack([K, K], 1), torch.stack([RT, RT], 1), points
        )
        assert two.shape == single.shape


def test_rotation_from_6d_is_orthonormal_and_recovers_rotations():
    b = torch.randn(64, 6)
    R = rotation_from_6d(b)
    eye = torch.eye(3).expand(64, 3, 3)
    assert torch.allclose(R @ R.transpose(1, 2), eye, atol=1e-5)
    assert torch.allclose(torch.linalg.det(R), torch.ones(64), atol=1e-5)
    _, RT = camera.from_r2n2(70, 20, 0, 1.0)
    R0 = torch.tensor(RT[:, :3], dtype=torch.float32)[None]
    assert torch.allclose(rotation_from_6d(torch.cat([R0[:, 0], R0[:, 1]], 1)), R0, atol=1e-6)


def test_pose_net_outputs_a_valid_lookat_camera():
    net = PoseNet(PoseConfig(encoder=SMALL, hidden=16)).eval()
    out = net(torch.rand(2, 3, 137, 137))
    assert out["RT"].shape == (2, 3, 4)
    assert ((out["ratio"] >= 0.6) & (out["ratio"] <= 1.0)).all()
    R = out["RT"][:, :, :3] / cv.VIEW_SCALE
    assert torch.allclose(R @ R.transpose(1, 2), torch.eye(3).expand(2, 3, 3), atol=1e-5)
    near = PoseNet(PoseConfig(encoder=SMALL, hidden=16, distance_ratio_range=(0.3, 1.0))).eval()
    near.load_state_dict(net.state_dict())
    with torch.no_grad():
        near.head[-1].bias[6] = -20.0  # the sigmoid at its floor
    ratio = near(torch.rand(2, 3, 137, 137))["ratio"]
    assert torch.allclose(ratio, torch.full((2,), 0.3), atol=1e-4)


def test_projection_matches_numpy_camera():
    K, RT = _camera_batch(2)
    pts = torch.rand(2, 50, 3) - 0.5
    uv = project_points(pts, K, RT)
    ref = camera.project(pts[1].numpy().astype(np.float64), K[1].numpy(), RT[1].numpy())
    assert np.allclose(uv[1].numpy(), ref, atol=1e-3)


def test_losses():
    K, RT = _camera_batch(2)
    pts = torch.rand(2, 40, 3)
    assert camera_loss(RT, RT, pts).item() == 0
    d3, d2 = camera_errors(RT, RT, K, pts)
    assert d3.abs().max() == 0 and d2.abs().max() == 0
    moved = RT.clone()
    moved[:, 2, 3] += 0.1
    assert camera_loss(moved, RT, pts).item() == pytest.approx(0.01, rel=1e-5)
    # re-cropped views: zero only where the model K and the crop's K agree; a crop that doubles
    # the object's size is matched better by a closer camera than by the true one
    pts = torch.rand(2, 40, 3) - 0.5
    assert camera_loss_reframed(RT, K[0], RT, K, pts).item() < 1e-10
    crop = torch.tensor([[1.5, 0.0, -34.25], [0.0, 1.5, -34.25], [0.0, 0.0, 1.0]]) @ K  # centre kept
    closer = RT.clone()
    closer[:, :, 3] /= 1.5
    assert torch.allclose(reframed_camera(RT, K[0], crop), closer, atol=1e-5)
    assert camera_loss_reframed(closer, K[0], RT, crop, pts).item() < 1e-8
    # the equivalent camera reprojects the object's centre exactly and its points closely
    centre = torch.zeros(2, 1, 3)
    uv = project_points(centre, K, closer)
    assert torch.allclose(uv, project_points(centre, crop, RT), atol=1e-3)
    d2_closer = camera_errors(closer, RT, crop, pts, K_pred=K[0])[1]
    assert (d2_closer < 0.2 * camera_errors(RT, RT, crop, pts, K_pred=K[0])[1]).all()  # perspective residue
    shifted = torch.tensor([[1.0, 0.0, 10.0], [0.0, 1.0, -5.0], [0.0, 0.0, 1.0]]) @ K
    uv = project_points(centre, K, reframed_camera(RT, K[0], shifted))
    assert torch.allclose(uv, project_points(centre, shifted, RT), atol=1e-3)
    gt = torch.tensor([[0.005, 0.05]])
    pred = cv.SDF_SCALE * gt + torch.tensor([[0.1, 0.1]])
    # near sample weighted 4, far 1: mean(4 * 0.1, 1 * 0.1)
    assert sdf_loss(pred, gt, "two-stream").item() == pytest.approx(0.25, rel=1e-5)
    logits = torch.tensor([[[5.0, -5.0], [-5.0, 5.0]]])
    assert sdf_loss(logits, torch.tensor([[-0.1, 0.1]]), "binary").item() < 1e-3
    assert SDFNet.to_sdf(logits, "binary").tolist() == [[-10.0, 10.0]]
