"""ONNX model sessions: manifest, integrity and conventions checks, providers and threads.

A model directory holds pose.onnx, sdf_image.onnx, sdf_points.onnx and manifest.json (written by
``export/onnx_export.py``), and optionally sdf_points_int8.onnx, the point part with int8
weights (``--precision int8``).  :class:`Model` verifies every listed file against the
manifest's sha256, refuses incompatible conventions, and creates each onnxruntime session once;
the CLI reuses one Model for every image of a run.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from disn_cli import conventions as cv
from disn_cli.errors import ModelError, UsageError

DEFAULT_MODEL_DIR = Path(__file__).resolve().parent / "weights"
MODEL_FILES = ("pose.onnx", "sdf_image.onnx", "sdf_points.onnx")
#: The point part's file per precision: fp32 (always present, exact) and the opt-in int8 one.
POINT_FILES = {"fp32": "sdf_points.onnx", "int8": "sdf_points_int8.onnx"}
PROVIDERS = {
    "cpu": "CPUExecutionProvider",
    "cuda": "CUDAExecutionProvider",
    "coreml": "CoreMLExecutionProvider",
    "dml": "DmlExecutionProvider",
}


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest_entry(path: Path) -> dict:
    """A manifest's record of one model file, as :func:`read_manifest` checks it:
    {"sha256": hex digest, "bytes": size}."""
    return {"sha256": sha256_file(path), "bytes": path.stat().st_size}


def available_precisions(manifest: dict) -> list[str]:
    """The keys of :data:`POINT_FILES` whose point part a (checked) manifest lists."""
    return [precision for precision, file in POINT_FILES.items() if file in manifest["files"]]


def read_manifest(directory: Path) -> dict:
    """The manifest of a model directory, with every listed file checked (size, sha256)."""
    path = directory / "manifest.json"
    if not directory.is_dir():
        raise ModelError(f"{directory}: model directory not found; pass --model DIR with exported models")
    if not path.is_file():
        raise ModelError(f"{path}: manifest missing; re-export the model with python -m export.onnx_export")
    try:
        manifest = json.loads(path.read_text())
        files = manifest["files"]
        if not isinstance(files, dict):
            raise TypeError
    except (ValueError, KeyError, TypeError):
        raise ModelError(f"{path}: manifest is not valid JSON with a 'files' table; re-export the model") from None
    if str(manifest.get("conventions_version")) != cv.CONVENTIONS_VERSION:
        raise ModelError(
            f"{path}: model uses conventions version {manifest.get('conventions_version')!r}, "
            f"this disn needs {cv.CONVENTIONS_VERSION!r}; re-export it with this version"
        )
    for name in MODEL_FILES:
        if name not in files:
            raise ModelError(f"{path}: manifest does not list {name}; re-export the model")
    for name in files:
        if not isinstance(name, str) or Path(name).name != name or name.startswith("."):
            raise ModelError(
                f"{path}: manifest lists {name!r}, not a file name in the model directory; re-export the model"
            )
        f = directory / name
        if not f.is_file():
            raise ModelError(f"{f}: model file missing; reinstall disn or re-export the model")
        entry = files[name]
        if not isinstance(entry, dict) or not isinstance(entry.get("sha256"), str) or "bytes" not in entry:
            raise ModelError(f"{path}: manifest entry for {name} lacks sha256/bytes; re-export the model")
        if f.stat().st_size != entry["bytes"] or sha256_file(f) != entry["sha256"]:
            raise ModelError(
                f"{f}: checksum does not match the manifest (corrupt or altered file); "
                "reinstall disn or re-export the model"
            )
    return manifest


def session_options(threads: int = 0, spinning: bool = True, optimization: str = "all"):
    """The onnxruntime SessionOptions every disn session uses (the benchmarks vary them):
    ``threads`` intra-op threads (0: onnxruntime's default, the physical cores), one inter-op
    thread, quiet logging, intra-op spinning on or off, graph optimisation level
    "disabled" | "basic" | "extended" | "all"."""
    import onnxruntime as ort

    levels = {
        "disabled": ort.GraphOptimizationLevel.ORT_DISABLE_ALL,
        "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
        "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
        "all": ort.GraphOptimizationLevel.ORT_ENABLE_ALL,
    }
    options = ort.SessionOptions()
    options.graph_optimization_level = levels[optimization]
    if threads:
        options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.log_severity_level = 3
    if not spinning:
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return options


def available_providers() -> list[str]:
    import onnxruntime as ort

    return ort.get_available_providers()


@dataclass
class ImageFeatures:
    """The SDF image part's outputs for one image: global_term (1, 1, H) and five map slots,
    each raw (1, C_k, h_k, w_k) or projected (1, H, h_k, w_k); an export with merged maps puts the
    merged ones, projected, on their union grid (1, H, M, M) in the first merged slot, with
    (1, 1, 1, 1) placeholders in the others (the shipped lite0 model: map0 raw (1, 16, 69, 69),
    map1 raw (1, 24, 35, 35), map2 merged (1, 256, 33, 33); see export.onnx_export.SDFImagePart)."""

    arrays: list[np.ndarray]

    def lerp(self, other: ImageFeatures, t: float) -> ImageFeatures:
        """Linear interpolation of features (exact for the projected form: projection is linear)."""
        return ImageFeatures([(1 - t) * a + t * b for a, b in zip(self.arrays, other.arrays)])


def _providers(provider: str) -> list[str]:
    """onnxruntime providers for ``--provider`` (the CPU one as the fallback of any other);
    UsageError when unknown or not in this onnxruntime."""
    import onnxruntime as ort

    name = PROVIDERS.get(provider.lower())
    if name is None:
        raise UsageError(f"--provider {provider!r}: unknown; choose from {', '.join(PROVIDERS)}")
    if name not in ort.get_available_providers():
        raise UsageError(
            f"--provider {provider}: not available in this onnxruntime "
            f"(available: {', '.join(ort.get_available_providers())})"
        )
    return [name] if name == "CPUExecutionProvider" else [name, "CPUExecutionProvider"]


class Model:
    """The three ONNX sessions of a model directory, created once and reused."""

    def __init__(
        self,
        directory: Path | None = None,
        threads: int = 0,
        provider: str = "cpu",
        spinning: bool = True,
        precision: str = "fp32",
    ):
        """``threads``: intra-op threads (0: onnxruntime's default, the physical cores).
        ``spinning``: let idle intra-op threads busy-wait for the next operator (onnxruntime's
        default): reconstructions at 256^3 ran 0.98-1.05x end to end with it on a quiet machine
        (1.02-1.05x on four of five examples);
        off lets the numpy work between calls and any other process have the cores, which is
        faster when something else competes for them (``disn reconstruct --no-spin``;
        docs/PERFORMANCE.md).
        ``precision``: the point part to run, a key of :data:`POINT_FILES` (int8: faster, values
        within ~1e-2 of fp32's; docs/PERFORMANCE.md)."""
        self.directory = Path(directory) if directory else DEFAULT_MODEL_DIR
        if precision not in POINT_FILES:
            raise UsageError(f"--precision {precision!r}: unknown; choose from {', '.join(POINT_FILES)}")
        self.manifest = read_manifest(self.directory)
        self.precision = precision
        #: role -> the file its session was created from
        self.files = {"pose": "pose.onnx", "sdf_image": "sdf_image.onnx", "sdf_points": POINT_FILES[precision]}
        if precision not in available_precisions(self.manifest):
            raise UsageError(
                f"--precision {precision}: {self.directory} has no {precision} point part "
                f"({self.files['sdf_points']}); re-export the model with python -m export.onnx_export"
            )
        providers = _providers(provider)
        self.spinning = bool(spinning)
        #: role ("pose", "sdf_image", "sdf_points") -> onnxruntime session
        self.sessions = self._load_sessions(session_options(threads, spinning), providers)
        self._check_conventions()
        self._read_metadata()
        self._check_inputs()
        self._check_roles()
        self._point_inputs = [i.name for i in self.sessions["sdf_points"].get_inputs()]

    def _path(self, role: str) -> Path:
        """The file of ``role``'s session."""
        return self.directory / self.files[role]

    def _load_sessions(self, options, providers: list[str]) -> dict:
        """One onnxruntime session per role (ModelError when a file does not load)."""
        import onnxruntime as ort

        sessions = {}
        for role in self.files:
            try:
                sessions[role] = ort.InferenceSession(str(self._path(role)), options, providers=providers)
            except Exception as exc:  # onnxruntime raises its own exception types
                raise ModelError(
                    f"{self._path(role)}: cannot load ({str(exc).splitlines()[0]}); re-export the model"
                ) from None
        return sessions

    def _check_conventions(self) -> None:
        """Every loaded file was exported with this disn's conventions."""
        for role, session in self.sessions.items():
            version = session.get_modelmeta().custom_metadata_map.get("conventions_version")
            if version != cv.CONVENTIONS_VERSION:
                raise ModelError(
                    f"{self._path(role)}: conventions metadata {version!r} != "
                    f"{cv.CONVENTIONS_VERSION!r}; re-export it with this disn"
                )

    def _read_metadata(self) -> None:
        """The point part's metadata: image size, intrinsics, variant; the manifest's multiview."""
        meta = self.sessions["sdf_points"].get_modelmeta().custom_metadata_map
        self.metadata = meta
        try:
            self.image_size_px = int(meta.get("image_size_px", cv.IMAGE_SIZE_PX))
            self.K = np.asarray(json.loads(meta["intrinsics"]), dtype=np.float64).reshape(3, 3)
            if not np.isfinite(self.K).all() or self.image_size_px < 16:
                raise ValueError
        except (KeyError, ValueError, TypeError):
            raise ModelError(
                f"{self._path('sdf_points')}: missing or invalid intrinsics / "
                "image_size_px metadata; re-export the model"
            ) from None
        self.variant = meta.get("variant", "two-stream")
        self.multiview = self.manifest.get("multiview", False)
        # a network trained on views re-cropped as the CLI frames its input (models.train
        # --framing) sees that framing with a known camera too (K follows the crop)
        framing = self.manifest.get("input_framing")
        self.reframes_known_cameras = bool(isinstance(framing, dict) and framing.get("reframed"))

    def _check_inputs(self) -> None:
        """Each session takes the graph inputs of its role."""
        expected = {
            "pose": ({"image"}, {"image"}),
            "sdf_image": ({"image"}, {"image"}),
            "sdf_points": ({"points"}, {"points", "K", "RT", "global_term", *(f"map{i}" for i in range(5))}),
        }
        for role, (required, allowed) in expected.items():
            names = {i.name for i in self.sessions[role].get_inputs()}
            if not required <= names <= allowed:
                raise ModelError(
                    f"{self._path(role)}: unexpected inputs {sorted(names)}; not a disn model (re-export it)"
                )

    def _check_roles(self) -> None:
        """Each file is what its role needs (declared role, outputs): a pose file swapped with the
        image part (both take an image) would otherwise load and give nonsense."""
        for role, session in self.sessions.items():
            declared = session.get_modelmeta().custom_metadata_map.get("role")
            outputs = [o.name for o in session.get_outputs()]
            if declared is not None and declared != role:
                raise ModelError(
                    f"{self._path(role)}: declares the role {declared!r}, not {role!r}; "
                    "the model files are mixed up (re-export the model)"
                )
            ok = {
                "pose": outputs == ["RT"],
                "sdf_image": bool(outputs) and outputs[0] == "global_term",
                "sdf_points": len(outputs) == 1,
            }[role]
            if not ok:
                raise ModelError(
                    f"{self._path(role)}: unexpected outputs {outputs} for {role}; "
                    "the model files are mixed up (re-export the model)"
                )

    @staticmethod
    def _nchw(image: np.ndarray) -> np.ndarray:
        """(S, S, 3) float [0, 1] -> (1, 3, S, S) float32."""
        return np.ascontiguousarray(image.transpose(2, 0, 1)[None], dtype=np.float32)

    def estimate_camera(self, image: np.ndarray) -> np.ndarray:
        """(S, S, 3) model-input image -> RT (3, 4) float64 (object frame -> camera)."""
        RT = self.sessions["pose"].run(None, {"image": self._nchw(image)})[0][0]
        return RT.astype(np.float64)

    def encode(self, image: np.ndarray) -> ImageFeatures:
        """(S, S, 3) model-input image -> the SDF image part's outputs."""
        return ImageFeatures(self.sessions["sdf_image"].run(None, {"image": self._nchw(image)}))

    def _point_feeds(self, K: np.ndarray, RT: np.ndarray, features: ImageFeatures) -> dict[str, np.ndarray]:
        """The per-image inputs of the point part by name (an exporter may prune unused ones,
        e.g. the maps of the 'global' variant)."""
        named = {
            "K": np.asarray(K, dtype=np.float32)[None],
            "RT": np.asarray(RT, dtype=np.float32)[None],
            "global_term": features.arrays[0],
            **{f"map{i}": a for i, a in enumerate(features.arrays[1:])},
        }
        return {n: np.ascontiguousarray(named[n], dtype=np.float32) for n in self._point_inputs if n != "points"}

    def sdf(self, points: np.ndarray, K: np.ndarray, RT: np.ndarray, features: ImageFeatures) -> np.ndarray:
        """(N, 3) object-frame points -> (N,) float32 metric SDF (negative inside)."""
        feeds = {"points": np.ascontiguousarray(points, dtype=np.float32), **self._point_feeds(K, RT, features)}
        return self.sessions["sdf_points"].run(None, feeds)[0]

    def sdf_function(self, K: np.ndarray, RT: np.ndarray, features: ImageFeatures):
        """A callable points (N, 3) -> (N,) SDF with the camera and features bound (for the octree).

        The per-image inputs (camera, feature maps) are bound to the session once (onnxruntime
        IO binding) and each call writes into a fresh output array, which saves converting the
        feature maps on every call (~10 ms per call for the slim model).  Falls back to
        :meth:`sdf` when the model's output is not one value per point.  Not re-entrant: use one
        callable per thread.
        """
        session = self.sessions["sdf_points"]
        output = session.get_outputs()[0]
        if len(output.shape) != 1 or "CPUExecutionProvider" != session.get_providers()[0]:
            return lambda points: self.sdf(points, K, RT, features)
        fixed = self._point_feeds(K, RT, features)
        binding = session.io_binding()
        for name, value in fixed.items():
            binding.bind_cpu_input(name, value)
        points_name = "points"

        def sdf_fn(points: np.ndarray, _keep=fixed) -> np.ndarray:  # _keep: bound arrays stay alive
            pts = np.ascontiguousarray(points, dtype=np.float32)
            out = np.empty(len(pts), dtype=np.float32)
            binding.bind_cpu_input(points_name, pts)
            binding.bind_output(output.name, "cpu", 0, np.float32, [len(pts)], out.ctypes.data)
            session.run_with_iobinding(binding)
            return out

        return sdf_fn
