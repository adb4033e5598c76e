"""One reconstruction, stage by stage: image -> model input -> camera -> features -> octree SDF
grid -> marching cubes -> cleanup -> colours.  The CLI commands are thin wrappers around this.

Each stage is one call with documented shapes and frames; ``Result.seconds`` records the wall
time of each (load, preprocess, pose, encoder, octree, marching_cubes, cleanup, colors), and
``octree_level_<cells>`` the octree's levels (parts of "octree", coarse to fine).
"""

from __future__ import annotations

import importlib.util
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from disn_cli import camera, image, mesh, octree
from disn_cli import conventions as cv
from disn_cli.errors import InputError, UsageError
from disn_cli.runtime import ImageFeatures, Model

DEFAULT_FOREGROUND_RATIO = 0.8


@dataclass
class Options:
    """Reconstruction options (the CLI flags map 1:1 onto these)."""

    resolution: int = 256  # cells per axis of the final grid
    base_resolution: int | None = None  # None: min(octree.DEFAULT_BASE_RESOLUTION, resolution)
    batch_points: int = 8192  # measured (bench_decoder): 4k-8k fastest for the shipped form, least memory
    level: float = 0.0  # iso value in object units
    octree_bound: str = "local"  # "local" | "lipschitz" (octree.evaluate_grid's bound)
    safety_factor: float | None = None  # None: the bound's default
    dense: bool = False
    foreground_ratio: float | None = DEFAULT_FOREGROUND_RATIO  # None: keep the input's framing
    mask_path: Path | None = None
    camera_path: Path | None = None
    color: bool = True
    min_component_ratio: float = 0.0  # drop parts smaller than this x the largest (0: keep all)
    faces: int | None = None
    scale: float = 1.0

    def __post_init__(self) -> None:
        if self.base_resolution is None:
            self.base_resolution = min(octree.DEFAULT_BASE_RESOLUTION, self.resolution)

    def validate(self) -> None:
        if self.resolution < 8 or self.resolution > 1024:
            raise UsageError(f"--resolution {self.resolution}: must be between 8 and 1024")
        if self.octree_bound not in ("local", "lipschitz"):
            raise UsageError(f"--octree-bound {self.octree_bound!r}: choose 'local' or 'lipschitz'")
        lowest = octree.MIN_LOCAL_BASE_RESOLUTION if self.octree_bound == "local" and not self.dense else 4
        if self.base_resolution < lowest or self.base_resolution > self.resolution:
            raise UsageError(
                f"--base-resolution {self.base_resolution}: must be between {lowest} and "
                f"--resolution with --octree-bound {self.octree_bound}"
            )
        if self.batch_points < 256:
            raise UsageError(f"--batch-points {self.batch_points}: must be at least 256")
        if self.foreground_ratio is not None and not 0.1 <= self.foreground_ratio <= 1.0:
            raise UsageError(f"--foreground-ratio {self.foreground_ratio}: must be in [0.1, 1]")
        if not -0.5 < self.level < 0.5:
            raise UsageError(f"--level {self.level}: must be in (-0.5, 0.5) object units")
        if self.faces is not None and self.faces < 4:
            raise UsageError(f"--faces {self.faces}: must be at least 4")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise UsageError(f"--scale {self.scale}: must be a positive number")
        if self.scale * cv.GRID_HALF_EXTENT > mesh.MAX_COORDINATE:
            raise UsageError(
                f"--scale {self.scale:g}: puts vertices up to {self.scale * cv.GRID_HALF_EXTENT:.3g} units out; "
                f"at most {mesh.MAX_COORDINATE / cv.GRID_HALF_EXTENT:.3g}"
            )
        if self.faces is not None and importlib.util.find_spec("fast_simplification") is None:
            raise UsageError("--faces needs the optional package fast-simplification: pip install 'disn[simplify]'")
        if not self.dense:
            coarsest = octree.level_resolutions(self.resolution, self.base_resolution)[0]
            if coarsest >= 2 * self.base_resolution:
                step = 2 ** max(0, int(math.floor(math.log2(self.resolution / self.base_resolution))))
                near = max(self.base_resolution, int(round(self.resolution / step)) * step)
                raise UsageError(
                    f"--resolution {self.resolution}: the octree halves it down to --base-resolution "
                    f"{self.base_resolution}, which {self.resolution} does not allow (it would evaluate a dense "
                    f"{coarsest}^3 grid); use {near}, or pass --dense"
                )
        if not 0 <= self.min_component_ratio <= 1:
            raise UsageError(f"--min-part-ratio {self.min_component_ratio}: must be in [0, 1]")


@dataclass
class Prepared:
    """An input made ready for the networks."""

    name: str
    model_rgb: np.ndarray  # (S, S, 3) float32 [0, 1], on the training background
    model_mask: np.ndarray  # (S, S) float32
    framing: image.Framing
    warnings: list[str] = field(default_factory=list)  # doubtful but usable input


