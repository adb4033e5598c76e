"""Training: two steps of every variant and preset, determinism, resume (step, schedule, data
position), selection of best.pt, frozen BatchNorm, validation subset, corrupt checkpoints, DDP."""

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from models.networks import SDFConfig
from models.train import (
    PRESETS,
    TrainConfig,
    Trainer,
    collate,
    load_checkpoint,
    lr_factor,
    on_cpu,
    parse_args,
    validation_indices,
)
from tests.fixtures_data import tiny_checkpoint, tiny_dataset  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]


def _args(data, out, *extra):
    return parse_args(
        [
            "--data",
            str(data),
            "--out",
            str(out),
            "--preset",
            "tiny",
            "--batch",
            "4",
            "--points",
            "128",
            "--surface-points",
            "64",
            "--val-every",
            "2",
            "--val-items",
            "4",
            *extra,
        ]
    )


def _log(run: Path) -> list[dict]:
    return list(csv.DictReader(open(run / "log.csv")))


def _assert_finite_losses(run: Path, *keys):
    rows = _log(run)
    assert rows
    for row in rows:
        for key in keys:
            assert math.isfinite(float(row[key])), (key, row)


@pytest.mark.parametrize("variant", SDFConfig.VARIANTS)
def test_two_steps_of_every_variant(tiny_dataset, tmp_path, variant):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path, "--steps", "2", "--variant", variant)).run()
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["step"] == 2 and state["sdf_config"]["variant"] == variant
    log = (tmp_path / "log.csv").read_text().splitlines()
    assert log[0].startswith("step,") and len(log) == 2
    assert (tmp_path / "loss_curve.png").is_file()
    _assert_finite_losses(tmp_path, "sdf_loss", "cam_loss", "sdf_grad_norm", "val_sign_acc")
    assert (tmp_path / "best.pt").is_file()


@pytest.mark.parametrize(
    "preset, extra",
    [
        ("slim", ()),
        ("lite0", ("--input-px", "137")),
        ("lite0", ("--input-px", "224", "--augment")),
        ("paper", ()),
    ],
)
def test_two_steps_of_every_preset(tiny_dataset, tmp_path, preset, extra):  # noqa: F811
    assert preset in PRESETS
    args = _args(tiny_dataset, tmp_path, "--steps", "2", "--batch", "2", "--points", "64", "--val-items", "2", *extra)
    args.preset = preset
    trainer = Trainer(args)
    trainer.run()
    _assert_finite_losses(tmp_path, "sdf_loss", "cam_loss", "val_sdf_l1", "val_d2d_px")
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["step"] == 2 and state["train_config"]["preset"] == preset
    if preset == "lite0":
        assert state["sdf_config"]["encoder"]["arch"] == "lite0"
        assert state["sdf_config"]["encoder"]["input_size_px"] == int(extra[1])


def test_lite0_starts_pretrained_with_frozen_bn_and_a_lower_encoder_lr(tiny_dataset, tmp_path):  # noqa: F811
    from models.encoders import imagenet_weights_path

    args = _args(tiny_dataset, tmp_path, "--steps", "2", "--batch", "2", "--points", "64", "--input-px", "137")
    args.preset, args.train = "lite0", "sdf"
    trainer = Trainer(args)
    pretrained = torch.load(imagenet_weights_path(), weights_only=True)
    backbone = trainer.sdf_net.encoder.backbone
    assert torch.equal(backbone._conv_stem.weight, pretrained["_conv_stem.weight"])
    stats = {k: v.clone() for k, v in backbone.state_dict().items() if "running" in k}
    trainer.run()
    for key, value in backbone.state_dict().items():
        if "running" in key:
            assert torch.equal(value, stats[key]), key  # BatchNorm statistics frozen
    assert not torch.equal(backbone._conv_stem.weight, pretrained["_conv_stem.weight"])  # but trained
    lrs = [g["lr"] / g["lr_scale"] for g in trainer.opt_sdf.param_groups]
    assert [g["lr_scale"] for g in trainer.opt_sdf.param_groups] == [0.1, 1.0]
    assert lrs[0] == pytest.approx(lrs[1])


def test_bn_statistics_update_without_frozen_bn(tiny_dataset, tmp_path):  # noqa: F811
    args = _args(tiny_dataset, tmp_path, "--steps", "1", "--batch", "2", "--points", "64", "--input-px", "137")
    args.preset, args.train, args.frozen_bn = "lite0", "sdf", False
    trainer = Trainer(args)
    before = trainer.sdf_net.encoder.backbone._bn0.running_mean.clone()
    trainer.run()
    assert not torch.equal(trainer.sdf_net.encoder.backbone._bn0.running_mean, before)


