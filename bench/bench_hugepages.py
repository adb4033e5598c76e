"""First touch of fresh memory with numpy's transparent-huge-page advice on and off.

numpy calls madvise(MADV_HUGEPAGE) on every array of 4 MB or more unless NUMPY_MADVISE_HUGEPAGE=0
(read at import).  The CLI sets it to 0 before importing numpy (disn_cli/__main__.py); this
measures why: in fresh interpreters, alternating the two settings, the time to build N fresh
257^3 float32 grids with the octree's own upsampling (octree._upsample: 68 MB written per
grid, all kept alive, so that every grid is new memory), and the time of the same work when
each grid is freed before the next (the allocator returns a 68 MB block to the kernel, so these
are new pages too, taken right after the process released as many).

    python bench/bench_hugepages.py [--rounds 5] [--grids 6]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from bench.timing import REPO  # noqa: E402

CHILD = """
import json, sys, time
import numpy as np
from disn_cli import octree
coarse = np.random.default_rng(0).random((129, 129, 129), dtype=np.float32)
fresh, kept = [], []
for _ in range({grids}):
    t = time.perf_counter(); kept.append(octree._upsample(coarse)); fresh.append(time.perf_counter() - t)
kept.clear()
reused = []
for _ in range({grids}):
    t = time.perf_counter(); g = octree._upsample(coarse); reused.append(time.perf_counter() - t); del g
print(json.dumps({{"fresh": fresh, "reused": reused}}))
"""


def run_child(setting: str, grids: int) -> dict:
    env = {**os.environ, "NUMPY_MADVISE_HUGEPAGE": setting, "PYTHONPATH": str(REPO)}
    out = subprocess.run(
        [sys.executable, "-c", CHILD.format(grids=grids)], env=env, check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--rounds", type=int, default=5, help="fresh interpreters per setting (alternating)")
    parser.add_argument("--grids", type=int, default=6, help="257^3 grids built per interpreter")
    args = parser.parse_args(argv)
    results = {"0": [], "1": []}
    for _ in range(args.rounds):
        for setting in results:
            results[setting].append(run_child(setting, args.grids))
    rows = []
    for setting, runs in results.items():
        fresh = np.array([r["fresh"] for r in runs])
        reused = np.array([r["reused"] for r in runs])
        rows.append(
            [
                f"NUMPY_MADVISE_HUGEPAGE={setting}" + (" (disn)" if setting == "0" else " (numpy's default)"),
                f"{np.median(fresh):.3f}",
                f"{fresh.min():.3f} - {fresh.max():.3f}",
                f"{np.median(reused):.3f}",
                f"{reused.min():.3f} - {reused.max():.3f}",
            ]
        )
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    policy = thp.read_text().strip() if thp.is_file() else "not available"
    print(machine_line())
    print(f"Transparent huge pages: {policy}; {args.rounds} interpreters per setting, {args.grids} grids each\n")
    print(
        table(
            [
                "setting",
                "fresh memory: s per 257^3 grid (median)",
                "range",
                "right after freeing a grid: s per grid (median)",
                "range",
            ],
            rows,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
