"""Turn symmetries: found on real meshes' surface samples, written into the data set's index,
served by the data set, and taken by the camera loss and the symmetry-aware d_2D."""

import json
import shutil

import numpy as np
import pytest
import torch
import trimesh

from disn_cli import conventions as cv
from disn_cli.camera import look_at_rotation
from models.data.layout import reindex
from models.dataset import ShapeViews
from models.networks import camera_errors, camera_loss, symmetric_cameras
from models.symmetry import TURN_ANGLES_DEG, candidate_turns, symmetry_mask, turn_about_up, turn_symmetries
from models.train import Trainer, collate
from tests.fixtures_data import tiny_dataset  # noqa: F401
from tests.test_training import _args, _log


def _surface(mesh: trimesh.Trimesh, count: int = 16384) -> np.ndarray:
    mesh = mesh.copy()
    mesh.apply_translation(-mesh.center_mass)
    return trimesh.sample.sample_surface(mesh, count, seed=0)[0]


def test_a_long_box_is_symmetric_under_a_half_turn_only():
    assert turn_symmetries(_surface(trimesh.creation.box((1.0, 0.5, 0.6)))) == [0, 180]


def test_a_square_box_is_symmetric_under_quarter_turns():
    assert turn_symmetries(_surface(trimesh.creation.box((0.8, 0.5, 0.8)))) == [0, 90, 180, 270]


def test_a_cylinder_is_symmetric_under_every_candidate_turn():
    upright = trimesh.creation.cylinder(radius=0.4, height=1.0, sections=128)
    upright.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # axis along +Y
    assert turn_symmetries(_surface(upright)) == list(TURN_ANGLES_DEG)


def test_a_box_with_a_post_at_one_end_has_no_symmetry():
    body = trimesh.creation.box((1.0, 0.2, 0.6))
    post = trimesh.creation.box((0.1, 0.8, 0.1))
    post.apply_translation((0.45, 0.4, 0.0))
    assert turn_symmetries(_surface(trimesh.util.concatenate([body, post]))) == [0]


def test_a_slightly_oval_cylinder_keeps_its_half_turn_only():
    # a 15 deg turn of it passes the distance test, its multiple 90 deg does not: the symmetries
    # are a group, so the lone small turn is dropped
    oval = trimesh.creation.cylinder(radius=0.4, height=1.0, sections=128)
    oval.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    oval.apply_scale((1.06, 1.0, 1.0))
    assert turn_symmetries(_surface(oval)) == [0, 180]


def test_a_box_on_a_round_base_breaks_its_symmetry():
    upright = trimesh.creation.cylinder(radius=0.4, height=1.0, sections=128)
    upright.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    knob = trimesh.creation.box((0.15, 0.15, 0.15))
    knob.apply_translation((0.46, 0.2, 0.0))
    assert turn_symmetries(_surface(trimesh.util.concatenate([upright, knob]))) == [0]


def test_turn_symmetries_refuses_a_malformed_point_set():
    with pytest.raises(ValueError, match="surface points"):
        turn_symmetries(np.zeros((4, 3)))


def test_candidate_turns_and_the_mask_follow_the_angle_list():
    turns = candidate_turns()
    assert turns.shape == (len(TURN_ANGLES_DEG), 3, 3)
    assert np.allclose(turns[0], np.eye(3))
    assert np.allclose(turns[TURN_ANGLES_DEG.index(90)] @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], atol=1e-6)
    assert symmetry_mask([0, 180]).tolist() == [a in (0, 180) for a in TURN_ANGLES_DEG]


def _camera(azimuth_deg: float) -> torch.Tensor:
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(25.0)
    eye = 1.4 * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
    R = np.asarray(look_at_rotation(eye), np.float64)
    return torch.tensor(np.concatenate([cv.VIEW_SCALE * R, (-R @ eye)[:, None]], 1), dtype=torch.float32)[None]