def test_schedule_warms_up_and_decays_to_the_floor():
    cfg = TrainConfig(lr=1e-3, warmup_steps=10, total_steps=110, lr_floor=0.1)
    factors = [lr_factor(cfg, s) for s in range(0, 130)]
    assert factors[0] == pytest.approx(0.1) and factors[9] == pytest.approx(1.0)
    assert factors[10] == pytest.approx(1.0) and factors[60] == pytest.approx(0.55)
    assert factors[110] == pytest.approx(0.1) and factors[129] == pytest.approx(0.1)
    assert all(a >= b for a, b in zip(factors[10:], factors[11:]))
    short = TrainConfig(lr=1e-3, warmup_steps=500, steps=20)  # warm-up capped at a tenth: 2 steps
    assert lr_factor(short, 0) == pytest.approx(0.5) and lr_factor(short, 2) == pytest.approx(1.0)
    restart = TrainConfig(lr=1e-3, warmup_steps=10, total_steps=1110, lr_floor=0.1, cycle_start=1000)
    assert [lr_factor(restart, 1000 + s) for s in range(130)] == pytest.approx(factors)
    assert lr_factor(restart, 400) == pytest.approx(0.1)  # before the cycle: its first step's
    step = TrainConfig(schedule="step", batch=16, lr_decay_every_samples=160, lr_decay=0.5)
    assert lr_factor(step, 9) == 1.0 and lr_factor(step, 10) == 0.5


def test_resume_continues_step_schedule_and_best(tiny_dataset, tmp_path):  # noqa: F811
    sched = ("--warmup-steps", "2", "--total-steps", "20", "--lr", "1e-3")
    Trainer(_args(tiny_dataset, tmp_path / "a", "--steps", "6", *sched)).run()
    Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "4", *sched)).run()
    resumed = Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "6", *sched))
    assert resumed.step == 4 and resumed.best is not None
    state = load_checkpoint(tmp_path / "b" / "checkpoint.pt")
    assert state["schedule"]["step"] == 4 and state["schedule"]["factor"] == pytest.approx(resumed.lr_now() / 1e-3)
    resumed.run()
    a, b = _log(tmp_path / "a"), _log(tmp_path / "b")
    assert [r["step"] for r in a] == [r["step"] for r in b] == ["2", "4", "6"]
    for ra, rb in zip(a, b):
        assert float(ra["lr"]) == pytest.approx(float(rb["lr"]))
        assert float(ra["sdf_loss"]) == pytest.approx(float(rb["sdf_loss"]), rel=1e-5)
        assert float(ra["val_sdf_l1"]) == pytest.approx(float(rb["val_sdf_l1"]), rel=1e-5)
    sa = load_checkpoint(tmp_path / "a" / "checkpoint.pt")
    sb = load_checkpoint(tmp_path / "b" / "checkpoint.pt")
    assert sa["step"] == sb["step"] == 6 and sa["epoch"] == sb["epoch"] and sa["position"] == sb["position"]
    for key in sa["sdf_state"]:
        assert torch.equal(sa["sdf_state"][key], sb["sdf_state"][key]), key
    best = load_checkpoint(tmp_path / "b" / "best.pt")
    assert best["opt_sdf"] is None and best["best"]["metric"] == "val_sdf_l1"
    values = [float(r["val_sdf_l1"]) for r in b]
    assert best["step"] == 2 * (1 + int(np.argmin(values))) and best["best"]["value"] == pytest.approx(min(values))


def test_a_resumed_run_on_other_validation_items_restarts_selection(tiny_dataset, tmp_path, capsys):  # noqa: F811
    # a best value measured on other items (here a stored value below any real L1, as after the
    # data set grew) must not keep the resumed run from writing a best.pt of its own
    run = tmp_path / "run"
    Trainer(_args(tiny_dataset, run, "--steps", "2")).run()
    state = load_checkpoint(run / "checkpoint.pt")
    assert state["best"]["val_key"]
    state["best"] = {**state["best"], "value": 0.0, "val_key": "other items"}
    torch.save(state, run / "checkpoint.pt")
    (run / "best.pt").unlink()
    resumed = Trainer(_args(tiny_dataset, run, "--steps", "4"))
    assert resumed.best is None
    assert "measured on other validation items; selection restarts" in capsys.readouterr().out
    resumed.run()
    best = load_checkpoint(run / "best.pt")
    assert best["step"] == 4 and best["best"]["value"] > 0.0
    # the same items again: the stored best stands
    again = Trainer(_args(tiny_dataset, run, "--steps", "6"))
    assert again.best is not None and again.best["step"] == 4


