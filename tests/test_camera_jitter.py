"""Training the SDF network through simulated camera errors: the perturbation and its inverse,
the data set's seeded draws, the trainer's camera for the SDF network, validation under jitter."""

import csv
import math

import numpy as np
import pytest
import torch

from disn_cli import conventions as cv
from disn_cli.camera import look_at_rotation
from models.dataset import CameraJitter, ShapeViews
from models.networks import camera_error_parts, perturbed_camera, project_points, reframed_camera
from models.train import Trainer, collate, parse_args
from tests.fixtures_data import tiny_dataset  # noqa: F401


def _camera(azimuth_deg: float, elevation_deg: float, distance: float) -> torch.Tensor:
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    eye = distance * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
    R = np.asarray(look_at_rotation(eye), np.float64)
    t = -R @ eye
    return torch.tensor(np.concatenate([cv.VIEW_SCALE * R, t[:, None]], 1), dtype=torch.float32)[None]


def _rotation(axis, angle_deg: float) -> torch.Tensor:
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    c = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = np.deg2rad(angle_deg)
    return torch.tensor(np.eye(3) + np.sin(a) * c + (1 - np.cos(a)) * c @ c, dtype=torch.float32)[None]


def test_perturbed_camera_is_undone_by_camera_error_parts():
    RT = _camera(40.0, 25.0, 1.4)
    same = perturbed_camera(RT, torch.eye(3)[None], torch.ones(1), torch.zeros(1, 2))
    assert torch.allclose(same, RT)
    moved = perturbed_camera(RT, _rotation([0.3, 1.0, -0.2], 17.0), torch.tensor([1.12]), torch.tensor([[0.03, -0.04]]))
    parts = camera_error_parts(moved, RT)
    assert parts["turn_deg"].item() == pytest.approx(17.0, abs=0.05)
    assert parts["distance_factor"].item() == pytest.approx(1.12, rel=1e-4)
    assert parts["offset"].item() == pytest.approx(0.05, abs=1e-4)
    # the offset moves the object's centre by that many focal lengths in the image
    K = torch.tensor(cv.intrinsics(cv.IMAGE_SIZE_PX), dtype=torch.float32)[None]
    origin = torch.zeros(1, 1, 3)
    shifted = perturbed_camera(RT, torch.eye(3)[None], torch.ones(1), torch.tensor([[0.03, -0.04]]))
    delta = project_points(origin, K, shifted) - project_points(origin, K, RT)
    assert torch.allclose(delta[0, 0], torch.tensor([0.03, -0.04]) * K[0, 0, 0], atol=1e-3)


def test_jitter_draws_follow_their_distribution_and_share():
    off = CameraJitter(0.0, 12.0, 0.08, 0.02)
    draw = off.draw(np.random.default_rng(0))
    assert not draw["jittered"] and torch.allclose(draw["jitter_turn"], torch.eye(3))
    assert draw["jitter_distance"] == 1.0 and not draw["jitter_offset"].any()
    jitter = CameraJitter(0.5, 12.0, 0.08, 0.02)
    draws = [jitter.draw(np.random.default_rng(i)) for i in range(3000)]
    on = [d for d in draws if d["jittered"]]
    assert 0.45 < len(on) / len(draws) < 0.55
    turns = collate(on)["jitter_turn"]
    assert torch.allclose(turns @ turns.transpose(1, 2), torch.eye(3).expand_as(turns), atol=1e-5)
    angles = camera_error_parts(torch.cat([turns, torch.ones(len(on), 3, 1)], 2), torch.eye(3, 4).expand(len(on), 3, 4))
    assert angles["turn_deg"].mean().item() == pytest.approx(12.0 * math.sqrt(2 / math.pi), rel=0.08)
    log_distance = torch.log(collate(on)["jitter_distance"])
    assert log_distance.std().item() == pytest.approx(0.08, rel=0.08)
    assert collate(on)["jitter_offset"].std().item() == pytest.approx(0.02, rel=0.08)
    with pytest.raises(ValueError):
        CameraJitter(1.5, 12.0, 0.08, 0.02)


