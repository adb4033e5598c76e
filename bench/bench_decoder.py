"""Decoder throughput: points/s and achieved GFLOP/s of the SDF point part, against the peak that
onnxruntime's own MatMul reaches on the same cores and threads, measured in the same run.

Forms compared (same network, same parameters; see bench/variants.py):
    shipped   export/onnx_export.py's point part as exported (split weights; conv2-conv5
              projected and merged into one map, conv1 sampled raw; 2-D activations, feature
              terms fused into the Gemms)
    separate  the form shipped up to model 0.4.0: small maps sampled raw, the others
              projected, each map sampled apart
    merged    the separate form with the projected maps merged into one map on their union grid
    merged3   conv1-2 raw, conv3-5 projected and merged
    plain     unfactorised (concatenate, one Linear), with its own raw-feature image part
    fast2d    the separate form with every map projected (the form of disn 0.1.0)
    rawall    the separate form with every map sampled raw (fewer channels, a larger Gemm)
    transposed  the separate split with (channels, points) activations (no transposes)
    *-fp16    the same graph converted to float16 (inputs/outputs kept float32)
    *-int8    dynamic int8 quantisation of the MatMul weights (onnxruntime.quantization)
and session options (graph optimisation level, intra-op threads, spinning, IO binding) and
the batch size (points per call).

    python bench/bench_decoder.py                  # slim architecture, random weights (seed 0)
    python bench/bench_decoder.py --checkpoint runs/default/checkpoint.pt --quick

Needs torch and onnx (the train extra).  Deterministic inputs; timings are medians.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, section  # noqa: E402
from bench.timing import interleaved, median  # noqa: E402


def _session(path, threads=0, level="all", spinning=True):
    import onnxruntime as ort

    from disn_cli.runtime import session_options

    return ort.InferenceSession(
        str(path), session_options(threads, spinning, level), providers=["CPUExecutionProvider"]
    )


def _points(n: int, seed: int = 0) -> np.ndarray:
    return (np.random.default_rng(seed).random((n, 3)) * 2.1 - 1.05).astype(np.float32)


def _matmul_model(streams: list[list[tuple[int, int]]], relu: bool):
    """Parallel chains of Gemm (+ReLU) nodes with the given (K, M) weights, all reading x (n, K0);
    their outputs are summed (like the decoder's streams)."""
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(0)
    nodes, inits, ends = [], [], []
    for si, shapes in enumerate(streams):
        prev = "x"
        for i, (k, m) in enumerate(shapes):
            w, b, out = f"w{si}_{i}", f"b{si}_{i}", f"h{si}_{i}"
            inits += [
                numpy_helper.from_array((rng.standard_normal((k, m)) / np.sqrt(k)).astype(np.float32), w),
                numpy_helper.from_array(np.zeros(m, np.float32), b),
            ]
            nodes.append(helper.make_node("Gemm", [prev, w, b], [out]))
            if relu and i < len(shapes) - 1:
                nodes.append(helper.make_node("Relu", [out], [f"r{si}_{i}"]))
                out = f"r{si}_{i}"
            prev = out
        ends.append(prev)
    total = ends[0]
    for i, e in enumerate(ends[1:]):
        nodes.append(helper.make_node("Add", [total, e], [f"sum{i}"]))
        total = f"sum{i}"
    nodes.append(helper.make_node("Identity", [total], ["y"]))
    k0, m_last = streams[0][0][0], streams[0][-1][1]
    graph = helper.make_graph(
        nodes,
        "matmul_peak",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["n", k0])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["n", m_last])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    return model


