"""Generation (or resumption) of a procedural data set from :func:`models.shapes.make_shape`.

Shape ``<category>/<category>_<seed:05d>`` is fixed by (category, seed): its mesh by the shape
generator, its views and SDF samples by :func:`models.data.layout.shape_rng` of (category, seed,
regime), so a rerun or another machine writes the same files.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from models.data.layout import shape_rng, write_index, write_shape

# The native libraries a worker runs (OpenBLAS under numpy, libigl's SDF, OpenMP) each start a
# thread per core by default; with one worker per core that oversubscribes the CPUs.
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "IGL_NUM_THREADS")


@contextlib.contextmanager
def _worker_threads(threads: int):
    """Set the native libraries' thread counts for processes started inside the block (spawned
    workers read them when they load the libraries); the caller's own values come back after."""
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    os.environ.update({name: str(threads) for name in _THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _generate_one(job) -> tuple[str, str | None, float]:
    """(shape id, family variant or None when the shape was already there, seconds)."""
    root, category, seed, views, size_px, regime, scheme, aux = job
    from models.shapes import make_shape

    t0 = time.perf_counter()
    shape_id = f"{category}/{category}_{seed:05d}"
    shape_dir = Path(root) / shape_id
    if (shape_dir / "views.json").exists():
        return shape_id, None, 0.0
    mesh = make_shape(category, seed)
    write_shape(
        mesh, shape_dir, shape_rng("views", category, seed, regime), views, size_px, regime, scheme=scheme, aux=aux
    )
    return shape_id, mesh.metadata["variant"], time.perf_counter() - t0


def default_worker_threads(jobs: int) -> int:
    """Native-library threads per worker when ``jobs`` workers share this machine's cores."""
    return max(1, (os.cpu_count() or 1) // jobs)


def _run(work: list, jobs: int, worker_threads: int | None):
    """_generate_one over ``work`` in order: in this process for one job (its libraries keep
    their threads), else in ``jobs`` spawned workers with ``worker_threads`` threads each."""
    if jobs <= 1:
        yield from map(_generate_one, work)
        return
    if worker_threads is None:
        worker_threads = default_worker_threads(jobs)
    threads = _worker_threads(worker_threads) if worker_threads > 0 else contextlib.nullcontext()
    # spawned, not forked: a forked worker keeps the thread counts its parent's libraries read
    with threads, ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield from pool.map(_generate_one, work, chunksize=1)


def generate(
    out: Path,
    per_category: int,
    views: int,
    size_px: int,
    regime: str,
    seed: int,
    categories: list[str] | None = None,
    jobs: int = 2,
    scheme: str = "bands",
    aux: bool = True,
    worker_threads: int | None = None,
) -> dict:
    """Generate (or resume) a procedural data set; returns the dataset.json contents.

    ``worker_threads``: native-library threads per worker process (default: the cores shared
    out among the ``jobs`` workers, at least 1); ``0`` leaves each library's own default."""
    from rich.progress import Progress

    from models.shapes import CATEGORIES

    categories = list(categories or CATEGORIES)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob("*/.*.tmp*"):  # temp folders of a killed earlier run
        shutil.rmtree(stale, ignore_errors=True)
    work = [
        (str(out), c, seed + i, views, size_px, regime, scheme, aux) for i in range(per_category) for c in categories
    ]
    t0 = time.perf_counter()
    families = {}
    with Progress(transient=False) as progress:
        task = progress.add_task("shapes", total=len(work))
        for shape_id, variant, _seconds in _run(work, jobs, worker_threads):
            if variant is not None:
                families[shape_id] = variant
            progress.advance(task)
    seconds = time.perf_counter() - t0
    meta = {
        "source": "procedural",
        "seed": seed,
        "per_category": per_category,
        "views": views,
        "image_size": size_px,
        "regime": regime,
        "scheme": scheme,
        "categories": categories,
        "generation_seconds_last_run": round(seconds, 1),
    }
    return write_index(out, meta, families)