def test_validate_only_reports_the_checkpoints_metrics(tiny_dataset, tmp_path, capsys):  # noqa: F811
    from models.train import main

    out = tmp_path / "run"
    with pytest.raises(SystemExit, match="no .*checkpoint.pt"):
        main(["--data", str(tiny_dataset), "--out", str(out), "--validate-only"])
    trainer = Trainer(_args(tiny_dataset, out, "--steps", "2"))
    trainer.run()
    expected = trainer.validate()
    capsys.readouterr()
    common = ["--data", str(tiny_dataset), "--out", str(out), "--preset", "tiny", "--val-items", "4"]
    common += ["--points", "128", "--surface-points", "64"]
    assert main([*common, "--validate-only"]) == 0
    reported = json.loads(capsys.readouterr().out)
    assert reported["step"] == 2 and reported["val_sdf_l1"] == pytest.approx(expected["val_sdf_l1"], rel=1e-6)
    assert _log(out)[-1]["step"] == "2"  # nothing trained


def test_workers_give_the_same_batches(tiny_dataset, tmp_path):  # noqa: F811
    batches = []
    for workers in ("0", "2"):
        trainer = Trainer(_args(tiny_dataset, tmp_path / workers, "--steps", "3", "--workers", workers, "--augment"))
        batches.append([trainer.next_batch() for _ in range(9)])  # across an epoch boundary (32 items, batch 4)
        assert trainer.epoch == 1
    for a, b in zip(*batches):
        for key in a:
            assert torch.equal(a[key], b[key]), key


def test_validation_subset_all_views_or_a_seeded_draw(tiny_dataset):  # noqa: F811
    from models.dataset import ShapeViews

    train = ShapeViews(tiny_dataset, "train")  # 16 shapes x 2 views
    every = validation_indices(train, 8, 0, seed=0)
    assert len(every) == 8 and len({train.items[i][0] for i in every}) == 4
    assert {train.items[i][1] for i in every} == {0, 1}
    drawn = validation_indices(train, 8, 1, seed=0)
    assert len(drawn) == 8 and len({train.items[i][0] for i in drawn}) == 8
    assert drawn == validation_indices(train, 8, 1, seed=0)
    assert {train.items[i][1] for i in validation_indices(train, 16, 1, seed=3)} == {0, 1}


def test_held_out_splits_are_never_trained_on(tiny_dataset, tmp_path):  # noqa: F811
    for split in ("heldout", "test"):
        with pytest.raises(SystemExit, match="held-out"):
            Trainer(_args(tiny_dataset, tmp_path, "--split-train", split))


def test_a_restart_outside_the_schedule_is_refused(tiny_dataset, tmp_path):  # noqa: F811
    with pytest.raises(SystemExit, match="--cycle-start 20"):
        Trainer(_args(tiny_dataset, tmp_path, "--steps", "20", "--cycle-start", "20"))


def test_the_camera_network_trains_on_reframed_views(tiny_dataset, tmp_path):  # noqa: F811
    """--framing with the camera network: its loss and validation d_2D read the prediction with
    the fixed model K against the crop's K (what the CLI does), so the true camera is not a
    zero-error prediction there."""
    trainer = Trainer(_args(tiny_dataset, tmp_path, "--steps", "2", "--train", "pose", "--framing"))
    trainer.run()
    assert load_checkpoint(tmp_path / "checkpoint.pt")["train_config"]["framing"]
    batch = collate([trainer.val_set.item(i, 0) for i in trainer.val_indices[:4]])
    assert not torch.allclose(batch["K"], trainer.pose_K.expand(len(batch["K"]), 3, 3))
    metrics = trainer.validate()
    assert np.isfinite(metrics["val_d2d_px"]) and metrics["val_d2d_px"] > 0


def test_categories_limit_the_splits_and_category_free_shapes_train_no_camera(tiny_dataset, tmp_path):  # noqa: F811
    trainer = Trainer(_args(tiny_dataset, tmp_path, "--categories", "chair", "--steps", "1"))
    assert trainer.train_set.shape_ids and {s.split("/")[0] for s in trainer.train_set.shape_ids} == {"chair"}
    assert {s.split("/")[0] for s in trainer.val_set.shape_ids} <= {"chair"}  # a category's val may be empty
    trainer.train_set.categories = ["chair", "freeform", "table"]
    assert trainer.has_frame(torch.tensor([0, 1, 2, 1])).tolist() == [True, False, True, False]


