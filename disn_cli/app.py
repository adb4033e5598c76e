"""The ``disn`` command line (typer + rich).  Commands stay thin: the work is in pipeline.py,
runtime.py, image.py, octree.py, mesh.py and metrics.py.

Exit codes: 0 ok; 1 internal error or some inputs of a folder run failed; 2 bad usage;
3 bad input; 4 output problem; 5 model problem; 6 no surface; 130 interrupted (SIGINT);
143 terminated (SIGTERM).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import typer

from disn_cli import __version__
from disn_cli.errors import DisnError, InputError, OutputError, UsageError

EXIT_SOME_FAILED = 1
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Reconstruct a 3D mesh from a single image (DISN), offline on the CPU.",
)


class Interrupted(Exception):
    def __init__(self, code: int):
        self.code = code


def _version(value: bool):
    if value:
        typer.echo(f"disn {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", "-V", callback=_version, is_eager=True, help="Print the version and exit."
    ),
):
    """Reconstruct a 3D mesh from a single image (DISN), offline on the CPU."""


# --- helpers ---------------------------------------------------------------------------------


def _stderr_console(quiet: bool):
    from rich.console import Console

    return Console(stderr=True, quiet=quiet, highlight=False)


def _one_line(message: str) -> str:
    """The message with control characters escaped (a file name may hold a newline)."""
    if not any(ord(c) < 32 or ord(c) == 127 for c in message):
        return message
    return "".join(c.encode("unicode_escape").decode("ascii") if ord(c) < 32 or ord(c) == 127 else c for c in message)


def _error_line(message: str) -> None:
    sys.stderr.write(f"disn: error: {_one_line(message)}\n")
    sys.stderr.flush()


def _load_model(model_dir: Path | None, threads: int, provider: str, precision: str = "fp32", spin: bool = True):
    from disn_cli.runtime import Model

    return Model(model_dir, threads=threads, provider=provider, precision=precision, spinning=spin)


@dataclass
class Job:
    """One input and where its mesh goes."""

    source: object  # Path or bytes (stdin)
    name: str  # shown in messages
    output: Path | None  # None: stdout
    relative: str  # for the summary


_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".bmp", ".tif", ".tiff", ".gif")


def _expand_inputs(inputs: list[str]) -> tuple[list[tuple[object, str, str]], bool]:
    """Inputs -> [(source, display name, relative output stem)], folder_mode_hint.

    Folders are walked recursively (symlinked folders are not followed, so loops cannot hang
    the walk); their images are recognised by content.  Relative stems mirror the folder tree
    and never contain '..' or an absolute part.
    """
    from disn_cli.image import is_image_file

    items = []
    saw_folder = False
    for raw in inputs:
        if raw == "-":
            data = sys.stdin.buffer.read()
            items.append((data, "<stdin>", "stdin"))
            continue
        path = Path(raw)
        if path.is_dir():
            saw_folder = True
            found = []
            for root, dirs, files in os.walk(path, followlinks=False):
                dirs.sort()
                for f in sorted(files):
                    p = Path(root) / f
                    # by content; an entry named like an image that is not one (text, a FIFO, a
                    # dangling or looping symlink, a file deleted since) is kept so that its
                    # failure is reported instead of silently skipped
                    if is_image_file(p) or (p.suffix.lower() in _IMAGE_SUFFIXES and not p.is_dir()):
                        found.append(p)
            if not found:
                raise InputError(f"{path}: folder holds no image files")
            for p in found:
                rel = p.relative_to(path).with_suffix("")
                items.append((p, str(p), rel.as_posix()))
        else:
            items.append((path, str(path), Path(path.name).stem or "mesh"))
    return items, saw_folder


def _plan_jobs(inputs: list[str], output: str, fmt: str | None) -> tuple[list[Job], str, bool]:
    """Decide single-file / folder / stdout mode; returns (jobs, format, folder_mode)."""
    from disn_cli.mesh import EXPORTERS, format_from_path

    if fmt is not None:
        fmt = fmt.lower().lstrip(".")
        if fmt not in EXPORTERS:
            raise UsageError(f"--format {fmt}: unknown; choose from {', '.join(sorted(EXPORTERS))}")
    items, saw_folder = _expand_inputs(inputs)
    if output == "-":
        if fmt is None:
            raise UsageError("-o -: writing to stdout needs --format (obj, ply, glb, stl, off)")
        if len(items) != 1:
            raise UsageError("-o -: stdout takes exactly one input")
        return [Job(items[0][0], items[0][1], None, items[0][2])], fmt, False
    out = Path(output)
    folder_mode = saw_folder or len(items) > 1 or out.is_dir() or output.endswith(("/", os.sep))
    if not folder_mode:
        file_fmt = format_from_path(out)
        if fmt is not None and fmt != file_fmt:
            raise UsageError(f"--format {fmt} contradicts the extension of {out}")
        return [Job(items[0][0], items[0][1], out, items[0][2])], file_fmt, False
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder; several inputs need an output folder")
    fmt = fmt or "obj"
    jobs, seen = [], set()
    for source, name, rel in items:
        target = out / f"{rel}.{fmt}"
        # names come from relative paths inside the input folders or from base names, so they
        # stay inside the output folder; check anyway (defence in depth).  Only the folder is
        # resolved: an existing output that is a symlink is replaced itself, never written
        # through (mesh.write_mesh_atomic renames over the link).
        folder = target.parent.resolve()
        if folder != out.resolve() and out.resolve() not in folder.parents:
            raise OutputError(f"{name}: output name would escape {out}")
        stem, n = rel, 0
        while target in seen:  # same stem twice (a.png + a.jpg, or x.png from two folders)
            n += 1
            stem = f"{rel}_{n}"
            target = out / f"{stem}.{fmt}"
        seen.add(target)
        jobs.append(Job(source, name, target, stem))
    return jobs, fmt, True


def _progress_cb(progress, task):
    if progress is None:
        return None

    def cb(level_index, levels, done, total):
        progress.update(task, description=f"level {level_index + 1}/{levels}", completed=done, total=total)

    return cb


def _install_signal_handlers():
    def handler(signum, frame):
        raise Interrupted(EXIT_SIGTERM if signum == signal.SIGTERM else EXIT_SIGINT)

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


# --- worker side (used in-process and by --jobs worker processes) -----------------------------

_WORKER = {}


def _worker_sigterm(signum, frame):
    if _WORKER.get("busy"):
        raise Interrupted(EXIT_SIGTERM)  # unwinds the job: its temporary file is removed
    os._exit(EXIT_SIGTERM)  # idle: nothing to clean up


def _worker_init(model_dir, threads, provider, precision, spin, options_dict):
    from disn_cli.pipeline import Options

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles interrupts
    signal.signal(signal.SIGTERM, _worker_sigterm)  # how the parent stops a run
    _WORKER["model"] = _load_model(model_dir, threads, provider, precision, spin)
    _WORKER["options"] = Options(**options_dict)


def _process(
    job: Job,
    fmt: str,
    force: bool,
    save_input: Path | None,
    preview: Path | None,
    model=None,
    options=None,
    progress_cb=None,
) -> dict:
    """Reconstruct one job and write its mesh; returns the JSON record (raises DisnError)."""
    from disn_cli import mesh as mesh_mod
    from disn_cli import pipeline

    model = model or _WORKER["model"]
    options = options or _WORKER["options"]
    t0 = time.perf_counter()
    if job.output is not None and job.output.exists() and not force:
        raise OutputError(f"{job.output}: already exists; pass --force to overwrite (or --skip-existing)")
    result = pipeline.reconstruct(model, job.source, job.name, options, progress_cb)
    t = time.perf_counter()
    if job.output is not None:  # before any side file, so that a bad output path writes nothing
        try:
            job.output.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise OutputError(f"{job.output}: {job.output.parent} is not a folder") from None
        except OSError as exc:
            raise mesh_mod._output_error(job.output, exc) from None
    if save_input is not None:
        from disn_cli.image import save_image

        save_image(result.prepared.model_rgb, save_input)
    if preview is not None:
        from disn_cli.preview import write_preview

        write_preview(result, preview)
        result.seconds["preview"] = time.perf_counter() - t
        t = time.perf_counter()
    written = 0
    if job.output is not None:
        written = mesh_mod.write_mesh_atomic(result.mesh, job.output, fmt, force=force)
    else:
        data = mesh_mod.mesh_bytes(result.mesh, fmt)
        try:
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:  # e.g. > /dev/full: a clear error, and no second one at exit
            _discard_stdout()
            raise OutputError(f"<stdout>: cannot write the mesh ({exc.strerror or exc})") from None
        written = len(data)
    result.seconds["write"] = time.perf_counter() - t
    return {
        "input": job.name,
        "output": str(job.output) if job.output else "-",
        "status": "done",
        "seconds": round(time.perf_counter() - t0, 4),
        "stage_seconds": {k: round(v, 4) for k, v in result.seconds.items()},
        "evaluations": result.evaluations,
        "dense_evaluations": result.dense_evaluations,
        "precision": model.precision,
        "vertices": result.mesh.n_vertices,
        "faces": result.mesh.n_faces,
        "bytes": written,
        "camera": result.camera_json(),
    }


def _discard_stdout() -> None:
    """Point fd 1 at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def _process_in_worker(job, fmt, force, save_input=None, preview=None):
    try:
        _WORKER["busy"] = True
        return _process(job, fmt, force, save_input, preview)
    except DisnError as exc:
        return {
            "input": job.name,
            "output": str(job.output),
            "status": "failed",
            "error": str(exc),
            "exit_code": exc.exit_code,
        }
    except Interrupted:  # stopped by the parent: leave instead of taking the next job
        os._exit(EXIT_SIGTERM)
    finally:
        _WORKER["busy"] = False


