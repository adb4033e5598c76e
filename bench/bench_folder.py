"""Folder mode vs a shell loop calling the CLI once per image: images per minute on 20+ images,
and peak RSS of folder mode as the number of images grows (it should stay flat: one model,
one image at a time).

Inputs: the benchmark images (examples, then ../shared/data renderings and photos when present),
repeated under new names until --images are reached.  Model: --model (default: the shipped
disn_cli/weights when present, else /tmp/slim_random_model).

    python bench/bench_folder.py                   # 22 images at 128 cells, RSS at 1/5/10/22
    python bench/bench_folder.py --quick           # 6 images at 64 cells
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, section, table  # noqa: E402
from bench.timing import bench_images, default_model, disn_command, run_measured, short  # noqa: E402


def make_folder(root: Path, count: int) -> Path:
    """``count`` images (real inputs, repeated under new names) in a fresh folder."""
    sources = bench_images(extra_jpg=True)
    folder = root / f"in_{count}"
    folder.mkdir(parents=True)
    for i in range(count):
        src = sources[i % len(sources)]
        shutil.copy(src, folder / f"{i:03d}_{src.stem}{src.suffix.lower()}")
    return folder


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--images", type=int, default=22)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--rss-counts", type=int, nargs="*", default=[1, 5, 10])
    parser.add_argument("--jobs", type=int, nargs="*", default=[2], help="also time folder mode with --jobs N")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    if args.quick:
        args.images, args.resolution, args.rss_counts, args.jobs = 6, 64, [1, 3], []
    model = args.model or default_model()
    root = Path(tempfile.mkdtemp(prefix="disn_bench_folder_"))
    folder = make_folder(root, args.images)
    common = ["--resolution", str(args.resolution), "--model", str(model), "-q", "--force"]
    disn = " ".join(f"'{c}'" for c in disn_command())

    rows = []
    # shell loop: one process per image
    loop = (
        f'for f in \'{folder}\'/*; do n=$(basename "$f"); {disn} reconstruct "$f" -o \'{root}/loop/\'"${{n%.*}}".obj '
        f"{' '.join(common)} || exit 1; done"
    )
    (root / "loop").mkdir()

    def row(label, proc, wall, rss, wall_loop, rss_note=""):
        ok = proc.returncode == 0
        return [
            label,
            args.images,
            f"{wall:.1f}",
            f"{60 * args.images / wall:.1f}" if ok else f"failed: {proc.stderr[-200:]}",
            f"{wall_loop / wall:.2f}x",
            f"{rss / 1024:.0f}{rss_note}",
        ]

    proc, wall_loop, rss_loop = run_measured(["bash", "-c", loop])
    rows.append(row("shell loop (1 process per image)", proc, wall_loop, rss_loop, wall_loop))
    # folder mode: one process, one model
    proc, wall, rss = run_measured([*disn_command(), "reconstruct", str(folder), "-o", str(root / "folder"), *common])
    rows.append(row("folder mode (1 process)", proc, wall, rss, wall_loop))
    for jobs in args.jobs:
        proc, wall, rss = run_measured(
            [*disn_command(), "reconstruct", str(folder), "-o", str(root / f"jobs{jobs}"), "--jobs", str(jobs), *common]
        )
        rows.append(row(f"folder mode --jobs {jobs}", proc, wall, rss, wall_loop, " (largest process)"))

    rss_rows = []
    for count in sorted(set(args.rss_counts + [args.images])):
        sub = folder if count == args.images else make_folder(root, count)
        proc, wall, rss = run_measured(
            [*disn_command(), "reconstruct", str(sub), "-o", str(root / f"rss{count}"), *common]
        )
        rss_rows.append([count, f"{rss / 1024:.0f}", f"{wall:.1f}", "ok" if proc.returncode == 0 else "failed"])

    print(machine_line())
    print(
        f"Model: {short(model)}; {args.resolution} cells; OBJ output; inputs: {args.images} real images "
        "(examples and ../shared/data, repeated under new names)\n"
    )
    print(table(["mode", "images", "wall s", "images/min", "speed-up vs loop", "peak RSS MiB"], rows))
    rss_headers = ["images", "peak RSS MiB", "wall s", "status"]
    print("\n" + section("Folder mode peak RSS vs number of images", rss_headers, rss_rows))
    shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
