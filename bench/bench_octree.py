"""Octree vs dense on the same network and image: points evaluated, wall time, and how close the
meshes are (identical arrays, volume IoU, Chamfer), thin parts included.

Fields: the analytic sphere / torus / plate models (export/analytic.py: real onnxruntime
sessions, exact SDFs; the plate is 0.024 thick, about 3 cells at 256 and under one at the base
level 32), and the model under test on the bundled examples (default: the shipped
disn_cli/weights when present, else /tmp/slim_random_model - whose random field is not
surface-like, so its octree refines nearly everything).

Methods: "octree" (the default: local slope bound, child certification, surface tracing),
"octree-lipschitz" (bound="lipschitz": the provable global bound, safety factor --safety),
"octree-plain" (lipschitz, prune=False: every node of every child of a refined cell) and
"dense".

    python bench/bench_octree.py                      # analytic 128 + 256, model at 128 + 256
    python bench/bench_octree.py --quick              # analytic, model at 128 on one image
    python bench/bench_octree.py --model DIR --images examples/chair.png --resolutions 256
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, section, table  # noqa: E402
from bench.timing import bench_images, default_model, short  # noqa: E402


def compare(ref, other) -> dict:
    """Closeness of two meshes (Mesh objects or None when a grid held no surface)."""
    from disn_cli import metrics

    if ref is None or other is None:
        return {"identical": ref is None and other is None, "iou": float("nan"), "cd": float("nan")}
    identical = (
        ref.vertices.shape == other.vertices.shape
        and ref.faces.shape == other.faces.shape
        and np.array_equal(ref.vertices, other.vertices)
        and np.array_equal(ref.faces, other.faces)
    )
    if identical:
        return {"identical": True, "iou": 1.0, "cd": 0.0}
    iou = metrics.volume_iou((ref.vertices, ref.faces), (other.vertices, other.faces))
    pa = metrics.sample_surface(ref.vertices, ref.faces, 10000, 0)
    pb = metrics.sample_surface(other.vertices, other.faces, 10000, 0)
    return {"identical": False, "iou": iou, "cd": 1000.0 * metrics.chamfer_distance(pa, pb)}


def surface(grid):
    from disn_cli import mesh
    from disn_cli.errors import MeshError

    try:
        return mesh.extract_surface(grid, 0.0)
    except MeshError:
        return None


def parts(m) -> int | str:
    from disn_cli import mesh

    if m is None:
        return 0
    return int(np.unique(mesh.face_components(m)).size)


def run_field(
    label: str, image: str, sdf_fn, resolutions, batch: int, dense_max: int, safety: float, repeats: int
) -> list[list]:
    from disn_cli import octree

    rows = []
    for res in resolutions:
        results = {}
        methods = [
            ("octree", dict()),
            ("octree-lipschitz", dict(bound="lipschitz", safety_factor=safety)),
            ("octree-plain", dict(bound="lipschitz", safety_factor=safety, prune=False)),
        ]
        if res <= dense_max:
            methods.append(("dense", None))
        for name, kw in methods:
            times = []
            for _ in range(repeats if name != "dense" else 1):
                t = time.perf_counter()
                if kw is None:
                    grid, stats = octree.evaluate_dense(sdf_fn, res, batch)
                else:
                    grid, stats = octree.evaluate_grid(sdf_fn, res, batch_points=batch, **kw)
                times.append(time.perf_counter() - t)
            results[name] = (float(np.median(times)), stats, surface(grid), grid > 0)
            del grid
        ref_name = "dense" if "dense" in results else "octree-plain"
        ref_sec, ref_stats, ref_mesh, ref_sign = results[ref_name]
        for name, (sec, stats, m, sign) in results.items():
            c = compare(ref_mesh, m)
            rows.append(
                [
                    label,
                    image,
                    res,
                    name,
                    stats.evaluated_points,
                    f"{stats.dense_points / stats.evaluated_points:.1f}x",
                    sec,
                    f"{results['dense'][0] / sec:.1f}x" if "dense" in results else "-",
                    f"{stats.bookkeeping_seconds:.3f}",
                    int((sign != ref_sign).sum()),
                    "yes" if c["identical"] else "no",
                    f"{c['iou']:.4f}",
                    f"{c['cd']:.4f}",
                    parts(m),
                    m.n_faces if m is not None else 0,
                ]
            )
        print(f"  done: {label} {image} {res}", file=sys.stderr)
    return rows


HEADERS = [
    "field",
    "image",
    "cells",
    "method",
    "evaluated",
    "fewer than dense",
    "seconds",
    "less time than dense",
    "bookkeeping s",
    "nodes of other sign",
    "identical mesh",
    "volume IoU",
    "CD x1000",
    "parts",
    "faces",
]
RUNTIME_HEADERS = ["image", "cells", "intra-op spinning", "IO binding (sdf_function)", "octree seconds"]


def _arguments(argv):
    p = make_parser(__doc__)
    p.add_argument("--model", type=Path, default=None, help="model under test (default: shipped, else slim random)")
    p.add_argument("--images", type=Path, nargs="*", default=None, help="inputs for the model (default: examples)")
    p.add_argument("--max-images", type=int, default=2, help="at most this many model inputs (dense 256 is slow)")
    p.add_argument("--resolutions", type=int, nargs="+", default=[128, 256])
    p.add_argument("--dense-max", type=int, default=256, help="largest resolution evaluated densely for the model")
    p.add_argument("--batch-points", type=int, default=8192)
    p.add_argument("--safety", type=float, default=1.5, help="safety factor of the lipschitz methods")
    p.add_argument("--repeats", type=int, default=3, help="repeats of the analytic octree runs (median)")
    p.add_argument("--no-analytic", action="store_true")
    p.add_argument(
        "--runtime-options",
        action="store_true",
        help="also time the model's octree with spinning on/off and IO binding on/off",
    )
    p.add_argument("--quick", action="store_true", help="model at 128 only, one image")
    args = p.parse_args(argv)
    if args.quick:
        args.max_images = 1
    return args


def _analytic_rows(args, tmp: Path) -> list[list]:
    from disn_cli.runtime import Model
    from export.analytic import make_analytic_model

    rows = []
    for shape in ("sphere", "torus", "plate"):
        m = Model(make_analytic_model(tmp / shape, shape))
        blank = np.zeros((m.image_size_px, m.image_size_px, 3), np.float32)
        fn = m.sdf_function(m.K, m.estimate_camera(blank), m.encode(blank))
        rows += run_field(
            f"analytic {shape}", "-", fn, args.resolutions, args.batch_points, 10**9, args.safety, args.repeats
        )
    return rows


def _runtime_rows(args, model_dir: Path, image: Path, image_size_px: int, res: int) -> list[list]:
    """The runtime's choices (spinning, IO binding) on the real octree, numpy work between calls
    included: interleaved, median of 2."""
    from bench.timing import interleaved, median
    from disn_cli import octree, pipeline
    from disn_cli.runtime import Model

    prepared = pipeline.prepare(image, str(image), pipeline.Options(), image_size_px)
    fns = {}
    for spinning in (False, True):
        m = Model(model_dir, spinning=spinning)
        RT = m.estimate_camera(prepared.model_rgb)
        feats = m.encode(prepared.model_rgb)
        fns[(spinning, True)] = m.sdf_function(m.K, RT, feats)
        fns[(spinning, False)] = lambda p, m=m, RT=RT, feats=feats: m.sdf(p, m.K, RT, feats)
    times = interleaved(
        {k: (lambda fn=fn: octree.evaluate_grid(fn, res, batch_points=args.batch_points)) for k, fn in fns.items()},
        rounds=2,
        warmup=0,
    )
    return [
        [short(image), res, "on (default)" if spinning else "off", "yes (default)" if bound else "no", median(t)]
        for (spinning, bound), t in times.items()
    ]


def main(argv=None) -> int:
    args = _arguments(argv)
    model_res = [128] if args.quick else args.resolutions

    from disn_cli import octree, pipeline
    from disn_cli.runtime import Model

    tmp = Path(tempfile.mkdtemp(prefix="disn_bench_octree_"))
    rows = [] if args.no_analytic else _analytic_rows(args, tmp)
    model_dir = args.model or default_model()
    images = args.images if args.images else bench_images(shared=False)
    images = images[: args.max_images]
    model = Model(model_dir)
    options = pipeline.Options()
    for path in images:
        prepared = pipeline.prepare(path, str(path), options, model.image_size_px)
        RT = model.estimate_camera(prepared.model_rgb)
        fn = model.sdf_function(model.K, RT, model.encode(prepared.model_rgb))
        rows += run_field(
            short(model_dir), short(path), fn, model_res, args.batch_points, args.dense_max, args.safety, 1
        )
    runtime_rows = []
    if args.runtime_options and images:
        runtime_rows = _runtime_rows(args, model_dir, images[0], model.image_size_px, model_res[0])

    print(machine_line())
    print(
        f"Octree base {octree.DEFAULT_BASE_RESOLUTION} cells; octree: local bound (safety "
        f"{octree.LOCAL_SAFETY_FACTOR}, finest {octree.FINEST_SAFETY_FACTOR}); "
        f"lipschitz methods: safety factor {args.safety}; "
        f"{args.batch_points} points per call; mesh and sign columns compare with the dense grid "
        "of the same field (else with octree-plain).\n"
    )
    print(table(HEADERS, rows))
    if runtime_rows:
        print(
            "\n"
            + section("Runtime options on the model's octree (interleaved, median of 2)", RUNTIME_HEADERS, runtime_rows)
        )
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
