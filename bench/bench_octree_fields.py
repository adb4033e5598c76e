"""Octree refinement rules on a model's own fields: evaluations and exactness against dense.

The model's dense 257^3 grid is computed once per input (~90 s each on 2 cores; cached under
--cache, keyed by the model's manifest hash), then every octree configuration runs against a
lookup of that grid: the counts are those of the real network, the runs cost only bookkeeping.
Printed per input: evaluations and the factor fewer than dense, the octree's own time (bookkeeping:
everything but the lookups, in this process: the first configuration per input runs on fresh
memory, the later ones on reused memory), nodes whose sign differs from
dense, inside parts (dense / octree), and the floor (nodes of the finest cells that hold the
dense surface: what any method reproducing the dense mesh must evaluate at the finest level).

    python bench/bench_octree_fields.py                         # shipped model, 8 real inputs
    python bench/bench_octree_fields.py --max-images 2 --resolution 128
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from bench.timing import bench_images, default_model, short  # noqa: E402

CONFIGS = {
    "lipschitz 1.5, base 32": dict(bound="lipschitz", base_resolution=32),
    "local, base 32": dict(bound="local", base_resolution=32),
    "local, base 16 (default)": dict(),
}


def dense_grid(model, path: Path, resolution: int, cache: Path) -> np.ndarray:
    from disn_cli import octree, pipeline

    key = hashlib.sha256((model.directory / "manifest.json").read_bytes()).hexdigest()[:12]
    name = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:8]
    file = cache / f"{key}_{resolution}_{path.stem}_{name}.npy"
    if file.exists():
        return np.load(file)
    prepared = pipeline.prepare(path, str(path), pipeline.Options(), model.image_size_px)
    RT = model.estimate_camera(prepared.model_rgb)
    fn = model.sdf_function(model.K, RT, model.encode(prepared.model_rgb))
    grid, _ = octree.evaluate_dense(fn, resolution, 8192)
    cache.mkdir(parents=True, exist_ok=True)
    np.save(file, grid)
    return grid


def lookup(grid: np.ndarray):
    """sdf_fn reading a dense (n,)*3 grid at the grid's own nodes."""
    from disn_cli import conventions as cv

    n = grid.shape[0]
    axis = cv.grid_axis(n).astype(np.float64)
    step = axis[1] - axis[0]
    flat = grid.reshape(-1)
    strides = np.array([n * n, n, 1], dtype=np.int64)

    def fn(points: np.ndarray) -> np.ndarray:
        return flat[np.rint((points - axis[0]) / step).astype(np.int64) @ strides]

    return fn


def floor_nodes(inside: np.ndarray) -> int:
    """Nodes of the cells whose corners disagree in sign."""
    c = inside.shape[0] - 1
    corners = [inside[a : a + c, b : b + c, e : e + c] for a in (0, 1) for b in (0, 1) for e in (0, 1)]
    mixed = np.logical_or.reduce(corners) & ~np.logical_and.reduce(corners)
    nodes = np.zeros_like(inside)
    for a in (0, 1):
        for b in (0, 1):
            for e in (0, 1):
                nodes[a : a + c, b : b + c, e : e + c] |= mixed
    return int(nodes.sum())


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--images", type=Path, nargs="*", default=None)
    parser.add_argument("--max-images", type=int, default=8)
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--cache", type=Path, default=Path("/tmp/disn_dense_cache"))
    args = parser.parse_args(argv)

    from scipy import ndimage

    from disn_cli import octree
    from disn_cli.runtime import Model

    model_dir = args.model or default_model()
    model = Model(model_dir)
    images = (args.images or bench_images(shared=True))[: args.max_images]
    rows = []
    for path in images:
        grid = dense_grid(model, path, args.resolution, args.cache)
        inside = grid < 0
        dense_parts = ndimage.label(inside)[1]
        floor = floor_nodes(inside)
        fn = lookup(grid)
        for label, kw in CONFIGS.items():
            kw = dict(kw)
            base = kw.pop("base_resolution", octree.DEFAULT_BASE_RESOLUTION)
            got, stats = octree.evaluate_grid(fn, args.resolution, base, 8192, **kw)
            rows.append(
                [
                    short(path),
                    label,
                    stats.evaluated_points,
                    f"{stats.dense_points / stats.evaluated_points:.1f}x",
                    f"{stats.bookkeeping_seconds:.3f}",
                    int(((got < 0) != inside).sum()),
                    f"{dense_parts} / {ndimage.label(got < 0)[1]}",
                    f"{floor} ({stats.dense_points / floor:.0f}x)",
                ]
            )
        print(f"  done: {short(path)}", file=sys.stderr)
    print(machine_line())
    print(
        f"Model {short(model_dir)}; {args.resolution} cells ({(args.resolution + 1) ** 3:,} dense "
        "evaluations); octree runs on a lookup of the model's dense grid\n"
    )
    print(
        table(
            [
                "input",
                "octree",
                "evaluated",
                "fewer than dense",
                "bookkeeping s",
                "nodes of other sign",
                "inside parts (dense / octree)",
                "floor: nodes of sign-change cells",
            ],
            rows,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