@dataclass
class Result:
    name: str
    mesh: mesh.Mesh
    K: np.ndarray  # (3, 3) model-image intrinsics
    RT: np.ndarray  # (3, 4) object frame -> camera
    camera_source: str  # "estimated" | "file"
    evaluations: int
    dense_evaluations: int
    seconds: dict = field(default_factory=dict)
    prepared: Prepared | None = None
    warnings: list[str] = field(default_factory=list)

    def camera_json(self) -> dict:
        params = camera.look_at_params(self.RT, cv.VIEW_SCALE)
        return {
            "K": self.K.tolist(),
            "RT": self.RT.tolist(),
            "source": self.camera_source,
            "azimuth_deg": params["azimuth_deg"],
            "elevation_deg": params["elevation_deg"],
            "distance_ratio": params["distance_ratio"],
            "distance": params["distance_ratio"] * cv.CAMERA_DISTANCE_UNIT,
        }


def prepare(
    source, name: str, options: Options, size_px: int, seconds: dict | None = None, reframe_known_camera: bool = False
) -> Prepared:
    """Load, find the object, crop/recentre/resize onto the training background.

    With a camera file (``options.camera_path``) the framing is kept (the image padded and
    resized only) unless ``reframe_known_camera`` (a model trained on re-cropped views,
    ``Model.reframes_known_cameras``): then it is re-cropped as without one, and
    :func:`read_camera_file` moves K with the crop.  ``seconds``: when given, receives the wall
    time of "load" (decode) and "preprocess" (mask, crop, resize)."""
    t = time.perf_counter()
    loaded = image.load_image(source, name=name)
    t_loaded = time.perf_counter()
    mask = None
    if options.mask_path is not None:
        mask = image.load_mask(options.mask_path, loaded.shape)
    estimated = mask is None and not (loaded.alpha is not None and (loaded.alpha < 0.5).any())
    mask = image.foreground_mask(loaded, mask)
    warnings = image.judge_estimated_mask(loaded, mask) if estimated else []
    h, w = loaded.shape
    if max(h, w) < size_px:
        warnings.append(
            f"{loaded.name}: image is {w}x{h} px, smaller than the model's {size_px} px input; "
            "the reconstruction sees little detail"
        )
    ratio = None if options.camera_path is not None and not reframe_known_camera else options.foreground_ratio
    rgb, model_mask, framing = image.prepare_model_input(loaded, mask, ratio, size_px)
    if seconds is not None:
        seconds["load"] = t_loaded - t
        seconds["preprocess"] = time.perf_counter() - t_loaded
    return Prepared(name, rgb, model_mask, framing, warnings)


#: Largest camera file read (a JSON K/RT or one metadata row is well under a kilobyte).
MAX_CAMERA_BYTES = 1 << 20
_NOT_A_CAMERA = (
    "not a camera file (expected JSON with K 3x3 and RT 3x4, or a 3D-R2N2 row 'azimuth elevation inplane ratio')"
)


def _camera_text(path: Path) -> str:
    """The camera file's text: UTF-8, or UTF-8/16/32 with a byte-order mark."""
    p = Path(path)
    try:
        if p.is_dir():
            raise InputError(f"{p}: --camera is a folder; give a camera file")
        if not p.exists():
            raise InputError(f"{p}: --camera file not found")
        if not p.is_file():
            raise InputError(f"{p}: --camera is not a regular file; give a camera file")
        if p.stat().st_size > MAX_CAMERA_BYTES:
            raise InputError(f"{p}: too large for a camera file (more than {MAX_CAMERA_BYTES >> 10} KiB)")
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{p}: cannot read camera file ({exc.strerror or exc})") from None
    boms = (
        (b"\xff\xfe\x00\x00", "utf-32"),
        (b"\x00\x00\xfe\xff", "utf-32"),
        (b"\xef\xbb\xbf", "utf-8-sig"),
        (b"\xff\xfe", "utf-16"),
        (b"\xfe\xff", "utf-16"),
    )
    codec = next((c for bom, c in boms if data.startswith(bom)), "utf-8")
    try:
        text = data.decode(codec).strip()
    except UnicodeDecodeError:
        raise InputError(f"{p}: {_NOT_A_CAMERA}") from None
    if not text:
        raise InputError(f"{p}: camera file is empty; {_NOT_A_CAMERA[4:]}")
    return text


