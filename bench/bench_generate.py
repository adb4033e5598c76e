"""Data generation speed: shapes/min and views/s of `models.data generate` on this machine.

    python bench/bench_generate.py [--per-category 2] [--views 24] [--jobs 2] [--repeats 2]
Extrapolates the time of a 13 x 200 x 24 set from the measured rate.  Compares, interleaved,
the workers' native-library threads as `generate` sets them (cores / jobs) against each
library's own default (a thread per core in every worker), with and without the auxiliary maps.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from models.data import generate  # noqa: E402
from models.data.generate import default_worker_threads  # noqa: E402
from models.shapes import CATEGORIES, make_shape  # noqa: E402


def main() -> None:
    parser = make_parser(__doc__)
    parser.add_argument("--per-category", type=int, default=2)
    parser.add_argument("--views", type=int, default=24)
    parser.add_argument("--size", type=int, default=137)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2, help="interleaved runs of every setting")
    args = parser.parse_args()
    t = time.perf_counter()
    for c in CATEGORIES:
        for s in range(5):
            make_shape(c, 1000 + s)
    shape_s = (time.perf_counter() - t) / (5 * len(CATEGORIES))
    per_worker = default_worker_threads(args.jobs)
    settings = [
        (f"aux={'yes' if aux else 'no'}, threads/worker {label}", aux, threads)
        for aux in (True, False)
        for label, threads in ((f"{per_worker} (generate's)", None), ("library default", 0))
    ]
    seconds = {name: [] for name, _, _ in settings}
    for _ in range(args.repeats):
        for name, aux, threads in settings:
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                generate(
                    Path(tmp),
                    args.per_category,
                    args.views,
                    args.size,
                    "easy",
                    500,
                    jobs=args.jobs,
                    aux=aux,
                    worker_threads=threads,
                )
                seconds[name].append(time.perf_counter() - t)
    shapes = args.per_category * len(CATEGORIES)
    rows = []
    for name, _, _ in settings:
        best = min(seconds[name])
        rate = shapes / best * 60
        rows.append(
            [
                f"{args.views} views {args.size}px, {name}",
                shapes,
                best,
                rate,
                shapes * args.views / best,
                13 * 200 / rate,
            ]
        )
    print(machine_line(f"jobs {args.jobs}", f"procedural shape alone: {shape_s * 1000:.0f} ms") + "\n")
    print(f"best of {args.repeats} interleaved runs per setting\n")
    print(table(["setting", "shapes", "seconds", "shapes/min", "views/s", "13x200 set (min)"], rows))


if __name__ == "__main__":
    main()
