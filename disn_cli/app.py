"""The ``disn`` command line (typer + rich).  Commands stay thin: the work is in batch.py (the
reconstruct runner), pipeline.py, runtime.py, image.py, octree.py, mesh.py and metrics.py.

Exit codes: 0 ok; 1 internal error or some inputs of a folder run failed; 2 bad usage;
3 bad input; 4 output problem; 5 model problem; 6 no surface; 130 interrupted (SIGINT);
143 terminated (SIGTERM).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from disn_cli import __version__
from disn_cli import cli_options as opt
from disn_cli.batch import (
    EXIT_SIGINT,
    EXIT_SIGTERM,
    EXIT_SOME_FAILED,
    Interrupted,
    check_threads,
    cpu_cores,
    error_line,
    json_line,
    one_line,
    stderr_console,
)
from disn_cli.errors import DisnError, InputError, OutputError, UsageError

__all__ = ["EXIT_SIGINT", "EXIT_SIGTERM", "EXIT_SOME_FAILED", "app", "run"]

# the helper names other modules and tests import from here
_one_line = one_line
_error_line = error_line

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Reconstruct a 3D mesh from a single image (DISN), offline on the CPU.",
)


def _version(value: bool):
    if value:
        typer.echo(f"disn {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", "-V", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
):
    """Reconstruct a 3D mesh from a single image (DISN), offline on the CPU."""


def _path(value: str | None, flag: str) -> Path | None:
    """A path option: None stays None; an empty string is a usage error (it would mean the
    current folder)."""
    if value is None:
        return None
    if value == "":
        raise UsageError(f"{flag} '': an empty path; give a file name")
    return Path(value)


def _side_file(value: str | None, flag: str) -> Path | None:
    """``--mask``: an existing regular file."""
    p = _path(value, flag)
    if p is None:
        return None
    if p.is_dir():
        raise InputError(f"{p}: {flag} is a folder; give an image file")
    if not p.exists():
        raise InputError(f"{p}: {flag} file not found")
    if not p.is_file():
        raise InputError(f"{p}: {flag} is not a regular file; give an image file")
    return p


def _load_model(model_dir: Path | None, threads: int, provider: str, precision: str = "fp32", spin: bool = True):
    from disn_cli.batch import load_model

    return load_model(model_dir, threads, provider, precision, spin)


_THREADS_HELP = f"onnxruntime intra-op threads: 0 (all cores) up to the cores of this machine ({cpu_cores()})."


# --- commands ----------------------------------------------------------------------------------


@app.command()
def reconstruct(
    inputs: Annotated[
        list[str], typer.Argument(metavar="INPUT...", help="Image files, folders (recursive), or - for stdin.")
    ],
    output: Annotated[
        str, typer.Option("--output", "-o", help="Mesh file (.obj .ply .glb .stl .off), a folder, or - for stdout.")
    ],
    format: Annotated[
        str | None, typer.Option("--format", "-f", help="Mesh format for folders and stdout: obj, ply, glb, stl, off.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing outputs (meshes and pictures).")] = False,
    skip_existing: Annotated[
        bool,
        typer.Option(
            "--skip-existing",
            help="Skip inputs whose mesh exists (an empty or unreadable one is redone); not with --force.",
        ),
    ] = False,
    resolution: opt.Resolution = opt.RESOLUTION,
    base_resolution: opt.BaseResolution = None,
    batch_points: opt.BatchPoints = opt.BATCH_POINTS,
    level: opt.Level = opt.LEVEL,
    dense: opt.Dense = False,
    octree_bound: opt.OctreeBound = opt.OCTREE_BOUND,
    mask: Annotated[str | None, typer.Option(metavar="FILE", help="Foreground mask image (white = object).")] = None,
    camera_file: Annotated[
        str | None,
        typer.Option("--camera", metavar="FILE", help="Known camera: JSON {K, RT} or a 3D-R2N2 metadata row."),
    ] = None,
    foreground_ratio: opt.ForegroundRatio = opt.FOREGROUND_RATIO,
    keep_framing: opt.KeepFraming = False,
    color: opt.Color = True,
    min_part_ratio: opt.MinPartRatio = opt.MIN_PART_RATIO,
    faces: opt.Faces = None,
    scale: opt.Scale = opt.SCALE,
    save_input: Annotated[
        str | None,
        typer.Option(
            metavar="PATH",
            help="Save the model's input image (a PNG file; a folder in folder runs). Never over an input.",
        ),
    ] = None,
    preview: Annotated[
        str | None,
        typer.Option(
            metavar="PATH", help="Save a picture of the mesh beside the input (a PNG file; a folder in folder runs)."
        ),
    ] = None,
    views: Annotated[
        list[str] | None,
        typer.Option("--views", help="Multi-view: more images of the same object (needs a multi-view model)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON line per input to stdout.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress, notes or summary on stderr.")] = False,
    threads: Annotated[int, typer.Option(help=_THREADS_HELP)] = 0,
    provider: Annotated[str, typer.Option(help="onnxruntime execution provider: cpu, cuda, coreml, dml.")] = "cpu",
    precision: opt.Precision = opt.PRECISION,
    spin: opt.Spin = True,
    jobs: Annotated[
        int,
        typer.Option(
            help=f"Images processed in parallel (processes); at most one per input and one per core "
            f"({cpu_cores()} here)."
        ),
    ] = 1,
    model_dir: Annotated[
        str | None, typer.Option("--model", metavar="DIR", help="Model folder (default: the shipped model).")
    ] = None,
    debug: opt.Debug = False,
):
    """Reconstruct meshes from images: disn reconstruct chair.png -o chair.obj"""
    from disn_cli.batch import RunSettings
    from disn_cli.batch import run as run_batch
    from disn_cli.pipeline import parse_camera_file

    if as_json and output == "-":
        raise UsageError("--json prints to stdout, which -o - already uses for the mesh")
    if jobs < 1:
        raise UsageError(f"--jobs {jobs}: must be at least 1")
    if force and skip_existing:
        raise UsageError("--force and --skip-existing contradict each other: overwrite, or skip what exists")
    check_threads(threads)
    mask_path = _side_file(mask, "--mask")
    camera_path = _path(camera_file, "--camera")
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
        mask_path=mask_path,
        camera_path=camera_path,
    )
    if camera_path is not None:
        parse_camera_file(camera_path)  # refused before any work
    if views:
        raise UsageError(
            "--views needs a multi-view model; the shipped model is single-view "
            "(train one with python -m models.train and export it, then pass --model)"
        )
    settings = RunSettings(
        inputs=inputs,
        output=output,
        fmt=format,
        force=force,
        skip_existing=skip_existing,
        preview=_path(preview, "--preview"),
        save_input=_path(save_input, "--save-input"),
        as_json=as_json,
        quiet=quiet,
        debug=debug,
        jobs=jobs,
        threads=threads,
        provider=provider,
        precision=precision,
        spin=spin,
        model_dir=_path(model_dir, "--model"),
    )
    code = run_batch(settings, options)
    if code:
        raise typer.Exit(code)


@app.command("camera")
def camera_cmd(
    image_path: Annotated[str, typer.Argument(metavar="IMAGE", help="Image file or - for stdin.")],
    foreground_ratio: Annotated[float, typer.Option(help="Object size in the model image.")] = 0.8,
    keep_framing: Annotated[bool, typer.Option("--keep-framing", help="Do not re-crop the object.")] = False,
    mask: Annotated[str | None, typer.Option(help="Foreground mask image.")] = None,
    model_dir: Annotated[str | None, typer.Option("--model", help="Model folder.")] = None,
    threads: Annotated[int, typer.Option(help=_THREADS_HELP)] = 0,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
):
    """Estimate the camera of an image; prints JSON (K, RT, azimuth, elevation, distance)."""
    from disn_cli import camera as cam
    from disn_cli import conventions as cv
    from disn_cli.image import read_stream
    from disn_cli.pipeline import Options, prepare

    if image_path == "":
        raise UsageError("IMAGE '': an empty path; give an image file or - for stdin")
    check_threads(threads)
    options = Options(foreground_ratio=None if keep_framing else foreground_ratio, mask_path=_side_file(mask, "--mask"))
    options.validate()
    model = _load_model(_path(model_dir, "--model"), threads, "cpu")
    if image_path == "-":
        source = read_stream(sys.stdin.buffer if sys.stdin is not None else None)
    else:
        source = Path(image_path)
    prepared = prepare(source, "<stdin>" if image_path == "-" else image_path, options, model.image_size_px)
    RT = model.estimate_camera(prepared.model_rgb)
    params = cam.look_at_params(RT, cv.VIEW_SCALE)
    print(
        json_line(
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
    pred: Annotated[str, typer.Argument(help="Predicted mesh.")],
    gt: Annotated[str, typer.Argument(help="Ground-truth mesh.")],
    points: Annotated[int, typer.Option(help="Surface points for CD / EMD / F-score (at least 1).")] = 2048,
    normalize: Annotated[
        bool, typer.Option("--normalize", help="Normalise both meshes into the unit sphere first.")
    ] = False,
    seed: Annotated[int, typer.Option(help="Sampling seed.")] = 0,
):
    """Compare two meshes with the paper's metrics (CD x1000, EMD x100, IoU %, F-score)."""
    import numpy as np
    import trimesh

    from disn_cli import conventions as cv
    from disn_cli import metrics

    if points < 1:
        raise UsageError(f"--points {points}: must be at least 1")
    loaded = []
    for raw in (pred, gt):
        p = _path(raw, "MESH")
        if not p.is_file():
            raise InputError(f"{p}: mesh file not found")
        try:
            m = trimesh.load(p, force="mesh", process=False)
        except Exception as exc:
            raise InputError(f"{p}: cannot read mesh ({type(exc).__name__})") from None
        if not hasattr(m, "faces") or len(m.faces) == 0:
            raise InputError(f"{p}: mesh has no faces")
        v = np.asarray(m.vertices, dtype=np.float64)
        if not np.isfinite(v).all():
            raise InputError(f"{p}: mesh has non-finite vertex coordinates")
        faces_arr = np.asarray(m.faces)
        tri = v[faces_arr]
        area = float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
        if not area > 0:
            raise InputError(f"{p}: mesh has zero surface area")
        if normalize:
            v = cv.normalize_vertices(v, m.faces)
        loaded.append((v, faces_arr))
    result = metrics.evaluate_meshes(*loaded[0], *loaded[1], points=points, seed=seed)
    print(json_line(result))


