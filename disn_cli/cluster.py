"""``disn batch``: reconstruct many images on a Ray cluster (a local one or one you operate);
docs/AT_SCALE.md.  Not to be confused with :mod:`disn_cli.batch`, the folder runner and worker
pool of ``disn reconstruct --jobs N`` on one machine.

The driver (the ``disn batch`` process) expands the inputs into jobs, starts or joins Ray, and
hands the jobs to reconstruction actors, at most ``--in-flight`` per actor, so that memory stays
flat however many inputs there are.  Each actor reads its inputs and writes its meshes itself and
returns only the row of the results table (``results.jsonl`` and ``results.parquet`` beside the
meshes).  The modules:

- this one: the command (its options and the checks made before anything starts) and
  :func:`register`, which adds it to the ``disn`` app;
- :mod:`disn_cli.cluster_run`: one run (output folder, lock, skip / force, signals, summary);
- :mod:`disn_cli.cluster_plan`: inputs (files, folders, list files, URIs) -> jobs;
- :mod:`disn_cli.cluster_scheduler`: Ray start-up, backpressure, retries, replaced actors;
- :mod:`disn_cli.cluster_worker`: the actor class ``BatchWorker``;
- :mod:`disn_cli.cluster_table`: the rows and the results table;
- :mod:`disn_cli.cluster_progress`: progress, error and summary lines on stderr;
- :mod:`disn_cli.cluster_storage`: local paths and fsspec URIs.

Every ``disn`` command imports this module (app.py registers the command), so it imports only
typer here; the others, and Ray, fsspec and numpy with them, load when ``disn batch`` runs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from disn_cli import cli_options as opt
from disn_cli.errors import UsageError

MESH_FORMATS = ("obj", "ply", "glb", "stl", "off")


def batch(
    inputs: Annotated[
        list[str],
        typer.Argument(
            metavar="INPUT...", help="Image files, folders (recursive), list files (.txt .csv .parquet) or URIs."
        ),
    ],
    output: Annotated[
        str,
        typer.Option(
            "--output", "-o", help="Output folder or URI (file://, s3://, gs://...); results.jsonl goes there too."
        ),
    ],
    format: Annotated[str, typer.Option("--format", "-f", help="Mesh format: obj, ply, glb, stl, off.")] = "obj",
    ray_address: Annotated[
        str | None,
        typer.Option(
            "--ray-address",
            help="Join this Ray cluster (auto, ray://host:10001, host:port); default: start a local Ray.",
        ),
    ] = None,
    num_cpus: Annotated[int | None, typer.Option(help="CPUs of the local Ray (default: this machine's).")] = None,
    cpus_per_actor: Annotated[int, typer.Option(help="CPU slot of one worker (its onnxruntime threads).")] = 1,
    actors: Annotated[
        int | None, typer.Option(help="Workers (default: the cluster's CPUs / --cpus-per-actor).")
    ] = None,
    in_flight: Annotated[int, typer.Option(help="Images queued per worker at most (backpressure).")] = 2,
    max_attempts: Annotated[int, typer.Option(help="Attempts per input; the same error twice ends them earlier.")] = 3,
    column: Annotated[
        str | None, typer.Option(help="Column of a CSV/Parquet list file (default: input, path, uri...).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing outputs.")] = False,
    skip_existing: Annotated[
        bool, typer.Option("--skip-existing", help="Skip inputs whose mesh exists (resume an interrupted run).")
    ] = False,
    resolution: opt.Resolution = opt.RESOLUTION,
    base_resolution: opt.BaseResolution = None,
    batch_points: opt.BatchPoints = opt.BATCH_POINTS,
    level: opt.Level = opt.LEVEL,
    dense: opt.Dense = False,
    octree_bound: opt.OctreeBound = opt.OCTREE_BOUND,
    foreground_ratio: opt.ForegroundRatio = opt.FOREGROUND_RATIO,
    keep_framing: opt.KeepFraming = False,
    color: opt.Color = True,
    min_part_ratio: opt.MinPartRatio = opt.MIN_PART_RATIO,
    faces: opt.Faces = None,
    scale: opt.Scale = opt.SCALE,
    precision: opt.Precision = opt.PRECISION,
    spin: opt.Spin = True,
    model_dir: Annotated[
        Path | None,
        typer.Option("--model", help="Model folder, at the same path on every node (default: the shipped model)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print each row of the results table to stdout.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress or summary on stderr.")] = False,
    debug: opt.Debug = False,
):
    """Reconstruct many images on Ray workers: disn batch photos/ -o meshes/ [--ray-address auto]"""
    from disn_cli.cluster_run import run_batch

    fmt = format.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise UsageError(f"--format {fmt}: unknown; choose from glb, obj, off, ply, stl")
    _check_counts(cpus_per_actor, in_flight, max_attempts, actors, num_cpus)
    if ray_address is not None and num_cpus is not None:
        raise UsageError("--num-cpus sizes a local Ray; a cluster at --ray-address has its own")
    if force and skip_existing:
        raise UsageError("--force and --skip-existing contradict each other: overwrite, or skip what exists")
    if str(output) == "-":
        raise UsageError("-o -: disn batch writes into a folder or URI prefix, never to stdout")
    options = opt.reconstruction_options(
        resolution=resolution,
        base_resolution=base_resolution,
        batch_points=batch_points,
        level=level,
        dense=dense,
        octree_bound=octree_bound,
        foreground_ratio=foreground_ratio,
        keep_framing=keep_framing,
        color=color,
        min_part_ratio=min_part_ratio,
        faces=faces,
        scale=scale,
    )
    model_path, manifest = _checked_model(model_dir, precision)
    code = run_batch(
        inputs=inputs,
        output=output,
        fmt=fmt,
        column=column,
        worker_settings=_worker_settings(
            model_path, cpus_per_actor, precision, spin, options, fmt, force, skip_existing
        ),
        model_version=manifest.get("model_version"),
        ray_address=ray_address,
        num_cpus=num_cpus,
        actors=actors,
        cpus_per_actor=cpus_per_actor,
        in_flight=in_flight,
        max_attempts=max_attempts,
        force=force,
        skip_existing=skip_existing,
        as_json=as_json,
        quiet=quiet,
    )
    if code:
        raise typer.Exit(code)


def _check_counts(
    cpus_per_actor: int, in_flight: int, max_attempts: int, actors: int | None, num_cpus: int | None
) -> None:
    for flag, value, lowest in (
        ("--cpus-per-actor", cpus_per_actor, 1),
        ("--in-flight", in_flight, 1),
        ("--max-attempts", max_attempts, 1),
        ("--actors", actors, 1),
        ("--num-cpus", num_cpus, 1),
    ):
        if value is not None and value < lowest:
            raise UsageError(f"{flag} {value}: must be at least {lowest}")


def _checked_model(model_dir: Path | None, precision: str):
    """(model folder, its manifest), checked here once, before any worker starts."""
    from disn_cli.runtime import DEFAULT_MODEL_DIR, available_precisions, read_manifest

    model_path = Path(os.path.abspath(model_dir)) if model_dir is not None else DEFAULT_MODEL_DIR
    manifest = read_manifest(model_path)
    if precision not in available_precisions(manifest):
        raise UsageError(f"--precision {precision}: {model_path} has no {precision} point part")
    return model_path, manifest


def _worker_settings(
    model_path: Path,
    cpus_per_actor: int,
    precision: str,
    spin: bool,
    options,
    fmt: str,
    force: bool,
    skip_existing: bool,
) -> dict:
    """The arguments of :class:`disn_cli.cluster_worker.BatchWorker` (plain values: they travel
    to every actor)."""
    import dataclasses

    return {
        "model_dir": str(model_path),
        "threads": cpus_per_actor,
        "precision": precision,
        "spin": spin,
        "options": dataclasses.asdict(options),
        "fmt": fmt,
        "force": force,
        "skip_existing": skip_existing,
    }


def register(app: typer.Typer) -> None:
    """Add the ``batch`` command to the ``disn`` app."""
    app.command("batch")(batch)
