"""Camera errors of one or more exported models on exactly the synthetic views of a scored draw.

    python scripts/draw_camera_errors.py --results docs/eval/v0.9.0_wide_draw/results.json \\
        --model disn_cli/weights --model runs/cand/model [--data data/v2]

For every synthetic row of a ``models.evaluate_suite`` results file (a suite or a wider draw) it
prepares the view as the suite does (the CLI's re-crop), runs each model's camera network only (no
reconstruction) and takes d_2D (px of the input view, mean over the shape's surface samples) and
the symmetry-aware d_2D (against the nearest copy of the true camera turned by one of the shape's
turn symmetries, ``data/symmetries.json``; ``models.evaluate.d2d_symmetric``). It prints, per split
and category, each model's mean of both, and checks the first model's plain d_2D against the
file's own: a draw scored by an older suite, which kept no symmetry-aware figure, gets it here.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from disn_cli.pipeline import Options, prepare  # noqa: E402
from disn_cli.runtime import Model  # noqa: E402
from models.evaluate import CAMERA_POINTS, d2d_original, d2d_symmetric, load_symmetries  # noqa: E402


def view_errors(models: list[Model], data: Path, row: dict, turns_deg: list[int]) -> list[tuple[float, float]]:
    """[(d_2D px, symmetry-aware d_2D px)] of one suite row's view under each model's camera network;
    the view's record, surface samples and prepared image are read once for all the models."""
    shape_dir = data / row["shape"]
    records = json.loads((shape_dir / "views.json").read_text())["views"]
    record = next(r for r in records if r["files"]["rgba"] == row["view"])
    surface = np.load(shape_dir / "eval.npz")["surface_points"][:CAMERA_POINTS].astype(np.float64)
    K_gt, RT_gt = np.asarray(record["K"], np.float64), np.asarray(record["RT"], np.float64)
    prepared_by_size = {}  # the CLI's re-crop depends only on the model's input size
    errors = []
    for model in models:
        size = model.image_size_px
        if size not in prepared_by_size:
            prepared_by_size[size] = prepare(shape_dir / row["view"], shape_dir.name, Options(color=False), size)
        prepared = prepared_by_size[size]
        RT_est = model.estimate_camera(prepared.model_rgb)
        args = (surface, model.K, RT_est, prepared.framing, K_gt, RT_gt)
        errors.append((d2d_original(*args), d2d_symmetric(*args, turns_deg)))
    return errors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, required=True, help="a suite's or wider draw's results.json")
    parser.add_argument("--model", type=Path, action="append", required=True, help="exported model folder (repeat)")
    parser.add_argument("--data", type=Path, default=Path("data/v2"))
    parser.add_argument("--threads", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        rows_by_split = json.loads(args.results.read_text())["synthetic"]["rows"]
    except (OSError, KeyError, TypeError, json.JSONDecodeError) as error:
        raise SystemExit(f"{args.results}: no synthetic rows ({error.__class__.__name__})") from None
    symmetries = load_symmetries(args.data)
    if symmetries is None:
        raise SystemExit(f"{args.data}: no symmetries.json (index the data set again)")
    models = [Model(path, threads=args.threads, spinning=False) for path in args.model]
    print(f"Camera errors on the synthetic views of {args.results} (px of the input view; d_2D / symmetry-aware)")
    for split, rows in rows_by_split.items():
        # {group: one list of (d2d, d2d_sym) per model}; the models take turns on each view
        groups: dict[str, list[list[tuple[float, float]]]] = defaultdict(lambda: [[] for _ in models])
        worst_mismatch = 0.0
        for row in rows:
            errors = view_errors(models, args.data, row, symmetries.get(row["shape"], [0]))
            worst_mismatch = max(worst_mismatch, abs(errors[0][0] - row["d2d_px"]))
            for group in ("mean", row["category"]):
                for i, pair in enumerate(errors):
                    groups[group][i].append(pair)
        head = " | ".join(str(path) for path in args.model)
        print(f"\n{split} ({len(rows)} views; first model's d_2D within {worst_mismatch:.3f} px of the file's)\n")
        print(f"| group | n | {head} |")
        print("|---|---|" + "---|" * len(models))
        for group in ["mean", *sorted(g for g in groups if g != "mean")]:
            cells = [f"{np.mean([v[0] for v in m]):.2f} / {np.mean([v[1] for v in m]):.2f}" for m in groups[group]]
            print(f"| {group} | {len(groups[group][0])} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