@app.command()
def interpolate(
    image_a: Annotated[str, typer.Argument(metavar="A")],
    image_b: Annotated[str, typer.Argument(metavar="B")],
    output: Annotated[str, typer.Option("--output", "-o", help="Output folder.")],
    steps: Annotated[int, typer.Option(help="Number of meshes, A and B included.")] = 5,
    format: Annotated[str, typer.Option("--format", "-f", help="Mesh format: obj, ply, glb, stl, off.")] = "obj",
    resolution: Annotated[int, typer.Option()] = 128,
    force: Annotated[bool, typer.Option("--force")] = False,
    model_dir: Annotated[str | None, typer.Option("--model")] = None,
    threads: Annotated[int, typer.Option(help=_THREADS_HELP)] = 0,
    precision: Annotated[str, typer.Option(help="SDF network precision: fp32 or int8.")] = "fp32",
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
):
    """Shape interpolation (the paper's): meshes from features interpolated between two images.

    Both images use A's camera so the interpolated shapes share one frame.  Progress goes to
    stderr; stdout stays empty."""
    from disn_cli import mesh as mesh_mod
    from disn_cli.pipeline import Options, prepare, reconstruct_prepared

    if steps < 2:
        raise UsageError(f"--steps {steps}: must be at least 2")
    fmt = format.lower().lstrip(".")
    if fmt not in mesh_mod.EXPORTERS:
        raise UsageError(f"--format {fmt}: unknown; choose from {', '.join(sorted(mesh_mod.EXPORTERS))}")
    check_threads(threads)
    path_a, path_b, out = _path(image_a, "A"), _path(image_b, "B"), _path(output, "-o")
    options = Options(resolution=resolution)
    options.validate()
    model = _load_model(_path(model_dir, "--model"), threads, "cpu", precision)
    pa = prepare(path_a, str(path_a), options, model.image_size_px)
    pb = prepare(path_b, str(path_b), options, model.image_size_px)
    fa, fb = model.encode(pa.model_rgb), model.encode(pb.model_rgb)
    RT = model.estimate_camera(pa.model_rgb)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = exc.strerror or exc
        raise OutputError(f"{out}: cannot create the output folder ({why})") from None
    console = stderr_console(quiet)
    for i in range(steps):
        t = i / (steps - 1)
        res = reconstruct_prepared(model, pa if t < 0.5 else pb, options, features=fa.lerp(fb, t), RT=RT)
        path = out / f"interp_{i:02d}.{fmt}"
        mesh_mod.write_mesh_atomic(res.mesh, path, fmt, force=force)
        console.print(f"{path}  t={t:.2f}  {res.mesh.n_faces} faces")


@app.command()
def info(model_dir: Annotated[str | None, typer.Option("--model")] = None):
    """Models, versions and execution providers."""
    import json

    import onnxruntime as ort

    from disn_cli import conventions as cv
    from disn_cli.runtime import DEFAULT_MODEL_DIR, Model, available_precisions

    directory = _path(model_dir, "--model")
    model = Model(directory)
    data = {
        "disn": __version__,
        "onnxruntime": ort.__version__,
        "providers": ort.get_available_providers(),
        "model_dir": str(directory or DEFAULT_MODEL_DIR),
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
        error_line(str(exc))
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
            message = exc.format_message()
            if not message:  # `disn` alone: the help was printed, there is nothing to add
                return exc.exit_code
            param = getattr(exc, "param", None)
            flag = f"{param.opts[0]}: " if param is not None and getattr(param, "opts", None) else ""
            error_line(f"{flag}{message} (see disn --help)")
            return exc.exit_code
        if debug:
            raise
        error_line(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for a traceback)")
        return 1
    return code if isinstance(code, int) else 0


from disn_cli import cluster  # noqa: E402

cluster.register(app)
