"""Data generation speed: shapes/min and views/s of `models.data generate` on this machine.

    python bench/bench_generate.py [--per-category 2] [--views 24] [--jobs 2]
Extrapolates the time of a 13 x 200 x 24 set from the measured rate.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from models.data import generate  # noqa: E402
from models.shapes import CATEGORIES, make_shape  # noqa: E402


def main() -> None:
    parser = make_parser(__doc__)
    parser.add_argument("--per-category", type=int, default=2)
    parser.add_argument("--views", type=int, default=24)
    parser.add_argument("--size", type=int, default=137)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    rows = []
    t = time.perf_counter()
    for c in CATEGORIES:
        for s in range(5):
            make_shape(c, 1000 + s)
    shape_s = (time.perf_counter() - t) / (5 * len(CATEGORIES))
    for aux in (True, False):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            generate(Path(tmp), args.per_category, args.views, args.size, "easy", 500, jobs=args.jobs, aux=aux)
            seconds = time.perf_counter() - t
        shapes = args.per_category * len(CATEGORIES)
        rate = shapes / seconds * 60
        rows.append(
            [
                f"{args.views} views {args.size}px, aux={'yes' if aux else 'no'}",
                shapes,
                seconds,
                rate,
                shapes * args.views / seconds,
                13 * 200 / rate,
            ]
        )
    print(machine_line(f"jobs {args.jobs}", f"procedural shape alone: {shape_s * 1000:.0f} ms") + "\n")
    print(table(["setting", "shapes", "seconds", "shapes/min", "views/s", "13x200 set (min)"], rows))


if __name__ == "__main__":
    main()