def _stop_workers(pool) -> None:
    """SIGTERM the pool's worker processes (each removes its temporary file and exits)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except (OSError, AttributeError, ValueError):
            pass


# --- commands ----------------------------------------------------------------------------------


@app.command()
def reconstruct(
    inputs: list[str] = typer.Argument(
        ..., metavar="INPUT...", help="Image files, folders (recursive), or - for stdin."
    ),
    output: str = typer.Option(
        ..., "--output", "-o", help="Mesh file (.obj .ply .glb .stl .off), a folder, or - for stdout."
    ),
    format: str | None = typer.Option(
        None, "--format", "-f", help="Mesh format for folders and stdout: obj, ply, glb, stl, off."
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite existing outputs."),
    skip_existing: bool = typer.Option(
        False, "--skip-existing", help="In folder runs, skip inputs whose output exists."
    ),
    resolution: int = typer.Option(256, help="Cells per axis of the final grid."),
    base_resolution: int | None = typer.Option(
        None,
        help="Cells per axis of the coarsest octree level (default: 16; 8 to --resolution, 4 with "
        "--octree-bound lipschitz).",
    ),
    batch_points: int = typer.Option(8192, help="Points per SDF network call (8192: fastest measured, least memory)."),
    level: float = typer.Option(0.0, help="Iso value of the surface (object units; >0 thickens)."),
    dense: bool = typer.Option(False, "--dense", help="Evaluate the full grid instead of the octree (for comparison)."),
    octree_bound: str = typer.Option(
        "local",
        "--octree-bound",
        help="Octree refinement: 'local' (slope measured per cell; fastest) or 'lipschitz' "
        "(provably the dense mesh for fields with slope <= 1.5).",
    ),
    mask: Path | None = typer.Option(None, help="Foreground mask image (white = object)."),
    camera_file: Path | None = typer.Option(
        None, "--camera", help="Known camera: JSON {K, RT} or a 3D-R2N2 metadata row."
    ),
    foreground_ratio: float = typer.Option(0.8, help="Object size in the model image (longer side / image side)."),
    keep_framing: bool = typer.Option(
        False, "--keep-framing", help="Do not re-crop the object (renders with known framing)."
    ),
    color: bool = typer.Option(True, "--color/--no-color", help="Vertex colours projected from the image."),
    min_part_ratio: float = typer.Option(
        0.0, help="Drop parts smaller than this x the largest (official DISN post-processing: 0.3)."
    ),
    faces: int | None = typer.Option(None, help="Simplify to about this many faces."),
    scale: float = typer.Option(1.0, help="Scale the mesh (object units: unit sphere)."),
    save_input: Path | None = typer.Option(None, help="Save the model's input image (PNG; a folder in folder runs)."),
    preview: Path | None = typer.Option(
        None, help="Save a picture of the mesh beside the input (PNG; a folder in folder runs)."
    ),
    views: list[str] | None = typer.Option(
        None, "--views", help="Multi-view: more images of the same object (needs a multi-view model)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON line per input to stdout."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or summary on stderr."),
    threads: int = typer.Option(0, help="onnxruntime intra-op threads (0: all cores)."),
    provider: str = typer.Option("cpu", help="onnxruntime execution provider: cpu, cuda, coreml, dml."),
    precision: str = typer.Option(
        "fp32",
        help="SDF network precision: fp32 (the reference) or int8 (faster "
        "octree, mesh within quantisation error; docs/PERFORMANCE.md).",
    ),
    spin: bool = typer.Option(
        True,
        "--spin/--no-spin",
        help="Idle onnxruntime threads busy-wait for the next call (fastest alone); --no-spin "
        "when other programs compete for the cores.",
    ),
    jobs: int = typer.Option(1, help="Folder runs: images processed in parallel (processes)."),
    model_dir: Path | None = typer.Option(None, "--model", help="Model folder (default: the shipped model)."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
):
    """Reconstruct meshes from images: disn reconstruct chair.png -o chair.obj"""
    from disn_cli.pipeline import Options

    if as_json and output == "-":
        raise UsageError("--json prints to stdout, which -o - already uses for the mesh")
    if jobs < 1:
        raise UsageError(f"--jobs {jobs}: must be at least 1")
    options = Options(
        resolution=resolution,
        base_resolution=base_resolution,
        batch_points=batch_points,
        level=level,
        dense=dense,
        octree_bound=octree_bound,
        foreground_ratio=None if keep_framing else foreground_ratio,
        mask_path=mask,
        camera_path=camera_file,
        color=color,
        min_component_ratio=min_part_ratio,
        faces=faces,
        scale=scale,
    )
    options.validate()
    for p, flag in ((mask, "--mask"), (camera_file, "--camera")):
        if p is not None and not p.is_file():
            raise InputError(f"{p}: {flag} file not found")
    jobs_list, fmt, folder_mode = _plan_jobs(inputs, output, format)
    if views:
        raise UsageError(
            "--views needs a multi-view model; the shipped model is single-view "
            "(train one with python -m models.train and export it, then pass --model)"
        )
    if folder_mode and (mask is not None or camera_file is not None) and len(jobs_list) > 1:
        raise UsageError("--mask and --camera apply to one image; run them per image")
    model = _load_model(
        model_dir, threads if jobs == 1 else max(1, (threads or os.cpu_count() or 1) // jobs), provider, precision, spin
    )
    console = _stderr_console(quiet)
    show_progress = console.is_terminal and not quiet
    _install_signal_handlers()
    records, skipped, failed = [], [], []
    t_start = time.perf_counter()
    exit_code = 0

    def emit(rec):
        if as_json:
            sys.stdout.write(json.dumps(rec) + "\n")
            sys.stdout.flush()

    def fail(job, exc):
        nonlocal exit_code
        if not folder_mode:
            exit_code = exc.exit_code
        failed.append((job, str(exc)))
        _error_line(str(exc))
        emit(
            {
                "input": job.name,
                "output": str(job.output) if job.output else "-",
                "status": "failed",
                "error": str(exc),
                "exit_code": exc.exit_code,
            }
        )

    todo = []
    for job in jobs_list:
        if job.output is not None and job.output.exists():
            if skip_existing:
                skipped.append(job)
                emit({"input": job.name, "output": str(job.output), "status": "skipped"})
                continue
            if not force:
                fail(job, OutputError(f"{job.output}: already exists; pass --force to overwrite (or --skip-existing)"))
                continue
        todo.append(job)

    def side_path(base: Path | None, job: Job, suffix: str) -> Path | None:
        if base is None:
            return None
        if not folder_mode:
            return base
        p = base / f"{job.relative}{suffix}.png"
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    try:
        if jobs > 1 and len(todo) > 1:
            from concurrent.futures import ProcessPoolExecutor

            def take(job, rec):
                if rec["status"] == "failed":
                    failed.append((job, rec["error"]))
                    _error_line(rec["error"])
                else:
                    records.append(rec)
                emit(rec)

            pool = ProcessPoolExecutor(
                jobs,
                initializer=_worker_init,
                initargs=(model_dir, model_threads(threads, jobs), provider, precision, spin, options.__dict__),
            )
            futures, consumed = [], 0
            try:
                futures = [
                    pool.submit(
                        _process_in_worker,
                        job,
                        fmt,
                        force,
                        side_path(save_input, job, "_input"),
                        side_path(preview, job, "_preview"),
                    )
                    for job in todo
                ]
                for job, fut in zip(todo, futures):
                    take(job, fut.result())
                    consumed += 1
            except Interrupted:
                # stop now: drop the queued jobs, stop the running ones (not wait for all)
                for fut in futures:
                    fut.cancel()
                _stop_workers(pool)
                pool.shutdown(wait=True, cancel_futures=True)
                for job, fut in zip(todo[consumed:], futures[consumed:]):  # finished meanwhile
                    if fut.done() and not fut.cancelled() and fut.exception() is None:
                        take(job, fut.result())
                raise
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        else:
            progress = None
            if show_progress:
                from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

                progress = Progress(
                    TextColumn("{task.fields[name]}"),
                    TextColumn("{task.description}"),
                    BarColumn(),
                    TimeElapsedColumn(),
                    console=console,
                    transient=True,
                )
                progress.start()
            try:
                for i, job in enumerate(todo):
                    from rich.markup import escape

                    label = escape(f"[{i + 1}/{len(todo)}] {_one_line(Path(job.name).name)}")
                    task = progress.add_task("", name=label) if progress else None
                    try:
                        rec = _process(
                            job,
                            fmt,
                            force,
                            side_path(save_input, job, "_input"),
                            side_path(preview, job, "_preview"),
                            model,
                            options,
                            _progress_cb(progress, task),
                        )
                        records.append(rec)
                        emit(rec)
                    except DisnError as exc:
                        if debug:
                            import traceback

                            traceback.print_exc()
                        fail(job, exc)
                    finally:
                        if progress:
                            progress.remove_task(task)
            finally:
                if progress:
                    progress.stop()
    except Interrupted as stop:
        exit_code = stop.code
        left = len(todo) - len(records) - len(failed)
        console.print(f"[yellow]interrupted[/]: {len(records)} done, {left} not started or stopped")
    if folder_mode and not quiet:
        _summary(console, records, skipped, failed, time.perf_counter() - t_start)
    if exit_code:
        raise typer.Exit(exit_code)
    if failed:
        raise typer.Exit(EXIT_SOME_FAILED)


def model_threads(threads: int, jobs: int) -> int:
    """Intra-op threads per worker process so that jobs x threads fits the cores."""
    total = threads or os.cpu_count() or 1
    return max(1, total // jobs)


def _summary(console, records, skipped, failed, seconds):
    from rich.table import Table

    table = Table(title="disn reconstruct", show_header=True)
    for col in ("done", "skipped", "failed", "seconds", "s/image"):
        table.add_column(col, justify="right")
    per = seconds / len(records) if records else 0.0
    table.add_row(str(len(records)), str(len(skipped)), str(len(failed)), f"{seconds:.1f}", f"{per:.2f}")
    console.print(table)
    from rich.markup import escape

    for _job, message in failed:
        console.print(f"[red]failed[/] {escape(_one_line(message))}", markup=True, highlight=False)


@app.command("camera")
def camera_cmd(
    image_path: str = typer.Argument(..., metavar="IMAGE", help="Image file or - for stdin."),
    foreground_ratio: float = typer.Option(0.8, help="Object size in the model image."),
    keep_framing: bool = typer.Option(False, "--keep-framing", help="Do not re-crop the object."),
    mask: Path | None = typer.Option(None, help="Foreground mask image."),
    model_dir: Path | None = typer.Option(None, "--model", help="Model folder."),
    threads: int = typer.Option(0, help="onnxruntime intra-op threads."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
):
    """Estimate the camera of an image; prints JSON (K, RT, azimuth, elevation, distance)."""
    from disn_cli import camera as cam
    from disn_cli import conventions as cv
    from disn_cli.pipeline import Options, prepare

    options = Options(foreground_ratio=None if keep_framing else foreground_ratio, mask_path=mask)
    options.validate()
    model = _load_model(model_dir, threads, "cpu")
    source = sys.stdin.buffer.read() if image_path == "-" else Path(image_path)
    prepared = prepare(source, image_path, options, model.image_size_px)
    RT = model.estimate_camera(prepared.model_rgb)
    params = cam.look_at_params(RT, cv.VIEW_SCALE)
    print(
        json.dumps(
            {
                "input": image_path,
                "K": model.K.tolist(),
                "RT": RT.tolist(),
                "image_size_px": model.image_size_px,
                **params,
                "distance": params["distance_ratio"] * cv.CAMERA_DISTANCE_UNIT,
            }
        )
    )


@app.command()
def evaluate(
    pred: Path = typer.Argument(..., help="Predicted mesh."),
    gt: Path = typer.Argument(..., help="Ground-truth mesh."),
    points: int = typer.Option(2048, help="Surface points for CD / EMD / F-score."),
    normalize: bool = typer.Option(False, "--normalize", help="Normalise both meshes into the unit sphere first."),
    seed: int = typer.Option(0, help="Sampling seed."),
):
    """Compare two meshes with the paper's metrics (CD x1000, EMD x100, IoU %, F-score)."""
    import numpy as np
    import trimesh

    from disn_cli import conventions as cv
    from disn_cli import metrics

    loaded = []
    for p in (pred, gt):
        if not p.is_file():
            raise InputError(f"{p}: mesh file not found")
        try:
            m = trimesh.load(p, force="mesh", process=False)
        except Exception as exc:
            raise InputError(f"{p}: cannot read mesh ({type(exc).__name__})") from None
        if not hasattr(m, "faces") or len(m.faces) == 0:
            raise InputError(f"{p}: mesh has no faces")
        v = np.asarray(m.vertices, dtype=np.float64)
        if normalize:
            v = cv.normalize_vertices(v, m.faces)
        loaded.append((v, np.asarray(m.faces)))
    result = metrics.evaluate_meshes(*loaded[0], *loaded[1], points=points, seed=seed)
    print(json.dumps(result))