def test_pose_only_and_shift_head(tiny_dataset, tmp_path):  # noqa: F811
    Trainer(_args(tiny_dataset, tmp_path, "--steps", "1", "--train", "pose", "--predict-shift")).run()
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["sdf_state"] is None and state["pose_config"]["predict_shift"]


def test_deterministic_and_resume_equals_uninterrupted(tiny_dataset, tmp_path):  # noqa: F811
    horizon = ("--total-steps", "40")  # the schedule's; --steps only stops the segment
    Trainer(_args(tiny_dataset, tmp_path / "a", "--steps", "4", *horizon)).run()
    Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "2", *horizon)).run()
    Trainer(_args(tiny_dataset, tmp_path / "b", "--steps", "4", *horizon)).run()  # resumes at step 2
    a = load_checkpoint(tmp_path / "a" / "checkpoint.pt")
    b = load_checkpoint(tmp_path / "b" / "checkpoint.pt")
    assert a["step"] == b["step"] == 4
    for key in a["sdf_state"]:
        assert torch.equal(a["sdf_state"][key], b["sdf_state"][key]), key
    for key in a["pose_state"]:
        assert torch.equal(a["pose_state"][key], b["pose_state"][key]), key


def test_checkpoint_loads_weights_only(tiny_checkpoint):  # noqa: F811
    state = torch.load(tiny_checkpoint, weights_only=True)
    assert state["train_config"]["preset"] == "tiny"


def test_corrupt_checkpoint_gives_a_clear_error(tmp_path, tiny_checkpoint):  # noqa: F811
    bad = tmp_path / "checkpoint.pt"
    bad.write_bytes(tiny_checkpoint.read_bytes()[:1000])
    with pytest.raises(SystemExit, match="cannot read checkpoint"):
        load_checkpoint(bad)


def test_ddp_two_cpu_processes(tiny_dataset, tmp_path):  # noqa: F811
    """torchrun with 2 processes on the gloo backend trains and checkpoints."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc-per-node",
        "2",
        "--master-port",
        "29517",
        "-m",
        "models.train",
        "--data",
        str(tiny_dataset),
        "--out",
        str(tmp_path),
        "--preset",
        "tiny",
        "--batch",
        "2",
        "--points",
        "64",
        "--surface-points",
        "32",
        "--steps",
        "2",
        "--val-every",
        "2",
        "--val-items",
        "2",
        "--threads",
        "1",
    ]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["step"] == 2


def test_a_device_that_is_not_there_gives_a_clear_error(tiny_dataset, tmp_path):  # noqa: F811
    with pytest.raises(SystemExit, match="--device gpu: not a device"):
        Trainer(_args(tiny_dataset, tmp_path, "--device", "gpu"))
    with pytest.raises(SystemExit, match="--device meta: only cpu and cuda"):
        Trainer(_args(tiny_dataset, tmp_path, "--device", "meta"))
    if not torch.cuda.is_available():
        with pytest.raises(SystemExit, match="--device cuda: .*no CUDA device"):
            Trainer(_args(tiny_dataset, tmp_path, "--device", "cuda"))


def test_checkpoint_state_is_plain_cpu_tensors(tiny_dataset, tmp_path):  # noqa: F811
    """What a run saves (weights and Adam moments) is detached CPU tensors in the optimiser's own
    containers, whatever --device trained it, so a checkpoint resumes on another device."""
    trainer = Trainer(_args(tiny_dataset, tmp_path, "--steps", "1", "--device", "cpu"))
    trainer.run()
    state = trainer.state()
    moments = state["opt_sdf"]["state"]
    assert moments and all(t.device.type == "cpu" and not t.requires_grad for m in moments.values() for t in m.values())
    assert isinstance(state["opt_sdf"]["param_groups"], list)
    assert all(t.device.type == "cpu" for t in state["sdf_state"].values())
    nested = on_cpu({"a": [torch.ones(2, requires_grad=True), (torch.zeros(1), 3)], "b": "x"})
    assert isinstance(nested["a"], list) and isinstance(nested["a"][1], tuple) and nested["b"] == "x"
    assert not nested["a"][0].requires_grad and nested["a"][1][1] == 3
