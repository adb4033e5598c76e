"""Reduced precision in the real pipeline: what fp16 and int8 point parts cost in mesh accuracy
and what they save in octree time, on the model under test.

bench_decoder.py measures the point part alone (points/s, max |diff| of the values); what a user
sees is the mesh, and the octree's refinement decisions and the zero crossings both move when
the values do.  Per input, with the camera estimated once by the fp32 model and shared:

    evaluations   points the octree evaluated (reduced precision changes the refinement too)
    octree s      median octree wall time over --runs interleaved rounds (fp32 and the others
                  alternate, so machine drift hits all alike)
    IoU vs fp32   volume IoU of the mesh against the fp32 mesh (110^3 voxels, metrics.volume_iou)
    CD vs fp32    Chamfer x1000 against the fp32 mesh (10k surface samples each)
    CD vs GT      Chamfer x1000 against the input's ground truth (examples/*_gt.ply), when present

Variants (the image part and the camera network stay fp32):
    fp32     the model as exported
    shipped-int8  the model directory's own int8 point part (``--precision int8``: per-channel
             dynamic int8, each stream's first and last layer kept fp32; export.onnx_export)
    fp16     float16 graph, float32 inputs/outputs, GridSample kept float32
    int8     dynamic int8 MatMul/Gemm weights (all layers), one scale per tensor
    int8pc   dynamic int8 (all layers), one scale per output channel

    python bench/bench_precision.py                          # shipped model, 128^3, 8 inputs
    python bench/bench_precision.py --resolution 256 --max-images 5 --runs 3

Needs onnx (the train extra) for the conversions.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.bench_decoder import derived  # noqa: E402
from bench.bench_octree import compare, surface  # noqa: E402
from bench.common import machine_line, make_parser, table  # noqa: E402
from bench.timing import bench_images, default_model, median, short  # noqa: E402

KINDS = ("shipped-int8", "fp16", "int8", "int8pc")


def precision_model(model_dir: Path, kind: str, out_root: Path) -> Path:
    """A copy of a model directory whose sdf_points.onnx is the ``kind`` conversion, with the
    manifest's checksum updated so that runtime.Model accepts it."""
    from disn_cli.runtime import POINT_FILES, manifest_entry

    out = out_root / f"model_{kind}"
    shutil.copytree(model_dir, out)
    manifest = json.loads((out / "manifest.json").read_text())
    # the copy's own int8 part is not this variant's (and derived() may write over its name)
    manifest["files"].pop(POINT_FILES["int8"], None)
    (out / POINT_FILES["int8"]).unlink(missing_ok=True)
    converted = derived(out / "sdf_points.onnx", kind)
    converted.replace(out / "sdf_points.onnx")
    manifest["files"]["sdf_points.onnx"] = manifest_entry(out / "sdf_points.onnx")
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return out


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--model", type=Path, default=None, help="model directory (default: shipped)")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--max-images", type=int, default=8)
    parser.add_argument("--runs", type=int, default=1, help="interleaved timing rounds per input")
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    args = parser.parse_args(argv)

    import trimesh

    from disn_cli import metrics, octree, pipeline
    from disn_cli.runtime import Model

    model_dir = args.model or default_model()
    tmp = Path(tempfile.mkdtemp(prefix="disn_bench_precision_"))
    try:
        models = {"fp32": Model(model_dir)}
        for kind in args.kinds:
            if kind == "shipped-int8":
                models[kind] = Model(model_dir, precision="int8")
            else:
                models[kind] = Model(precision_model(model_dir, kind, tmp))
        opts = pipeline.Options(resolution=args.resolution, color=False)
        rows = []
        for img in bench_images(limit=args.max_images):
            ref_model = models["fp32"]
            prep = pipeline.prepare(img, img.name, opts, ref_model.image_size_px)
            RT = ref_model.estimate_camera(prep.model_rgb)
            features = ref_model.encode(prep.model_rgb)
            grids, seconds, evaluations = {}, {k: [] for k in models}, {}
            for _ in range(args.runs):
                for kind, m in models.items():
                    fn = m.sdf_function(ref_model.K, RT, features)
                    t = time.perf_counter()
                    grid, stats = octree.evaluate_grid(fn, args.resolution, opts.base_resolution, opts.batch_points)
                    seconds[kind].append(time.perf_counter() - t)
                    grids[kind], evaluations[kind] = grid, stats.evaluated_points
            meshes = {k: surface(g) for k, g in grids.items()}
            gt_path = img.with_name(img.stem + "_gt.ply")
            gt = trimesh.load(gt_path, process=False) if gt_path.is_file() else None
            for kind, mesh in meshes.items():
                c = compare(meshes["fp32"], mesh)
                cd_gt = ""
                if gt is not None and mesh is not None:
                    e = metrics.evaluate_meshes(mesh.vertices, mesh.faces, gt.vertices, gt.faces)
                    cd_gt = f"{e['cd_x1000']:.2f}"
                rows.append(
                    [
                        short(img),
                        kind,
                        evaluations[kind],
                        f"{median(seconds[kind]):.3f}",
                        f"{median(seconds['fp32']) / median(seconds[kind]):.2f}x",
                        f"{c['iou']:.4f}",
                        f"{c['cd']:.4f}",
                        cd_gt,
                    ]
                )
            print(f"done {short(img)}", file=sys.stderr, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"# Reduced precision in the octree ({model_dir}, {args.resolution}^3)\n")
    print(machine_line(f"{args.runs} interleaved round(s)") + "\n")
    print(
        table(
            [
                "input",
                "precision",
                "evaluations",
                "octree s",
                "speed-up vs fp32",
                "IoU vs fp32",
                "CD x1000 vs fp32",
                "CD x1000 vs GT",
            ],
            rows,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
