"""The options that ``disn reconstruct`` and ``disn batch`` share: one typer ``Annotated``
declaration each (flag, help text), their defaults, and :func:`reconstruction_options`, the one
mapping of their values onto :class:`disn_cli.pipeline.Options`.

Options whose meaning differs between the two commands stay with their command: the inputs,
``--output``, ``--format`` (reconstruct: from the file name; batch: obj), ``--force`` (reconstruct
also overwrites pictures), ``--skip-existing`` (reconstruct redoes an empty or unreadable mesh),
``--model`` (batch: the same path on every node), ``--json`` and ``--quiet``.

Every ``disn`` command imports this module (``--help`` included), so it imports only typer;
:mod:`disn_cli.pipeline` (numpy, onnxruntime) loads when a command runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from disn_cli.pipeline import Options

# The defaults, the same as pipeline.Options's (tests/test_cli.py checks it); spelled out here so
# that --help needs no numpy.
RESOLUTION = 256
BATCH_POINTS = 8192
LEVEL = 0.0
OCTREE_BOUND = "local"
FOREGROUND_RATIO = 0.8
MIN_PART_RATIO = 0.0
SCALE = 1.0
PRECISION = "fp32"

Resolution = Annotated[
    int, typer.Option(help="Cells per axis of the final grid (8-1024; the octree needs --base-resolution x 2^k).")
]
BaseResolution = Annotated[
    int | None,
    typer.Option(
        help="Cells per axis of the coarsest octree level (default: 16; 8 to --resolution, 4 with "
        "--octree-bound lipschitz)."
    ),
]
BatchPoints = Annotated[int, typer.Option(help="Points per SDF network call (8192: fastest measured, least memory).")]
Level = Annotated[float, typer.Option(help="Iso value of the surface (object units; >0 thickens).")]
Dense = Annotated[bool, typer.Option("--dense", help="Evaluate the full grid instead of the octree (for comparison).")]
OctreeBound = Annotated[
    str,
    typer.Option(
        "--octree-bound",
        help="Octree refinement: 'local' (slope measured per cell; fastest) or 'lipschitz' "
        "(provably the dense mesh for fields with slope <= 1.5).",
    ),
]
ForegroundRatio = Annotated[float, typer.Option(help="Object size in the model image (longer side / image side).")]
KeepFraming = Annotated[
    bool, typer.Option("--keep-framing", help="Do not re-crop the object (renders with known framing).")
]
Color = Annotated[bool, typer.Option("--color/--no-color", help="Vertex colours projected from the image.")]
MinPartRatio = Annotated[
    float, typer.Option(help="Drop parts smaller than this x the largest (official DISN post-processing: 0.3).")
]
Faces = Annotated[int | None, typer.Option(help="Simplify to about this many faces.")]
Scale = Annotated[float, typer.Option(help="Scale the mesh (object units: unit sphere).")]
Precision = Annotated[
    str,
    typer.Option(
        help="SDF network precision: fp32 (the reference) or int8 (faster "
        "octree, mesh within quantisation error; docs/PERFORMANCE.md)."
    ),
]
Spin = Annotated[
    bool,
    typer.Option(
        "--spin/--no-spin",
        help="Idle onnxruntime threads busy-wait for the next call (fastest alone); --no-spin "
        "when other programs compete for the cores.",
    ),
]
Debug = Annotated[bool, typer.Option("--debug", help="Show tracebacks.")]


def reconstruction_options(
    *,
    resolution: int,
    base_resolution: int | None,
    batch_points: int,
    level: float,
    dense: bool,
    octree_bound: str,
    foreground_ratio: float,
    keep_framing: bool,
    color: bool,
    min_part_ratio: float,
    faces: int | None,
    scale: float,
    mask_path: Path | None = None,
    camera_path: Path | None = None,
) -> Options:
    """The flags' values as checked :class:`~disn_cli.pipeline.Options` (UsageError when out of
    range): ``--keep-framing`` drops the foreground ratio, ``--min-part-ratio`` is the
    component ratio."""
    from disn_cli.pipeline import Options

    options = Options(
        resolution=resolution,
        base_resolution=base_resolution,
        batch_points=batch_points,
        level=level,
        dense=dense,
        octree_bound=octree_bound,
        foreground_ratio=None if keep_framing else foreground_ratio,
        mask_path=mask_path,
        camera_path=camera_path,
        color=color,
        min_component_ratio=min_part_ratio,
        faces=faces,
        scale=scale,
    )
    options.validate()
    return options
