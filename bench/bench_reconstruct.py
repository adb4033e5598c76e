"""End to end: ``disn reconstruct`` as a process, median of several runs per image, at each
resolution, with the time split by stage (--json's stage_seconds) and the process overhead
(wall minus the in-process seconds: interpreter start, imports, model load and checks); then peak
RSS at larger resolutions.

Inputs: examples/*.png, *.jpg and, when present, ../shared/data/shapenet_renderings/*/*.png and
../shared/data/photos/*/*.{png,jpg}.  Model: --model (default: the shipped disn_cli/weights when
present, else /tmp/slim_random_model - random weights refine nearly the whole grid, so its
octree counts and times are a worst case, not the shipped behaviour).

    python bench/bench_reconstruct.py                       # 128 + 256, 3 runs, all inputs
    python bench/bench_reconstruct.py --quick               # 128, 1 run, 2 inputs, no memory table
    python bench/bench_reconstruct.py --memory 256 512 --memory-model /tmp/sphere_model
    python bench/bench_reconstruct.py --compare-model /tmp/model_v010   # vs a previous model
    python bench/bench_reconstruct.py --compare-extra="--precision int8"   # same model, int8 run
    python bench/bench_reconstruct.py --compare-command="NUMPY_MADVISE_HUGEPAGE=1 disn"
    python bench/bench_reconstruct.py --compare-command="PYTHONPATH=/tmp/old python -P -m disn_cli" \
        --compare-model /tmp/old/disn_cli/weights                     # against an older checkout

(``-P``, Python >= 3.11: without it ``python -m`` puts the working directory first on sys.path, and run from the
repository it imports the working tree's disn_cli, not /tmp/old's.)
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, section  # noqa: E402
from bench.timing import (  # noqa: E402
    bench_images,
    default_model,
    disn_command,
    run_measured,
    short,
    time_bin,
)

STAGES = ("load", "preprocess", "pose", "encoder", "octree", "marching_cubes", "cleanup", "colors", "write")


def reconstruct_once(
    image: Path,
    out: Path,
    model: Path,
    resolution: int,
    fmt: str,
    extra: list[str],
    command: list[str] | None = None,
    env: dict[str, str] | None = None,
):
    """One ``reconstruct`` process: (JSON record or None, wall s, peak RSS KiB, error or None).
    ``command``: the launcher (default :func:`disn_command`); ``env``: variables added to ours."""
    cmd = [
        *(command or disn_command()),
        "reconstruct",
        str(image),
        "-o",
        str(out),
        "--force",
        "--json",
        "-q",
        "--resolution",
        str(resolution),
        "--model",
        str(model),
        *extra,
    ]
    proc, wall, rss = run_measured(cmd, env={**os.environ, **env} if env else None)
    if proc.returncode != 0:
        return (
            None,
            wall,
            rss,
            proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}",
        )
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    return rec, wall, rss, None


def in_process_overhead(model: Path) -> dict:
    """Seconds of the pieces of the process overhead, measured in fresh interpreters."""
    import subprocess

    code = (
        "import time; t0 = time.perf_counter(); import disn_cli.app, disn_cli.pipeline; t1 = time.perf_counter(); "
        f"from disn_cli.runtime import Model; m = Model({str(model)!r}); t2 = time.perf_counter(); "
        "print(t1 - t0, t2 - t1)"
    )
    imports, loads, starts = [], [], []
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        starts.append(time.perf_counter() - t)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
        imports.append(float(out[0]))
        loads.append(float(out[1]))
    return {
        "interpreter start": float(np.median(starts)),
        "imports": float(np.median(imports)),
        "model load + sha256 + sessions": float(np.median(loads)),
    }


PER_INPUT_HEADERS = [
    "cells",
    "input",
    "wall s",
    "process overhead s",
    "octree s",
    "evaluations",
    "fewer than dense",
    "faces",
    "peak RSS MiB",
]
COMPARED_HEADERS = [
    "cells",
    "input",
    "wall s",
    "compare-model wall s",
    "speed-up",
    "evaluations",
    "compare-model evaluations",
]
MEMORY_HEADERS = ["model", "input", "cells", "peak RSS MiB", "wall s", "evaluations", "faces"]


def _arguments(argv):
    p = make_parser(__doc__)
    p.add_argument("--model", type=Path, default=None)
    p.add_argument("--resolutions", type=int, nargs="+", default=[128, 256])
    p.add_argument("--runs", type=int, default=3, help="runs per image and resolution (median)")
    p.add_argument("--max-images", type=int, default=0, help="0: all inputs")
    p.add_argument("--format", default="ply")
    p.add_argument("--memory", type=int, nargs="*", default=[256, 512], help="resolutions for the peak-RSS table")
    p.add_argument("--memory-model", type=Path, default=None, help="model for the peak-RSS table (default: --model)")
    p.add_argument(
        "--compare-model",
        type=Path,
        default=None,
        help="another model (e.g. the previous release) run interleaved with --model, "
        "run for run, so that the machine's drift hits both alike",
    )
    p.add_argument(
        "--compare-extra",
        default=None,
        help="reconstruct flags of the interleaved comparison runs (one string, e.g. "
        "--compare-extra='--precision int8'); without --compare-model they run "
        "the same model",
    )
    p.add_argument(
        "--compare-command",
        default=None,
        help="launcher of the interleaved comparison runs (one string; leading NAME=VALUE "
        "words set environment variables), e.g. --compare-command='NUMPY_MADVISE_HUGEPAGE=1 "
        "disn' or 'PYTHONPATH=/tmp/old python -P -m disn_cli' (-P: else the working "
        "directory's disn_cli wins); without --compare-model they "
        "run the same model",
    )
    p.add_argument("--extra", nargs=argparse.REMAINDER, default=[], help="more reconstruct flags (last)")
    p.add_argument("--quick", action="store_true")
    args = p.parse_args(argv)
    if args.quick:
        args.resolutions, args.runs, args.max_images, args.memory = [128], 1, 2, []
    return args


def _comparison(args, model: Path) -> tuple[list[str], dict[str, str], list[str] | None]:
    """(flags, environment, launcher) of the interleaved comparison runs; sets
    ``args.compare_model`` to the model itself when only the flags or the launcher differ."""
    compare_extra = shlex.split(args.compare_extra) if args.compare_extra is not None else args.extra
    compare_env, compare_command = {}, None
    if args.compare_command is not None:
        words = shlex.split(args.compare_command)
        while words and "=" in words[0] and not words[0].startswith("="):
            name, value = words.pop(0).split("=", 1)
            compare_env[name] = value
        compare_command = words or None
    if (args.compare_extra is not None or args.compare_command is not None) and args.compare_model is None:
        args.compare_model = model
    return compare_extra, compare_env, compare_command


def _measure(args, model: Path, image: Path, res: int, tmp: Path, comparison) -> tuple[list, dict | None, list | None]:
    """``args.runs`` runs of one input (each followed by a comparison run when asked): (its
    per-input row, its stage row or None when it failed, its comparison row or None)."""
    walls, recs, rss_all, error = [], [], [], None
    other_walls, other_rec = [], None
    for _ in range(args.runs):
        rec, wall, rss, error = reconstruct_once(image, tmp / f"out.{args.format}", model, res, args.format, args.extra)
        if rec is None:
            break
        walls.append(wall)
        recs.append(rec)
        rss_all.append(rss)
        if args.compare_model is not None:
            compare_extra, compare_env, compare_command = comparison
            other_rec, other_wall, _, _ = reconstruct_once(
                image,
                tmp / f"other.{args.format}",
                args.compare_model,
                res,
                args.format,
                compare_extra,
                compare_command,
                compare_env,
            )
            if other_rec is not None:
                other_walls.append(other_wall)
    compared = None
    if recs and other_walls:
        mine, theirs = float(np.median(walls)), float(np.median(other_walls))
        evaluations = (recs[0]["evaluations"], other_rec["evaluations"])
        compared = [res, short(image), f"{mine:.2f}", f"{theirs:.2f}", f"{theirs / mine:.2f}x", *evaluations]
    if not recs:
        return [res, short(image), "failed", error, "", "", "", ""], None, compared
    k = int(np.argsort(walls)[len(walls) // 2])  # the median run, stages from that run
    rec = recs[k]
    wall = walls[k]
    stages = rec["stage_seconds"]
    overhead = wall - rec["seconds"]
    row = {"wall": wall, "overhead": overhead, **{s: stages.get(s, 0.0) for s in STAGES}}
    for key, v in stages.items():
        if key.startswith("octree_level_"):
            row[key] = v
    per_image = [
        res,
        short(image),
        f"{wall:.2f}",
        f"{overhead:.2f}",
        f"{stages.get('octree', 0):.2f}",
        rec["evaluations"],
        f"{rec['dense_evaluations'] / rec['evaluations']:.1f}x",
        rec["faces"],
        f"{max(rss_all) / 1024:.0f}",
    ]
    print(f"  done: {res} {short(image)} {wall:.2f}s", file=sys.stderr)
    return per_image, row, compared


def _stage_section(per_res: dict[int, list[dict]]) -> str:
    rows = []
    level_keys = sorted(
        {k for rs in per_res.values() for r in rs for k in r if k.startswith("octree_level_")},
        key=lambda k: int(k.rsplit("_", 1)[1]),
    )
    for res, rs in per_res.items():
        med = {k: float(np.median([r.get(k, 0.0) for r in rs])) for k in ("wall", "overhead", *STAGES, *level_keys)}
        levels = " / ".join(f"{med[k]:.2f}" for k in level_keys if any(k in r for r in rs))
        rows.append([res, len(rs), med["wall"], med["overhead"], *[med[s] for s in STAGES], levels])
    headers = ["cells", "inputs", "wall", "process overhead", *STAGES, "octree levels (coarse to fine)"]
    return section("Median over inputs, by stage (seconds)", headers, rows)


def _memory_section(args, model: Path, image: Path, tmp: Path) -> str:
    mem_model = args.memory_model or model
    rows = []
    for res in args.memory:
        rec, wall, rss, error = reconstruct_once(
            image, tmp / f"mem.{args.format}", mem_model, res, args.format, args.extra
        )
        rows.append(
            [
                short(mem_model),
                short(image),
                res,
                f"{rss / 1024:.0f}" if rss else "?",
                f"{wall:.1f}",
                rec["evaluations"] if rec else error,
                rec["faces"] if rec else "",
            ]
        )
    how = "/usr/bin/time -v" if time_bin() else "ru_maxrss of the children"
    return section(f"Peak RSS ({how})", MEMORY_HEADERS, rows)


def main(argv=None) -> int:
    args = _arguments(argv)
    model = args.model or default_model()
    comparison = _comparison(args, model)
    images = bench_images(limit=args.max_images or None)
    tmp = Path(tempfile.mkdtemp(prefix="disn_bench_reconstruct_"))

    per_image, per_res, compared = [], {}, []
    for res in args.resolutions:
        for image in images:
            row, stages, other = _measure(args, model, image, res, tmp, comparison)
            per_image.append(row)
            if stages is not None:
                per_res.setdefault(res, []).append(stages)
            if other is not None:
                compared.append(other)

    launcher = " ".join(Path(c).name for c in disn_command())
    print(machine_line())
    print(
        f"Model: {short(model)}; command: {launcher} reconstruct IMAGE -o out.{args.format} "
        f"--json -q --resolution R {' '.join(args.extra)}; median of {args.runs} runs\n"
    )
    print(section("Per input", PER_INPUT_HEADERS, per_image))
    print(_stage_section(per_res))
    if compared:
        compare_extra = comparison[0]
        against = short(args.compare_model) + (f" {' '.join(compare_extra)}" if compare_extra != args.extra else "")
        if args.compare_command is not None:
            against += f" run as `{args.compare_command}`"
        title = f"{short(model)} {' '.join(args.extra)} against {against} (interleaved runs, medians)"
        print(section(title, COMPARED_HEADERS, compared))
    overhead = [[k, v] for k, v in in_process_overhead(model).items()]
    print(section("Process overhead, measured apart (fresh interpreters, median of 3)", ["piece", "seconds"], overhead))
    if args.memory:
        print(_memory_section(args, model, images[0], tmp))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
