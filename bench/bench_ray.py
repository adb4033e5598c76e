"""``disn batch`` on a local Ray against ``disn reconstruct --jobs 2`` on the same inputs:
images/minute (end to end, and without Ray's start-up), peak memory per worker, and the
start-up time of the local cluster.  The two modes run interleaved (ABAB..., the first of each
round alternating) so that a background load drifts over both alike.

Inputs: the benchmark images (examples, then ../shared/data when present), repeated under new
names until --images are reached.  Needs the ray extra (pip install -e '.[ray]').

    python bench/bench_ray.py                          # 32 images at 128 cells, 3 repetitions
    python bench/bench_ray.py --images 2 --repeats 1   # smoke run
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, table  # noqa: E402
from bench.timing import bench_images, default_model, disn_command, load_note, median, run_measured, short  # noqa: E402

SUMMARY = re.compile(
    r"disn batch: (?P<done>\d+) done, \d+ skipped, (?P<failed>\d+) failed in [0-9.]+ s.*?"
    r"(?P<workers>\d+) workers(?:, peak memory per worker (?P<peak>[0-9.]+) MiB)?.*?"
    r"local Ray start (?P<start>[0-9.]+) s(?:; first worker ready (?P<ready>[0-9.]+) s)?"
)


def make_folder(root: Path, count: int) -> Path:
    """``count`` images (real inputs, repeated under new names) in a fresh folder."""
    sources = bench_images()
    folder = root / "in"
    folder.mkdir(parents=True)
    for i in range(count):
        src = sources[i % len(sources)]
        shutil.copy(src, folder / f"{i:03d}_{src.stem}{src.suffix.lower()}")
    return folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--images", type=int, default=32)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2, help="the --jobs of the reconstruct arm")
    args = parser.parse_args(argv)
    try:
        import ray  # noqa: F401
    except ImportError:
        print("bench_ray needs the ray extra: pip install -e '.[ray]'", file=sys.stderr)
        return 2
    model = args.model or default_model()
    root = Path(tempfile.mkdtemp(prefix="disn_bench_ray_"))
    folder = make_folder(root, args.images)
    common = ["--resolution", str(args.resolution), "--model", str(model), "--force"]
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    arms = {
        f"reconstruct --jobs {args.jobs}": lambda out: [
            *disn_command(), "reconstruct", str(folder), "-o", str(out), "--jobs", str(args.jobs), "-q", *common
        ],
        f"batch (local Ray, {cpus} CPUs)": lambda out: [*disn_command(), "batch", str(folder), "-o", str(out), *common],
    }  # fmt: skip
    walls = {name: [] for name in arms}
    steady = {name: [] for name in arms}
    rss = {name: [] for name in arms}
    starts, readies, peaks = [], [], []
    names = list(arms)
    for r in range(args.repeats):
        for name in names if r % 2 == 0 else names[::-1]:
            out = root / f"out_{len(walls[name])}_{names.index(name)}"
            proc, wall, peak_rss = run_measured(arms[name](out))
            if proc.returncode != 0:
                print(f"{name}: exit {proc.returncode}\n{proc.stderr[-2000:]}", file=sys.stderr)
                return 1
            walls[name].append(wall)
            rss[name].append(peak_rss / 1024)
            steady[name].append(wall)
            if name.startswith("batch"):
                m = SUMMARY.search(proc.stderr)
                if m is None:
                    print(f"no summary line in:\n{proc.stderr[-2000:]}", file=sys.stderr)
                    return 1
                start, ready = float(m["start"]), float(m["ready"] or 0.0)
                starts.append(start)
                readies.append(ready)
                peaks.append(float(m["peak"]) if m["peak"] else float("nan"))
                steady[name][-1] = wall - start - ready
            shutil.rmtree(out, ignore_errors=True)

    base = median(walls[names[0]])
    rows = []
    for name in names:
        w, s = median(walls[name]), median(steady[name])
        per_worker = f"{median(peaks):.0f}" if name.startswith("batch") else "-"
        rows.append(
            [
                name,
                args.images,
                f"{w:.1f}",
                f"{60 * args.images / w:.1f}",
                f"{60 * args.images / s:.1f}" if s > 0 else "-",
                f"{base / w:.2f}x",
                per_worker,
                f"{median(rss[name]):.0f}",
            ]
        )
    print(machine())
    print(load_note())
    print(
        f"Model: {short(model)}; {args.resolution} cells; OBJ output; {args.images} images; "
        f"{args.repeats} interleaved repetition(s), medians\n"
    )
    headers = [
        "mode",
        "images",
        "wall s",
        "images/min",
        "images/min without start-up",
        f"speed vs --jobs {args.jobs}",
        "peak MiB per worker",
        "peak RSS MiB of the command (time -v; batch: the driver)",
    ]
    print(table(headers, rows))
    print(
        "\n"
        + table(
            ["local Ray start-up s", "first worker ready s (model load included)"],
            [[f"{median(starts):.1f}", f"{median(readies):.1f}"]],
        )
    )
    shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
