"""Generation (or resumption) of a procedural data set from :func:`models.shapes.make_shape`.

Shape ``<category>/<category>_<seed:05d>`` is fixed by (category, seed): its mesh by the shape
generator, its views and SDF samples by :func:`models.data.layout.shape_rng` of (category, seed,
regime), so a rerun or another machine writes the same files.
"""

from __future__ import annotations

import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from models.data.layout import shape_rng, write_index, write_shape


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
) -> dict:
    """Generate (or resume) a procedural data set; returns the dataset.json contents."""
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
    with Progress(transient=False) as progress, ProcessPoolExecutor(jobs) as pool:
        task = progress.add_task("shapes", total=len(work))
        for shape_id, variant, _seconds in pool.map(_generate_one, work, chunksize=1):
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
