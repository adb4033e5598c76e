"""Shared session fixtures for the training-side tests: a tiny generated data set and a
two-step-trained checkpoint (import the fixtures into a test module to use them)."""

from pathlib import Path

import pytest

TINY_CATEGORIES = ["chair", "table"]


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """A real generated data set: 2 categories x 10 shapes x 2 views at 137 px (seeds 0..9,
    so the splits hold 8 train, 1 val, 1 test shapes per category)."""
    from models.data import generate

    root = tmp_path_factory.mktemp("tiny_dataset")
    generate(
        root, per_category=10, views=2, size_px=137, regime="easy", seed=0, categories=TINY_CATEGORIES, jobs=2, aux=True
    )
    return root


@pytest.fixture(scope="session")
def tiny_checkpoint(tiny_dataset, tmp_path_factory) -> Path:
    """Two training steps of the tiny preset (pose + two-stream SDF)."""
    from models.train import Trainer, parse_args

    out = tmp_path_factory.mktemp("tiny_run")
    cfg = parse_args(
        [
            "--data",
            str(tiny_dataset),
            "--out",
            str(out),
            "--preset",
            "tiny",
            "--steps",
            "2",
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
        ]
    )
    Trainer(cfg).run()
    return out / "checkpoint.pt"