@app.command()
def interpolate(
    image_a: Path = typer.Argument(..., metavar="A"),
    image_b: Path = typer.Argument(..., metavar="B"),
    steps: int = typer.Option(5, help="Number of meshes, A and B included."),
    output: Path = typer.Option(..., "--output", "-o", help="Output folder."),
    format: str = typer.Option("obj", "--format", "-f"),
    resolution: int = typer.Option(128),
    force: bool = typer.Option(False, "--force"),
    model_dir: Path | None = typer.Option(None, "--model"),
    threads: int = typer.Option(0),
    precision: str = typer.Option("fp32", help="SDF network precision: fp32 or int8."),
    quiet: bool = typer.Option(False, "--quiet", "-q"),
):
    """Shape interpolation (the paper's): meshes from features interpolated between two images.

    Both images use A's camera so the interpolated shapes share one frame."""
    from disn_cli import mesh as mesh_mod
    from disn_cli.pipeline import Options, prepare, reconstruct_prepared

    if steps < 2:
        raise UsageError(f"--steps {steps}: must be at least 2")
    fmt = format.lower()
    if fmt not in mesh_mod.EXPORTERS:
        raise UsageError(f"--format {fmt}: unknown; choose from {', '.join(sorted(mesh_mod.EXPORTERS))}")
    options = Options(resolution=resolution)
    options.validate()
    model = _load_model(model_dir, threads, "cpu", precision)
    pa = prepare(image_a, str(image_a), options, model.image_size_px)
    pb = prepare(image_b, str(image_b), options, model.image_size_px)
    fa, fb = model.encode(pa.model_rgb), model.encode(pb.model_rgb)
    RT = model.estimate_camera(pa.model_rgb)
    try:
        output.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = exc.strerror or exc
        raise OutputError(f"{output}: cannot create the output folder ({why})") from None
    console = _stderr_console(quiet)
    for i in range(steps):
        t = i / (steps - 1)
        res = reconstruct_prepared(model, pa if t < 0.5 else pb, options, features=fa.lerp(fb, t), RT=RT)
        path = output / f"interp_{i:02d}.{fmt}"
        mesh_mod.write_mesh_atomic(res.mesh, path, fmt, force=force)
        console.print(f"{path}  t={t:.2f}  {res.mesh.n_faces} faces")


