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

import typer

from disn_cli.errors import UsageError

MESH_FORMATS = ("obj", "ply", "glb", "stl", "off")


def batch(
    inputs: list[str] = typer.Argument(
        ..., metavar="INPUT...", help="Image files, folders (recursive), list files (.txt .csv .parquet) or URIs."
    ),
    output: str = typer.Option(
        ..., "--output", "-o", help="Output folder or URI (file://, s3://, gs://...); results.jsonl goes there too."
    ),
    format: str = typer.Option("obj", "--format", "-f", help="Mesh format: obj, ply, glb, stl, off."),
    ray_address: str | None = typer.Option(
        None,
        "--ray-address",
        help="Join this Ray cluster (auto, ray://host:10001, host:port); default: start a local Ray.",
    ),
    num_cpus: int | None = typer.Option(None, help="CPUs of the local Ray (default: this machine's)."),
    cpus_per_actor: int = typer.Option(1, help="CPU slot of one worker (its onnxruntime threads)."),
    actors: int | None = typer.Option(None, help="Workers (default: the cluster's CPUs / --cpus-per-actor)."),
    in_flight: int = typer.Option(2, help="Images queued per worker at most (backpressure)."),
    max_attempts: int = typer.Option(3, help="Attempts per input; the same error twice ends them earlier."),
    column: str | None = typer.Option(None, help="Column of a CSV/Parquet list file (default: input, path, uri...)."),
    force: bool = typer.Option(False, "--force", help="Overwrite existing outputs."),
    skip_existing: bool = typer.Option(
        False, "--skip-existing", help="Skip inputs whose mesh exists (resume an interrupted run)."
    ),
    resolution: int = typer.Option(256, help="Cells per axis of the final grid."),
    base_resolution: int | None = typer.Option(None, help="Cells per axis of the coarsest octree level."),
    batch_points: int = typer.Option(8192, help="Points per SDF network call."),
    level: float = typer.Option(0.0, help="Iso value of the surface (object units; >0 thickens)."),
    dense: bool = typer.Option(False, "--dense", help="Evaluate the full grid instead of the octree."),
    octree_bound: str = typer.Option("local", "--octree-bound", help="Octree refinement: 'local' or 'lipschitz'."),
    foreground_ratio: float = typer.Option(0.8, help="Object size in the model image (longer side / image side)."),
    keep_framing: bool = typer.Option(False, "--keep-framing", help="Do not re-crop the object."),
    color: bool = typer.Option(True, "--color/--no-color", help="Vertex colours projected from the image."),
    min_part_ratio: float = typer.Option(0.0, help="Drop parts smaller than this x the largest."),
    faces: int | None = typer.Option(None, help="Simplify to about this many faces."),
    scale: float = typer.Option(1.0, help="Scale the mesh (object units: unit sphere)."),
    precision: str = typer.Option("fp32", help="SDF network precision: fp32 or int8."),
    spin: bool = typer.Option(True, "--spin/--no-spin", help="Idle onnxruntime threads busy-wait (--no-spin: sleep)."),
    model_dir: Path | None = typer.Option(
        None, "--model", help="Model folder, at the same path on every node (default: the shipped model)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print each row of the results table to stdout."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or summary on stderr."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
):
    """Reconstruct many images on Ray workers: disn batch photos/ -o meshes/ [--ray-address auto]"""
    from disn_cli.cluster_run import run_batch
    from disn_cli.pipeline import Options

    fmt = format.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise UsageError(f"--format {fmt}: unknown; choose from glb, obj, off, ply, stl")
    _check_counts(cpus_per_actor, in_flight, max_attempts, actors, num_cpus)
    if ray_address is not None and num_cpus is not None:
        raise UsageError("--num-cpus sizes a local Ray; a cluster at --ray-address has its own")
    options = Options(
        resolution=resolution,
        base_resolution=base_resolution,
        batch_points=batch_points,
        level=level,
        dense=dense,
        octree_bound=octree_bound,
        foreground_ratio=None if keep_framing else foreground_ratio,
        color=color,
        min_component_ratio=min_part_ratio,
        faces=faces,
        scale=scale,
    )
    options.validate()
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