def parse_camera_file(path: Path) -> tuple[np.ndarray, np.ndarray] | tuple[float, ...]:
    """(K, RT) of a JSON camera file, or the 4 numbers of a 3D-R2N2 row; checked
    (:func:`camera.camera_problem`).  Raises InputError."""
    text = _camera_text(path)
    try:
        if text.startswith("{"):
            data = json.loads(text)
            K = np.asarray(data["K"], dtype=np.float64).reshape(3, 3)
            RT = np.asarray(data["RT"], dtype=np.float64).reshape(3, 4)
            parsed = (K, RT)
        else:
            row = tuple(float(x) for x in text.splitlines()[0].split()[:4])
            if len(row) < 4:
                raise ValueError
            if not all(math.isfinite(x) for x in row):
                raise InputError(f"{path}: camera has non-finite values")
            K, RT = camera.from_r2n2(*row, object_scale=cv.VIEW_SCALE)
            parsed = row
    except RecursionError:
        raise InputError(f"{path}: {_NOT_A_CAMERA} (nested too deeply)") from None
    except (ValueError, KeyError, TypeError, IndexError, OverflowError):
        raise InputError(f"{path}: {_NOT_A_CAMERA}") from None
    problem = camera.camera_problem(K, RT)
    if problem is not None:
        raise InputError(f"{path}: {problem}; check the camera file")
    return parsed


def read_camera_file(path: Path, framing: image.Framing, size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """A known camera: JSON {"K": 3x3, "RT": 3x4} for the ORIGINAL image's pixels and this
    project's object frame, or a 3D-R2N2 metadata row "azimuth elevation inplane ratio [...]"
    (for a view of a normalised object, conventions.VIEW_SCALE).  Returns (K, RT) for the model
    image (the framing's pad/resize applied to K)."""
    parsed = parse_camera_file(path)
    if len(parsed) == 2:
        K, RT = parsed
    else:
        h, w = framing.source_shape
        K, RT = camera.from_r2n2(*parsed, image_size=max(h, w), object_scale=cv.VIEW_SCALE)
        # from_r2n2 centres the principal point on a square image of the longer side;
        # move it to this image's centre
        K[0, 2], K[1, 2] = w / 2.0, h / 2.0
    # original pixel = model pixel * scale + offset  =>  model = (original - offset) / scale
    to_model = np.array(
        [
            [1 / framing.scale, 0, -framing.offset_px[0] / framing.scale],
            [0, 1 / framing.scale, -framing.offset_px[1] / framing.scale],
            [0, 0, 1],
        ]
    )
    return to_model @ K, RT


def reconstruct_prepared(
    model: Model,
    prepared: Prepared,
    options: Options,
    progress=None,
    features: ImageFeatures | None = None,
    RT: np.ndarray | None = None,
) -> Result:
    """Camera, features, octree SDF grid and mesh for a prepared input."""
    seconds = {}
    t = time.perf_counter()
    source = "estimated"
    if RT is not None:
        K = model.K
        source = "given"
    elif options.camera_path is not None:
        K, RT = read_camera_file(options.camera_path, prepared.framing, model.image_size_px)
        source = "file"
    else:
        K = model.K
        RT = model.estimate_camera(prepared.model_rgb)
    seconds["pose"] = time.perf_counter() - t
    t = time.perf_counter()
    if features is None:
        features = model.encode(prepared.model_rgb)
    seconds["encoder"] = time.perf_counter() - t
    t = time.perf_counter()
    sdf_fn = model.sdf_function(K, RT, features)
    if options.dense:
        grid, stats = octree.evaluate_dense(sdf_fn, options.resolution, options.batch_points)
    else:
        grid, stats = octree.evaluate_grid(
            sdf_fn,
            options.resolution,
            options.base_resolution,
            options.batch_points,
            level=options.level,
            safety_factor=options.safety_factor,
            progress=progress,
            bound=options.octree_bound,
        )
    seconds["octree"] = time.perf_counter() - t
    # the octree's levels, parts of "octree" (coarse to fine, keyed by cells per axis)
    for lv in stats.per_level:
        seconds[f"octree_level_{lv['level_resolution']}"] = lv["seconds"]
    t = time.perf_counter()
    surface = mesh.extract_surface(grid, options.level)
    seconds["marching_cubes"] = time.perf_counter() - t
    t = time.perf_counter()
    if options.min_component_ratio > 0:
        surface = mesh.remove_small_components(surface, options.min_component_ratio)
    if options.faces is not None and surface.n_faces > options.faces:
        surface = mesh.simplify(surface, options.faces)
    seconds["cleanup"] = time.perf_counter() - t
    t = time.perf_counter()
    if options.color:
        surface = mesh.color_from_image(surface, prepared.model_rgb, K, RT)
    if options.scale != 1.0:
        surface = mesh.scaled(surface, options.scale)
    seconds["colors"] = time.perf_counter() - t
    return Result(
        prepared.name,
        surface,
        K,
        RT,
        source,
        stats.evaluated_points,
        stats.dense_points,
        seconds,
        prepared,
        list(prepared.warnings),
    )


def reconstruct(model: Model, source, name: str, options: Options, progress=None) -> Result:
    """Image file/bytes -> Result (mesh in the object frame, camera, counts, stage timings)."""
    first: dict = {}
    prepared = prepare(
        source, name, options, model.image_size_px, seconds=first, reframe_known_camera=model.reframes_known_cameras
    )
    result = reconstruct_prepared(model, prepared, options, progress)
    result.seconds = {**first, **result.seconds}
    return result