def matmul_runner(streams, n: int, threads: int, relu: bool = False):
    """(callable running onnxruntime Gemm chains on n rows, FLOPs per call); see _matmul_model."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    if threads:
        so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.log_severity_level = 3
    s = ort.InferenceSession(_matmul_model(streams, relu).SerializeToString(), so, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(1).standard_normal((n, streams[0][0][0])).astype(np.float32)
    return (lambda: s.run(None, {"x": x})), 2.0 * n * sum(k * m for shapes in streams for k, m in shapes)


def decoder_shapes(net) -> list[list[tuple[int, int]]]:
    """Per stream, (K, M) of every per-point Linear of the fast form (for the MLP-only bound)."""
    streams = []
    for stream in (net.global_stream, net.local_stream):
        if stream is None:
            continue
        shapes = [(m.in_features, m.out_features) for m in stream.point_mlp if hasattr(m, "weight")]
        shapes.append((stream.point_dim, stream.first.out_features))
        shapes += [(m.in_features, m.out_features) for m in stream.rest if hasattr(m, "weight")]
        streams.append(shapes)
    return streams


def op_profile(path: Path, feeds: dict, threads: int, runs: int = 3) -> dict[str, float]:
    """Milliseconds per run by operator type (onnxruntime's profiler), for one point part."""
    import json
    from collections import defaultdict

    import onnxruntime as ort

    so = ort.SessionOptions()
    so.enable_profiling = True
    so.profile_file_prefix = str(path.with_suffix("")) + "_profile"
    if threads:
        so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.log_severity_level = 3
    s = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    for _ in range(runs):
        s.run(None, feeds)
    events = json.loads(Path(s.end_profiling()).read_text())
    per_op = defaultdict(float)
    for e in events:
        if e.get("cat") == "Node" and e.get("name", "").endswith("_kernel_time"):
            per_op[e["args"]["op_name"]] += e["dur"] / 1000.0 / runs
    return dict(sorted(per_op.items(), key=lambda kv: -kv[1]))


def derived(path: Path, kind: str) -> Path:
    """fp16 / int8 (per-tensor) / int8pc (per-channel) copies of a point part, next to it."""
    import onnx

    out = path.with_name(path.stem + f"_{kind}.onnx")
    if kind == "fp16":
        from onnxruntime.transformers.float16 import convert_float_to_float16

        model = convert_float_to_float16(onnx.load(str(path)), keep_io_types=True, op_block_list=["GridSample"])
        onnx.save(model, str(out))
    elif kind in ("int8", "int8pc"):
        from onnxruntime.quantization import QuantType, quantize_dynamic

        # int8: one scale per weight tensor; int8pc: one per output channel
        quantize_dynamic(
            str(path),
            str(out),
            weight_type=QuantType.QInt8,
            per_channel=kind == "int8pc",
            op_types_to_quantize=["MatMul", "Gemm"],
        )
    else:
        raise ValueError(f"unknown precision {kind!r}: fp16 | int8 | int8pc")
    return out


FORM_HEADERS = [
    "form",
    "points/s",
    "MatMul FLOP/point",
    "sampling FLOP/point",
    "GFLOP/s (MatMul)",
    "of peak",
    "max |diff| / max |sdf| vs shipped",
]
PROFILED = ("shipped", "separate", "merged", "merged3", "fast2d", "plain", "rawall", "transposed")
#: the forms of the session-option, IO-binding and batch-size tables
OPTION_FORMS = ("shipped", "fast2d")


def _arguments(argv):
    p = make_parser(__doc__)
    p.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="training checkpoint (default: the slim architecture with random weights, seed 0)",
    )
    p.add_argument("--points", type=int, default=8192, help="points per call for the variant table")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--batches", type=int, nargs="+", default=[2048, 4096, 8192, 16384, 32768])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 0], help="0 = onnxruntime default (all cores)")
    p.add_argument("--quick", action="store_true", help="fewer repeats and rows (for development)")
    args = p.parse_args(argv)
    if args.quick:
        args.repeats = 2
        args.batches = [4096, 8192, 32768]
    return args