@app.command()
def info(model_dir: Path | None = typer.Option(None, "--model")):
    """Models, versions and execution providers."""
    import onnxruntime as ort

    from disn_cli import conventions as cv
    from disn_cli.runtime import DEFAULT_MODEL_DIR, Model, available_precisions

    model = Model(model_dir)
    data = {
        "disn": __version__,
        "onnxruntime": ort.__version__,
        "providers": ort.get_available_providers(),
        "model_dir": str(model_dir or DEFAULT_MODEL_DIR),
        "model_version": model.manifest.get("model_version"),
        "variant": model.variant,
        "multiview": model.multiview,
        "training_steps": model.manifest.get("training_steps"),
        "pose_training_steps": model.manifest.get("pose_training_steps", model.manifest.get("training_steps")),
        "image_size_px": model.image_size_px,
        "conventions_version": cv.CONVENTIONS_VERSION,
        "precisions": available_precisions(model.manifest),
        "files": {k: {"bytes": v["bytes"], "sha256": v["sha256"][:16]} for k, v in model.manifest["files"].items()},
    }
    print(json.dumps(data, indent=1))


def run(argv: list[str]) -> int:
    """Run the app; DisnError -> one line on stderr and its exit code (traceback with --debug)."""
    debug = "--debug" in argv
    try:
        code = app(args=argv, prog_name="disn", standalone_mode=False)
    except DisnError as exc:
        if debug:
            import traceback

            traceback.print_exc()
        _error_line(str(exc))
        return exc.exit_code
    except typer.Exit as exc:
        return exc.exit_code
    except Interrupted as exc:
        return exc.code
    except KeyboardInterrupt:
        return EXIT_SIGINT
    except BrokenPipeError:
        return 1
    except Exception as exc:  # click (vendored by typer) usage errors and anything unexpected
        if type(exc).__name__ == "Abort":
            return EXIT_SIGINT
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            param = getattr(exc, "param", None)
            flag = f"{param.opts[0]}: " if param is not None and getattr(param, "opts", None) else ""
            _error_line(f"{flag}{exc.format_message()} (see disn --help)")
            return exc.exit_code
        if debug:
            raise
        _error_line(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for a traceback)")
        return 1
    return code if isinstance(code, int) else 0
