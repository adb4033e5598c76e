"""SDF point-part variants for the benchmarks: the shipped export plus alternative ONNX forms of
the very same network and parameters, so that speed can be compared on equal terms.

    shipped  export/onnx_export.py's SDFPointPart as exported (merge=SHIPPED_MERGE, "lattice"):
             2-D fused Gemms, conv2-conv5 projected to the decoder width and merged into one
             129^2 map on their union grid, conv1 sampled raw (one small extra Gemm)
    separate the form shipped before model 0.4.1: maps with fewer than H/2 channels sampled
             raw (one extra Gemm), the others projected and sampled one by one
    merged   the separate split with the projected maps merged into one map on their union grid
             (merge=True: one GridSample of H channels instead of one per projected map)
    merged3  conv1-2 raw, conv3-5 projected and merged (a larger union map, 61^2 for the slim
             model, fewer raw channels)
    plain    unfactorised: raw feature maps sampled, concatenated, one Linear (the paper's form)
    fast2d   the same 2-D form with every map projected and sampled one by one (raw=()): the
             form of disn 0.1.0, 5 x H channels per point
    rawall   the same 2-D form with every map sampled raw (raw = all five): fewer channels
             sampled (sum C_k instead of H per projected map), a larger per-point Gemm
    transposed  the separate split in a (channels, points) layout: every layer is W @ X (+ C),
             GridSample's (C, N) output feeds the Gemms directly, no activation transposes

Every variant reads the same inputs as the shipped one except ``plain``, which needs the raw
global feature and raw maps (its own image part is exported alongside).  Torch and onnx are
needed (the train extra); the CLI itself never imports this.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from disn_cli import conventions as cv  # noqa: E402
from export.onnx_export import (  # noqa: E402
    N_MAPS,
    SHIPPED_MERGE,
    SDFImagePart,
    SDFPointPart,
    map_split,
    merged_map_indices,
    raw_map_indices,
)
from models.networks import SDFNet  # noqa: E402
from models.train import TrainConfig, load_checkpoint, network_configs  # noqa: E402

MAP_NAMES = [f"map{i}" for i in range(N_MAPS)]
OPSET = 17


def slim_network(checkpoint: Path | None = None, seed: int = 0) -> SDFNet:
    """The shipped slim architecture: from a checkpoint, or random weights (seeded) without one."""
    if checkpoint is not None:
        from models.train import build_models

        net, _ = build_models(load_checkpoint(checkpoint))
        return net
    sdf_cfg, _ = network_configs(TrainConfig(preset="slim"))
    torch.manual_seed(seed)
    net = SDFNet(sdf_cfg)
    # random BatchNorm statistics, so that features are not all alike
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    return net.eval()


class PlainImagePart(nn.Module):
    def __init__(self, net: SDFNet):
        super().__init__()
        self.net = net

    def forward(self, image):
        g, maps = self.net.image_features(image)
        return (g, *maps)


class PlainPointPart(nn.Module):
    """points (N, 3), K, RT, global (1, G), raw maps -> (N,) SDF: decode_plain."""

    def __init__(self, net: SDFNet):
        super().__init__()
        self.net = net

    def forward(self, points, K, RT, g, map0, map1, map2, map3, map4):
        out = self.net.decode_plain(g, [map0, map1, map2, map3, map4], K, RT, points[None])
        return SDFNet.to_sdf(out, self.net.config.variant)[0]


def Fast2DPointPart(net: SDFNet) -> SDFPointPart:  # noqa: N802 - a form, named like the classes
    """The shipped point part with every local map projected (no raw sampling), one by one."""
    return SDFPointPart(net, raw=())


def RawAllPointPart(net: SDFNet) -> SDFPointPart:  # noqa: N802 - a form, named like the classes
    """The shipped point part with every local map sampled raw (no projected map)."""
    return SDFPointPart(net, raw=tuple(range(N_MAPS)))


class TransposedPointPart(nn.Module):
    """The separate split (raw maps as in export.onnx_export.raw_map_indices) with activations as
    (channels, N): each Linear is addmm(bias column, W, X), the feature terms are Gemm C inputs
    of shape (H, N) or (H, 1).  two-stream only (the shipped variant)."""

    def __init__(self, net: SDFNet):
        super().__init__()
        assert net.config.variant == "two-stream"
        self.net = net
        separate = SDFPointPart(net)
        self.raw = separate.raw
        # (H, raw channels + 1): the separate form's raw weight blocks and bias row, transposed
        self.register_buffer("raw_weight", separate.raw_weight.t().contiguous(), persistent=False)

    @staticmethod
    def _mlp(seq, x):
        for m in seq:
            x = torch.addmm(m.bias[:, None], m.weight, x) if isinstance(m, nn.Linear) else torch.relu(x)
        return x

    def _stream(self, stream, points_t, term):
        p = self._mlp(stream.point_mlp, points_t)
        h = torch.relu(torch.addmm(term, stream.first.weight[:, : stream.point_dim], p))
        return self._mlp(stream.rest, h)

    def forward(self, points, K, RT, global_term, map0, map1, map2, map3, map4):
        net = self.net
        cam = points @ RT[0, :, :3].t() + RT[0, :, 3]
        uvw = cam @ K[0].t()
        uv = uvw[:, :2] / uvw[:, 2:3].clamp(min=1e-6)
        grid = (uv * (2.0 / float(net.config.image_size_px)) - 1.0).clamp(-1.0, 1.0).reshape(1, 1, -1, 2)
        projected, raw = 0, []
        for k, m in enumerate((map0, map1, map2, map3, map4)):
            sample = torch.nn.functional.grid_sample(m, grid, mode="bilinear", align_corners=False)
            sample = sample.reshape(m.shape[1], -1)  # (C, N): GridSample's own layout
            if k in self.raw:
                raw.append(sample)
            else:
                projected = projected + sample
        raw_cat = torch.cat([*raw, torch.ones_like(raw[0][:1])], 0)  # (raw channels + 1, N)
        local = torch.addmm(projected, self.raw_weight, raw_cat)  # (H, N)
        points_t = points.t()
        stream = net.global_stream
        out = self._stream(stream, points_t, global_term.reshape(-1, 1) + stream.first.bias[:, None])
        out = out + self._stream(net.local_stream, points_t, local)
        return out.reshape(-1) / cv.SDF_SCALE


def _export(module, args, path: Path, inputs, outputs, dynamic) -> None:
    module.eval()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            module,
            args,
            str(path),
            input_names=inputs,
            output_names=outputs,
            dynamic_axes=dynamic,
            opset_version=OPSET,
            dynamo=False,
        )


def export_variants(
    net: SDFNet,
    out: Path,
    names=("shipped", "separate", "merged", "merged3", "plain", "fast2d", "rawall", "transposed"),
) -> dict[str, dict]:
    """Export the point part of ``net`` in each form to ``out``; returns
    {name: {"image": image-part path, "points": point-part path}}."""
    out.mkdir(parents=True, exist_ok=True)
    size = net.config.image_size_px
    image = torch.rand(1, 3, size, size)
    K = torch.tensor(cv.intrinsics(size), dtype=torch.float32)[None]
    from disn_cli import camera

    _, RT = camera.from_r2n2(40, 25, 0, 0.8, image_size=size, object_scale=cv.VIEW_SCALE)
    RT = torch.tensor(RT, dtype=torch.float32)[None]
    points = torch.rand(1000, 3) * 2 - 1
    dyn = {"points": {0: "n"}, "sdf": {0: "n"}}
    paths = {}
    with torch.no_grad():
        fast_image = out / "sdf_image_fast.onnx"
        _export(SDFImagePart(net), (image,), fast_image, ["image"], ["global_term", *MAP_NAMES], None)
        feats = SDFImagePart(net)(image)
        projected_image = out / "sdf_image_projected.onnx"
        _export(SDFImagePart(net, raw=()), (image,), projected_image, ["image"], ["global_term", *MAP_NAMES], None)
        projected = SDFImagePart(net, raw=())(image)
        merged_image = out / "sdf_image_merged.onnx"
        _export(SDFImagePart(net, merge=True), (image,), merged_image, ["image"], ["global_term", *MAP_NAMES], None)
        merged = SDFImagePart(net, merge=True)(image)
        shipped_image = out / "sdf_image_shipped.onnx"
        _export(
            SDFImagePart(net, merge=SHIPPED_MERGE),
            (image,),
            shipped_image,
            ["image"],
            ["global_term", *MAP_NAMES],
            None,
        )
        shipped = SDFImagePart(net, merge=SHIPPED_MERGE)(image)
        for name in names:
            p = out / f"sdf_points_{name}.onnx"
            if name == "plain":
                plain_image = out / "sdf_image_plain.onnx"
                _export(PlainImagePart(net), (image,), plain_image, ["image"], ["global_term", *MAP_NAMES], None)
                raw = PlainImagePart(net)(image)
                _export(
                    PlainPointPart(net),
                    (points, K, RT, *raw),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": plain_image, "points": p}
                continue
            if name == "shipped":
                _export(
                    SDFPointPart(net, merge=SHIPPED_MERGE),
                    (points, K, RT, *shipped),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": shipped_image, "points": p}
            elif name in ("separate", "transposed"):
                part = SDFPointPart(net) if name == "separate" else TransposedPointPart(net)
                _export(
                    part, (points, K, RT, *feats), p, ["points", "K", "RT", "global_term", *MAP_NAMES], ["sdf"], dyn
                )
                paths[name] = {"image": fast_image, "points": p}
            elif name == "merged":
                _export(
                    SDFPointPart(net, merge=True),
                    (points, K, RT, *merged),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": merged_image, "points": p}
            elif name == "merged3":
                raw3 = tuple(k for k in raw_map_indices(net) if k < 2)
                m3_image = out / "sdf_image_merged3.onnx"
                part3 = SDFImagePart(net, raw=raw3, merge=True)
                _export(part3, (image,), m3_image, ["image"], ["global_term", *MAP_NAMES], None)
                _export(
                    SDFPointPart(net, raw=raw3, merge=True),
                    (points, K, RT, *part3(image)),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": m3_image, "points": p}
            elif name == "rawall":
                raw_image = out / "sdf_image_rawall.onnx"
                every = tuple(range(N_MAPS))
                _export(SDFImagePart(net, raw=every), (image,), raw_image, ["image"], ["global_term", *MAP_NAMES], None)
                _export(
                    RawAllPointPart(net),
                    (points, K, RT, *SDFImagePart(net, raw=every)(image)),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": raw_image, "points": p}
            else:
                _export(
                    Fast2DPointPart(net),
                    (points, K, RT, *projected),
                    p,
                    ["points", "K", "RT", "global_term", *MAP_NAMES],
                    ["sdf"],
                    dyn,
                )
                paths[name] = {"image": projected_image, "points": p}
    (out / "variants.json").write_text(json.dumps({k: {a: str(b) for a, b in v.items()} for k, v in paths.items()}))
    return paths


def matmul_flops_per_point(onnx_path: Path) -> int:
    """FLOPs per query point of the MatMul / Gemm nodes with a constant weight (2 x K x M each).

    Per-image constants and the 3x3 camera products are ignored (they are not per-point work
    that scales with the network width, and they are negligible)."""
    import onnx
    from onnx import numpy_helper

    model = onnx.load(str(onnx_path))
    consts = {t.name: numpy_helper.to_array(t).shape for t in model.graph.initializer}
    for n in model.graph.node:
        if n.op_type == "Constant":
            for a in n.attribute:
                if a.name == "value":
                    consts[n.output[0]] = tuple(a.t.dims)
    flops = 0
    for n in model.graph.node:
        if n.op_type in ("MatMul", "Gemm") and len(n.input) >= 2:
            # the weight is B in the (points, channels) forms, A in the transposed one
            weight = n.input[1] if n.input[1] in consts else n.input[0]
            shape = consts.get(weight, ())
            if len(shape) == 2:
                flops += 2 * int(shape[0]) * int(shape[1])
    return flops


def sample_flops_per_point(net: SDFNet, form: str) -> int:
    """Bilinear-sampling multiply-adds per point (2 FLOPs x 4 corners x channels sampled):
    form "plain" and "rawall" sample every raw channel, "fast2d" every map projected to the
    decoder width, "separate" and "transposed" the raw maps of
    export.onnx_export.raw_map_indices and the others projected, "merged" (and "merged3")
    the raw maps and one merged map of the decoder width, "shipped" the maps left out of the
    lattice merge raw and one merged map."""
    enc = net.config.encoder
    width = net.config.decoder_widths[0]
    if form in ("plain", "rawall"):
        return 2 * 4 * enc.local_dim
    raw = {"fast2d": ()}.get(form, raw_map_indices(net))
    if form == "merged3":
        raw = tuple(k for k in raw if k < 2)
    merged = merged_map_indices(net, raw) if form in ("merged", "merged3") else ()
    if form == "shipped":
        raw, merged = map_split(net, raw, SHIPPED_MERGE)
    channels = sum(c if k in raw else width for k, c in enumerate(enc.widths) if k not in merged[1:])
    return 2 * 4 * channels


def inputs_for(session, image_session, image: np.ndarray, K: np.ndarray, RT: np.ndarray) -> dict:
    """The per-image inputs of a point part (everything but the points)."""
    named = dict(zip((o.name for o in image_session.get_outputs()), image_session.run(None, {"image": image})))
    named.update(K=K.astype(np.float32)[None], RT=RT.astype(np.float32)[None])
    # by name: an export prunes the inputs it does not use (merged maps' placeholders)
    return {i.name: named[i.name] for i in session.get_inputs() if i.name != "points"}