def _build_forms(net, tmp: Path) -> tuple[dict, dict]:
    """(variant paths, forms): every exported variant plus fp16 / int8 copies of two of them."""
    from bench.variants import export_variants

    paths = export_variants(net, tmp)
    forms = {name: p for name, p in paths.items()}
    for base in OPTION_FORMS:
        for kind in ("fp16", "int8"):
            try:
                forms[f"{base}-{kind}"] = {
                    "image": paths[base]["image"],
                    "points": derived(paths[base]["points"], kind),
                }
            except Exception as exc:  # a conversion tool missing or failing is a result too
                print(f"note: {base}-{kind} not built ({type(exc).__name__}: {exc})", file=sys.stderr)
    return paths, forms


def _forms_sections(args, net, paths, forms, feeds_for) -> tuple[list[str], dict]:
    """The MatMul reference and every form, in the same interleaved rounds; returns the two
    sections and each form's feeds."""
    from bench.variants import matmul_flops_per_point, sample_flops_per_point

    th = args.threads[-1]
    sessions, feeds_all, outs = {}, {}, {}
    for name, form in forms.items():
        sessions[name] = _session(form["points"], th)
        feeds_all[name] = feeds_for(sessions[name], form, args.points)
        outs[name] = sessions[name].run(None, feeds_all[name])[0]
    cands = {name: (lambda s=sessions[name], f=feeds_all[name]: s.run(None, f)) for name in forms}
    # the MatMul reference, in the same rounds: one 256x256 Gemm (the peak) and the decoder's own
    # Gemm+ReLU chains without the sampling (the MLP-only bound)
    shapes = decoder_shapes(net)
    refs = {}
    for threads in args.threads:
        refs[("peak", threads)] = matmul_runner([[(256, 256)]], args.points, threads)
        refs[("chain", threads)] = matmul_runner(shapes, args.points, threads, relu=True)
        for key, (fn, _) in refs.items():
            cands[key] = fn
    times = interleaved(cands, args.repeats)
    peaks = {}
    peak_rows = []
    for threads in args.threads:
        peaks[threads] = refs[("peak", threads)][1] / median(times[("peak", threads)]) / 1e9
        chain = refs[("chain", threads)][1] / median(times[("chain", threads)]) / 1e9
        peak_rows.append([threads or "all", peaks[threads], chain])
    ref_out = outs["shipped"]
    rows = []
    for name in forms:
        pps = args.points / median(times[name])
        flops = matmul_flops_per_point(paths[name.split("-")[0]]["points"])
        gflops = flops * pps / 1e9
        err = float(np.abs(outs[name] - ref_out).max() / max(float(np.abs(ref_out).max()), 1e-12))
        sample = sample_flops_per_point(net, name.split("-")[0])
        rows.append([name, round(pps), flops, sample, gflops, f"{100 * gflops / peaks[th]:.0f}%", f"{err:.1e}"])
    peak_headers = ["threads", "Gemm 256x256 GFLOP/s (peak)", "decoder's Gemm+ReLU chains GFLOP/s (MLP only)"]
    return [
        section("onnxruntime MatMul reference (same rounds as the forms below)", peak_headers, peak_rows),
        section(f"Point part forms ({th or 'all'} threads)", FORM_HEADERS, rows),
    ], feeds_all


def _profile_section(forms, feeds_all, th) -> str:
    rows = []
    for name in PROFILED:
        prof = op_profile(forms[name]["points"], feeds_all[name], th)
        total = sum(prof.values())
        top = [f"{op} {100 * ms / total:.0f}%" for op, ms in list(prof.items())[:6]]
        rows.append([name, total, ", ".join(top)])
    title = "Where the time goes (onnxruntime profiler, kernel time per call by operator type)"
    return section(title, ["form", "ms per call", "largest operator types"], rows)


def _options_section(args, forms, feeds_for) -> str:
    cands = {}
    for name in OPTION_FORMS:
        form = forms[name]
        for level in ("basic", "extended", "all"):
            for threads in args.threads:
                for spinning in (True, False) if level == "all" else (True,):
                    s = _session(form["points"], threads, level, spinning)
                    f = feeds_for(s, form, args.points)
                    key = (name, level, threads or "all", "on" if spinning else "off")
                    cands[key] = lambda s=s, f=f: s.run(None, f)
    times = interleaved(cands, args.repeats)
    rows = [[*key, round(args.points / median(t))] for key, t in times.items()]
    headers = ["form", "graph optimisation", "intra-op threads", "spinning", "points/s"]
    return section("Session options", headers, rows)


