"""Timing helpers shared by the benchmarks: interleaved repeats (so that a background load drifts
over all variants alike), medians, peak RSS of child processes, model locations."""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHIPPED_MODEL = REPO / "disn_cli" / "weights"
SLIM_RANDOM_MODEL = Path("/tmp/slim_random_model")


def interleaved(candidates: dict[str, Callable[[], object]], rounds: int, warmup: int = 1) -> dict[str, list[float]]:
    """Wall seconds of each candidate, run round-robin ``rounds`` times after ``warmup`` rounds."""
    for _ in range(warmup):
        for fn in candidates.values():
            fn()
    times: dict[str, list[float]] = {k: [] for k in candidates}
    for _ in range(rounds):
        for name, fn in candidates.items():
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
    return times


def median(values) -> float:
    return float(np.median(np.asarray(values, dtype=np.float64)))


def load_note() -> str:
    """One line for the table headers: the load average when the benchmark started."""
    one, five, _ = os.getloadavg()
    cores = os.cpu_count() or 1
    busy = " - BACKGROUND LOAD: numbers are contaminated" if one > 0.5 * cores else ""
    return f"load average {one:.1f} (1 min) / {five:.1f} (5 min) on {cores} cores{busy}"


def default_model() -> Path:
    """The model under test: the shipped weights when present, else the slim random-weight model."""
    if (SHIPPED_MODEL / "manifest.json").is_file():
        return SHIPPED_MODEL
    return SLIM_RANDOM_MODEL


def disn_command() -> list[str]:
    """How to start the CLI as a user does: the ``disn`` script when it is on PATH next to this
    Python, else ``python -m disn_cli``."""
    script = Path(sys.executable).with_name("disn")
    if script.is_file():
        return [str(script)]
    found = shutil.which("disn")
    if found:
        return [found]
    return [sys.executable, "-m", "disn_cli"]


def time_bin() -> str | None:
    return "/usr/bin/time" if Path("/usr/bin/time").is_file() else None


def run_measured(cmd: list[str], **kwargs) -> tuple[subprocess.CompletedProcess, float, int]:
    """Run a command; returns (completed process, wall seconds, peak RSS in KiB).

    Peak RSS is /usr/bin/time -v's when available (the command's own), else the growth of
    ``ru_maxrss`` over this process's waited-for children (exact when it is the largest so far).
    """
    tb = time_bin()
    env = kwargs.pop("env", None) or os.environ.copy()
    env.setdefault("PYTHONPATH", str(REPO))
    if tb:
        full = [tb, "-v", *cmd]
    else:
        full = cmd
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t = time.perf_counter()
    proc = subprocess.run(full, capture_output=True, text=True, env=env, **kwargs)
    wall = time.perf_counter() - t
    rss = 0
    if tb:
        for line in proc.stderr.splitlines():
            if "Maximum resident set size" in line:
                rss = int(line.rsplit(":", 1)[1])
        # /usr/bin/time appends its report to stderr: drop it for the caller
        proc.stderr = proc.stderr.split("\tCommand being timed:")[0]
    else:
        rss = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, before)
    return proc, wall, rss


SHARED_DATA = REPO.parent / "shared" / "data"


def bench_images(shared: bool = True, limit: int | None = None, extra_jpg: bool = False) -> list[Path]:
    """The benchmark inputs, in a fixed order: examples/*.png, *.jpg, then (when present)
    ../shared/data/shapenet_renderings/*/*.png and ../shared/data/photos/*/*.{png,jpg}
    (``extra_jpg``: also shapenet_renderings/*/*.jpg)."""
    found = sorted((REPO / "examples").glob("*.png")) + sorted((REPO / "examples").glob("*.jpg"))
    if shared and SHARED_DATA.is_dir():
        found += sorted(SHARED_DATA.glob("shapenet_renderings/*/*.png"))
        found += sorted(p for p in SHARED_DATA.glob("photos/*/*") if p.suffix.lower() in (".png", ".jpg"))
        if extra_jpg:
            found += sorted(SHARED_DATA.glob("shapenet_renderings/*/*.jpg"))
    return found[:limit] if limit else found


def short(path: Path) -> str:
    """A path relative to the repository or the shared data, for tables."""
    for root in (REPO, SHARED_DATA):
        try:
            return str(Path(path).resolve().relative_to(root.resolve()))
        except ValueError:
            pass
    return str(path)