def test_jittered_items_are_seeded_and_leave_the_rest_of_the_item_alone(tiny_dataset):  # noqa: F811
    plain = ShapeViews(tiny_dataset, "train", framing=True, augment=True)
    jittered = ShapeViews(
        tiny_dataset, "train", framing=True, augment=True, camera_jitter=CameraJitter(1.0, 10, 0.1, 0.02)
    )
    a, b, again = plain.item(3, 1), jittered.item(3, 1), jittered.item(3, 1)
    for key in a:
        assert torch.equal(torch.as_tensor(a[key]), torch.as_tensor(b[key])), key
    for key in b:
        assert torch.equal(torch.as_tensor(b[key]), torch.as_tensor(again[key])), key
    assert b["jittered"] and not torch.allclose(b["jitter_turn"], torch.eye(3))
    assert not torch.equal(jittered.item(3, 2)["jitter_turn"], b["jitter_turn"])  # another epoch, another draw


def _args(data, out, *extra):
    common = ["--data", str(data), "--out", str(out), "--preset", "tiny", "--batch", "4", "--points", "128"]
    return parse_args([*common, "--surface-points", "64", "--val-every", "2", "--val-items", "4", *extra])


def test_the_sdf_network_reads_jittered_items_through_the_moved_rigid_camera(tiny_dataset, tmp_path):  # noqa: F811
    zero = ("--jitter-turn-deg", "0", "--jitter-log-distance", "0", "--jitter-offset", "0")
    trainer = Trainer(_args(tiny_dataset, tmp_path / "a", "--framing", "--camera-jitter", "1", *zero))
    batch = collate([trainer.train_set.item(i, 0) for i in range(4)])
    K, RT = trainer.sdf_camera(batch)
    assert torch.allclose(K, trainer.pose_K.expand_as(K))  # the intrinsics the CLI reads an estimated RT with
    assert torch.allclose(RT, reframed_camera(batch["RT"], trainer.pose_K, batch["K"]))
    origin = torch.zeros(4, 1, 3)  # the crop's rigid camera is exact for the object's centre
    assert torch.allclose(project_points(origin, K, RT), project_points(origin, batch["K"], batch["RT"]), atol=1e-3)

    half = Trainer(_args(tiny_dataset, tmp_path / "b", "--framing", "--camera-jitter", "0.5"))
    batch = collate([half.train_set.item(i, 0) for i in range(len(half.train_set))])
    K, RT = half.sdf_camera(batch)
    on = batch["jittered"]
    assert 0 < on.sum() < len(on)
    assert torch.equal(K[~on], batch["K"][~on]) and torch.equal(RT[~on], batch["RT"][~on])
    rigid = reframed_camera(batch["RT"][on], half.pose_K, batch["K"][on])
    parts = camera_error_parts(RT[on], rigid)
    drawn = camera_error_parts(
        torch.cat([batch["jitter_turn"][on], torch.ones(int(on.sum()), 3, 1)], 2),
        torch.eye(3, 4).expand(int(on.sum()), 3, 4),
    )
    assert torch.allclose(parts["turn_deg"], drawn["turn_deg"], atol=0.05)
    assert torch.allclose(parts["distance_factor"], batch["jitter_distance"][on], rtol=1e-4)


def test_training_with_jitter_logs_the_jittered_validation_error(tiny_dataset, tmp_path):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path, "--framing", "--camera-jitter", "0.5", "--steps", "2")).run()
    rows = list(csv.DictReader(open(tmp_path / "log.csv")))
    assert math.isfinite(float(rows[-1]["val_sdf_l1_jittered"])) and math.isfinite(float(rows[-1]["val_sdf_l1"]))


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--camera-jitter", "0.5"], "needs --framing"),
        (["--framing", "--camera-jitter", "1.5"], "a share"),
        (["--framing", "--camera-jitter", "0.5", "--jitter-offset", "-1"], "sigmas"),
    ],
)
def test_bad_jitter_options_are_refused(tiny_dataset, tmp_path, extra, message):  # noqa: F811
    with pytest.raises(SystemExit, match=message):
        Trainer(_args(tiny_dataset, tmp_path, *extra))