def test_a_camera_turned_by_a_symmetry_costs_nothing_and_by_another_turn_costs_as_before():
    points = torch.tensor(_surface(trimesh.creation.box((1.0, 0.5, 0.6)), 512), dtype=torch.float32)[None]
    truth = _camera(30.0)
    half = symmetric_cameras(truth)[:, TURN_ANGLES_DEG.index(180)]  # the object turned by 180 deg
    quarter = symmetric_cameras(truth)[:, TURN_ANGLES_DEG.index(90)]
    mask = torch.tensor(symmetry_mask([0, 180]))[None]
    assert camera_loss(half, truth, points).item() > 0.05
    assert camera_loss(half, truth, points, symmetry=mask).item() == pytest.approx(0.0, abs=1e-10)
    # a quarter turn is as far from the true camera as from its half-turned copy
    assert camera_loss(quarter, truth, points, symmetry=mask).item() == pytest.approx(
        camera_loss(quarter, truth, points).item(), rel=1e-4
    )
    K = torch.tensor(cv.intrinsics(), dtype=torch.float32)[None]
    plain = camera_errors(half, truth, K, points)[1]
    aware = camera_errors(half, truth, K, points, symmetry=mask)[1]
    assert plain.item() > 10.0 and aware.item() == pytest.approx(0.0, abs=1e-3)


def test_a_symmetric_loss_keeps_gradients_for_the_best_turn():
    points = torch.tensor(_surface(trimesh.creation.box((1.0, 0.5, 0.6)), 256), dtype=torch.float32)[None]
    truth = _camera(30.0)
    pred = symmetric_cameras(_camera(200.0))[:, 0].clone().requires_grad_(True)
    loss = camera_loss(pred, truth, points, symmetry=torch.tensor(symmetry_mask([0, 180]))[None])
    loss.backward()
    assert torch.isfinite(pred.grad).all() and pred.grad.abs().sum() > 0


def test_the_index_records_each_shapes_symmetries_and_the_data_set_serves_them(tiny_dataset):  # noqa: F811
    symmetries = json.loads((tiny_dataset / "symmetries.json").read_text())
    splits = json.loads((tiny_dataset / "splits.json").read_text())
    shape_ids = sorted(sid for ids in splits.values() for sid in ids)
    assert sorted(symmetries) == shape_ids
    for sid, angles in symmetries.items():
        assert angles[0] == 0 and set(angles) <= set(TURN_ANGLES_DEG), sid
        surface = np.load(tiny_dataset / sid / "eval.npz")["surface_points"]
        assert angles == turn_symmetries(surface), sid
    data = ShapeViews(tiny_dataset, "train", 64, 32, seed=0)
    item = data.item(0, 0)
    sid = data.items[0][0]
    assert item["symmetry"].dtype == torch.bool and item["symmetry"].tolist() == symmetry_mask(symmetries[sid]).tolist()


def test_reindex_keeps_known_symmetries_and_finds_missing_ones(tiny_dataset, tmp_path):  # noqa: F811
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    known = json.loads((root / "symmetries.json").read_text())
    first, second = sorted(known)[:2]
    edited = {first: [0, 90], **{k: v for k, v in known.items() if k not in (first, second)}}
    (root / "symmetries.json").write_text(json.dumps(edited))
    reindex(root)
    after = json.loads((root / "symmetries.json").read_text())
    assert after[first] == [0, 90]  # a recorded entry is kept as it is
    assert after[second] == known[second]  # a missing one is found again


def test_a_turn_about_up_keeps_the_up_axis():
    assert np.allclose(turn_about_up(37.0) @ cv.UP_AXIS, cv.UP_AXIS)


def test_a_camera_run_with_the_symmetric_loss_selects_on_the_symmetry_aware_d2d(tiny_dataset, tmp_path):  # noqa: F811
    trainer = Trainer(
        _args(tiny_dataset, tmp_path, "--steps", "2", "--train", "pose", "--framing", "--camera-symmetry")
    )
    trainer.run()
    rows = _log(tmp_path)
    validated = [r for r in rows if r.get("val_d2d_px")]
    assert validated and all(float(r["val_d2d_sym_px"]) <= float(r["val_d2d_px"]) + 1e-6 for r in validated)
    assert trainer.best["metric"] == "val_d2d_sym_px"
    batch = collate([trainer.val_set.item(i, 0) for i in trainer.val_indices])
    assert batch["symmetry"][:, 0].all()  # the identity always counts


def test_the_symmetric_loss_needs_the_data_sets_symmetries(tiny_dataset, tmp_path):  # noqa: F811
    root = tmp_path / "data"
    shutil.copytree(tiny_dataset, root)
    (root / "symmetries.json").unlink()
    with pytest.raises(SystemExit, match="no symmetries.json; write it with: python -m models.data index"):
        Trainer(_args(root, tmp_path / "run", "--steps", "1", "--train", "pose", "--framing", "--camera-symmetry"))
    assert ShapeViews(root, "train", 64, 32).item(0, 0)["symmetry"].tolist() == symmetry_mask([0]).tolist()