def _iobinding_section(args, forms, feeds_for, th) -> str:
    cands = {}
    keep = []
    for name in OPTION_FORMS:
        form = forms[name]
        s = _session(form["points"], th)
        f = feeds_for(s, form, args.points)
        binding = s.io_binding()
        for k, v in f.items():
            binding.bind_cpu_input(k, v)
        out = np.empty(args.points, dtype=np.float32)
        binding.bind_output("sdf", "cpu", 0, np.float32, list(out.shape), out.ctypes.data)
        keep.append(out)
        cands[(name, "run")] = lambda s=s, f=f: s.run(None, f)
        cands[(name, "iobinding")] = lambda s=s, b=binding: s.run_with_iobinding(b)
    times = interleaved(cands, args.repeats)
    rows = [
        [
            name,
            round(args.points / median(times[(name, "run")])),
            round(args.points / median(times[(name, "iobinding")])),
        ]
        for name in OPTION_FORMS
    ]
    title = "IO binding (inputs bound once, output into a pre-allocated array)"
    return section(title, ["form", "run(): points/s", "run_with_iobinding(): points/s"], rows)


def _batch_section(args, forms, feeds_for, th) -> str:
    """The same points in calls of each size."""
    total = max(args.batches)
    pts = _points(total)
    cands = {}
    for name in OPTION_FORMS:
        form = forms[name]
        s = _session(form["points"], th)
        f = feeds_for(s, form, 1)

        def run_all(s=s, f=f, n=0):
            for start in range(0, total, n):
                f["points"] = pts[start : start + n]
                s.run(None, f)

        for n in args.batches:
            cands[(name, n)] = lambda run_all=run_all, n=n: run_all(n=n)
    times = interleaved(cands, max(2, args.repeats // 2))
    rows = [[name, n, round(total / median(times[(name, n)]))] for (name, n) in cands]
    title = f"Points per call ({total} points in calls of each size)"
    return section(title, ["form", "batch points", "points/s"], rows)


def main(argv=None) -> int:
    args = _arguments(argv)

    import onnxruntime as ort

    from bench.variants import inputs_for, slim_network
    from disn_cli import camera
    from disn_cli import conventions as cv

    net = slim_network(args.checkpoint)
    size = net.config.image_size_px
    K = cv.intrinsics(size)
    _, RT = camera.from_r2n2(40, 25, 0, 0.8, image_size=size, object_scale=cv.VIEW_SCALE)
    image = np.random.default_rng(2).random((1, 3, size, size), dtype=np.float32)
    tmp = Path(tempfile.mkdtemp(prefix="disn_bench_decoder_"))
    paths, forms = _build_forms(net, tmp)
    image_sessions = {p["image"]: _session(p["image"]) for p in forms.values()}

    def feeds_for(session, form, n):
        feeds = inputs_for(session, image_sessions[form["image"]], image, K, RT)
        feeds["points"] = _points(n)
        return feeds

    network_note = f"checkpoint {args.checkpoint}" if args.checkpoint else "slim architecture, random weights (seed 0)"
    th = args.threads[-1]
    lines = [
        machine_line(f"onnxruntime {ort.__version__}"),
        f"Network: {network_note}; {args.points} points per call; median of {args.repeats}",
        "",
    ]
    form_sections, feeds_all = _forms_sections(args, net, paths, forms, feeds_for)
    lines += form_sections
    lines.append(_profile_section(forms, feeds_all, th))
    lines.append(_options_section(args, forms, feeds_for))
    lines.append(_iobinding_section(args, forms, feeds_for, th))
    lines.append(_batch_section(args, forms, feeds_for, th))
    print("\n".join(lines))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
