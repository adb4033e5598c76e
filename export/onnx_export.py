"""torch -> ONNX export of the pose and SDF networks, with metadata and a sha256 manifest.

Files written to OUT (the shipped default goes to disn_cli/weights/):
    pose.onnx        image (1, 3, S, S) -> RT (1, 3, 4)   [K is fixed: see metadata]
    sdf_image.onnx   image (1, 3, S, S) -> global_term (1, 1, H), map0..map4: the fast form's
                     per-image part, raw or projected feature maps; with the shipped
                     merge="lattice" and the lite0 encoder, map0 and map1 raw (1, 16, 69, 69)
                     and (1, 24, 35, 35), map2 the merged map (1, H, 33, 33), map3-map4
                     (1, 1, 1, 1) placeholders (the slim encoder: map0 raw 137^2, map1 merged 129^2)
    sdf_points.onnx  points (N, 3), RT (1, 3, 4), global_term, map0..map4 -> sdf (N,)
                     metric SDF (object units, negative inside; binary: logit difference)
    sdf_points_int8.onnx  the same point part with int8 weights (``--precision int8``; see
                     :func:`quantize_point_part`)
    manifest.json    model version, files with sha256 and size, conventions version

    python -m export.onnx_export --checkpoint runs/default/checkpoint.pt --out disn_cli/weights \
        [--pose-checkpoint RUN/checkpoint.pt] [--weights-checkpoint models/checkpoints/default.pt] \
        [--merge lattice|projected|none]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np
import onnx
import torch
import torch.nn.functional as F
from torch import nn

from disn_cli import conventions as cv
from disn_cli.runtime import MODEL_FILES, POINT_FILES
from export.analytic import conventions_metadata, write_manifest
from models.networks import PoseNet, SDFNet
from models.train import build_models, config_hash, load_checkpoint, save_checkpoint

OPSET = 17
N_MAPS = 5
#: How the shipped export samples the local maps (``merge`` of SDFImagePart / SDFPointPart;
#: see merged_map_indices): conv2-conv5 as one merged map, 1.05-1.14x end to end at 256^3
#: (docs/PERFORMANCE.md).
SHIPPED_MERGE = "lattice"


class PosePart(nn.Module):
    def __init__(self, net: PoseNet):
        super().__init__()
        self.net = net

    def forward(self, image):
        return self.net(image)["RT"]


def raw_map_indices(net: SDFNet) -> tuple[int, ...]:
    """Which local maps the point part samples raw (the others are projected once per image).

    Sampling costs about the same per (point, channel) whatever the map's size (onnxruntime's
    GridSample, ~1.1-1.6 ns; bench/bench_decoder.py), so a map of C channels sampled raw costs C
    samples plus a C x H product per point, and projected to the decoder width H costs H
    samples.  Raw wins when C < H / 2: conv1-3 of the slim model (16, 32, 64 channels, H = 256),
    conv1-2 of the paper's (64, 128; H = 512).
    """
    if not net.uses_local:
        return ()
    width = net.local_stream.first.out_features
    return tuple(k for k, c in enumerate(net.config.encoder.widths) if 2 * c < width)


#: ``merge`` values of SDFImagePart / SDFPointPart: False (every map apart), True (the
#: projected maps merged) and "lattice" (see merged_map_indices).
MERGE_FORMS = (False, True, "lattice")
#: Largest lattice (cells per side) whose union cell the point part finds by table lookup;
#: beyond it (odd map sizes make lcm(2 S) large) it counts the union nodes below the point.
MAX_TABLE_CELLS = 4096


def merged_map_indices(net: SDFNet, raw: tuple[int, ...], merge: bool | str = True) -> tuple[int, ...]:
    """The local maps that the point part samples as ONE merged map (none when fewer than two
    qualify).

    ``merge=True`` ("projected"): the projected maps, i.e. those not in ``raw``.
    ``merge="lattice"`` (the shipped form): every map from the coarsest on while the maps'
    pixel centres stay on one lattice of at most twice the input size (:func:`lattice_cells`)
    and their union grid has at most as many nodes per side as the input image (so that the
    merged map, (1, H, M, M), stays within the input's size times H), raw or not (a merged map
    is projected first, so it costs no more per point than any other part of the merged map):
    for the slim model conv2-conv5 (68^2 ... 8^2: lattice 272, union grid 129; with conv1 at
    137^2 the lattice would be 37264 and the grid 266), for the paper's 224-pixel encoder
    conv2-conv5 too (lattice 224, grid 212).

    Why it is exact: every map's contribution to the local term is its bilinear sample, so the
    sum of the merged maps' samples is the sum of their bilinear interpolants, a function that
    is bilinear on every cell of the union of the maps' sample grids (no map has a grid line
    inside such a cell).  That sum is therefore one bilinear interpolant on the union grid
    (:func:`union_positions`), sampled once per point instead of once per map.
    """
    if merge not in MERGE_FORMS:
        raise ValueError(f"merge must be one of {MERGE_FORMS}, got {merge!r}")
    if not net.uses_local or not merge:
        return ()
    if merge == "lattice":
        sizes, merged, input_px = map_sizes(net), [], net.config.encoder.input_size_px
        for k in reversed(range(N_MAPS)):
            chosen = [sizes[j] for j in [k, *merged]]
            if lattice_cells(chosen) > 2 * input_px or len(union_positions(chosen)) > input_px:
                break
            merged.insert(0, k)
        merged = tuple(merged)
    else:
        merged = tuple(k for k in range(N_MAPS) if k not in raw)
    return merged if len(merged) >= 2 else ()


def map_split(net: SDFNet, raw: tuple[int, ...] | None, merge: bool | str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(maps sampled raw, maps merged) for ``raw`` (None: :func:`raw_map_indices`) and ``merge``:
    the one split SDFImagePart and SDFPointPart share (a merged map is never also raw)."""
    raw = raw_map_indices(net) if raw is None else tuple(raw)
    merged = merged_map_indices(net, raw, merge)
    return tuple(k for k in raw if k not in merged), merged


def map_sizes(net: SDFNet) -> list[int]:
    """Pixels per side of the five local maps (:meth:`models.networks.EncoderConfig.map_sizes`:
    the VGG encoder halves its square input, floor, before each block after the first; the
    lite0 encoder's stride-2 layers take the ceiling: 137 px -> 69, 35, 18, 9, 5)."""
    return net.config.encoder.map_sizes()


def lattice_cells(sizes) -> int:
    """D, the fewest cells of a uniform lattice u = k / D (image units u in [0, 1]) whose nodes
    hold the pixel centres of maps of these sizes: with align_corners=False, pixel i of a map of
    S pixels sits at u = (2 i + 1) / (2 S), so D = lcm of the 2 S (68, 34, 17, 8 -> 272)."""
    return int(np.lcm.reduce([2 * int(s) for s in sizes]))


def union_positions(sizes) -> np.ndarray:
    """(M,) float64, increasing: the normalised coordinates (GridSample, align_corners=False:
    pixel i of a map of S pixels at (2 i + 1) / S - 1) of the pixel centres of maps of these
    sizes along one axis, merged and deduplicated, with the clamp ends -1 and +1.

    Between consecutive positions every such map's bilinear interpolant is linear along the
    axis (zero padding included: the point part clamps its grid to [-1, 1], and from -1 to the
    first centre a map blends its first pixel with the zero outside linearly).
    """
    centres = [(2.0 * np.arange(s) + 1.0) / s - 1.0 for s in sizes]
    merged = np.concatenate([[-1.0, 1.0], *centres])
    return np.unique(np.round(merged, 12))


def interpolation_matrix(size: int, positions: np.ndarray) -> np.ndarray:
    """(M, S) float64: row m holds the weights with which GridSample (bilinear,
    align_corners=False, zero padding) mixes a map's S pixels along one axis at the normalised
    coordinate ``positions[m]``.

    Bilinear sampling is separable, so a (C, S, S) map sampled at every node of an M x M grid is
    ``A @ map @ A.T``: two matrix products instead of M^2 x C bilinear samples."""
    pixel = (np.asarray(positions, dtype=np.float64) + 1.0) * size / 2.0 - 0.5
    low = np.floor(pixel).astype(np.int64)
    t = pixel - low
    a = np.zeros((len(pixel), size))
    for index, weight in ((low, 1.0 - t), (low + 1, t)):
        ok = (index >= 0) & (index < size)  # outside: the zero padding
        a[np.flatnonzero(ok), index[ok]] += weight[ok]
    return a


class SDFImagePart(nn.Module):
    """image -> global_term (1, 1, H) and the five local maps, each (1, C_k, h_k, w_k) raw or
    (1, H, h_k, w_k) projected by its block of the local decoder's first-layer weight
    (``raw``: the indices sampled raw; default :func:`raw_map_indices`).

    ``merge``: the maps of :func:`merged_map_indices` (True: the projected ones; "lattice": the
    shipped form) are projected and summed into one (1, H, M, M) map at the nodes of their union
    grid (:func:`union_positions`), output in the first merged slot; the other merged slots hold
    a (1, 1, 1, 1) zero placeholder.  The merged map is built with matrix products (each map
    along y, then all of them along x in one product with their interpolation matrices side by
    side, which also sums them).  For the slim model's 129^2 map that costs the image part
    ~25 ms per image (onnxruntime's profiler: MatMuls 16 ms, the projections' Einsum 6 ms, the
    Concat 4 ms; the whole part 0.02-0.04 s against 0.006-0.009 s unmerged), which the point
    part earns back after 50-80k points (0.47 us a point on the table at 256^3)."""

    def __init__(self, net: SDFNet, raw: tuple[int, ...] | None = None, merge: bool | str = False):
        super().__init__()
        self.net = net
        self.raw, self.merged = map_split(net, raw, merge)
        if self.merged:
            sizes = map_sizes(net)
            pos = union_positions([sizes[k] for k in self.merged])
            a = [interpolation_matrix(sizes[k], pos) for k in self.merged]
            for k, ak in zip(self.merged, a):  # (M, S_k) each, and all of them side by side
                self.register_buffer(f"interp{k}", torch.tensor(ak, dtype=torch.float32), persistent=False)
            self.register_buffer(
                "interp_all", torch.tensor(np.concatenate(a, 1), dtype=torch.float32), persistent=False
            )

    def forward(self, image):
        net = self.net
        g, maps = net.encoder(image)
        v = net.config.variant
        if v == "one-stream":
            global_term = F.linear(g, net.local_stream.feature_weight(0, g.shape[1]))[:, None]
        else:
            global_term = F.linear(g, net.global_stream.feature_weight(0, g.shape[1]))[:, None]
        if not net.uses_local:  # the 'global' variant: placeholder maps keep one interface
            return (global_term, *[torch.zeros(1, 1, 1, 1)] * N_MAPS)
        offset = g.shape[1] if v == "one-stream" else 0
        out = []
        for k, m in enumerate(maps):
            if k in self.raw:
                out.append(m)
            else:
                w = net.local_stream.feature_weight(offset, offset + m.shape[1])
                out.append(torch.einsum("hc,bcxy->bhxy", w, m))
            offset += m.shape[1]
        if self.merged:
            # sum_k A_k P_k A_k^T: each projected map P_k along y (rows) first, then all of them
            # along x in one product
            rows = torch.cat([getattr(self, f"interp{k}") @ out[k] for k in self.merged], -1)
            merged = rows @ self.interp_all.t()
            for k in self.merged:
                out[k] = torch.zeros(1, 1, 1, 1)
            out[self.merged[0]] = merged
        return (global_term, *out)


class SDFPointPart(nn.Module):
    """points (N, 3) + camera + image part outputs -> (N,) metric SDF.

    The form written for onnxruntime (measured in bench/bench_decoder.py):

    * 2-D (N, C) activations, so that every MatMul + bias (+ ReLU) is one (fused) Gemm, and a
      (1, 1, N, 2) sampling grid whose GridSample output (1, C, 1, N) is reshaped (free)
      rather than sliced (a slice on the last axis is an element-by-element copy);
    * the first decoder layer as Gemm(point feature, W_p, C = feature term) so that the
      feature term's addition and the ReLU fuse into the Gemm: for the global stream the term
      is one row (bias + W_g g); for the local stream it is the sum of the projected maps'
      samples plus the raw maps' samples times their weight block (one more Gemm, whose
      constant-1 column carries the bias);
    * with ``merge`` (:data:`SHIPPED_MERGE`: "lattice"), the maps of :func:`merged_map_indices`
      as one merged map of H channels on their union grid, sampled once per point after a
      per-axis coordinate remap: a table lookup over the lattice cells (:func:`lattice_cells`)
      gives the union cell, then one multiply-add the fractional pixel (a handful of
      element-wise ops on (N, 2); onnxruntime's GridSample is ~5x slower with
      align_corners=True here, hence the remap to the align_corners=False pixel convention).
      For the slim model conv2-conv5 become one 129^2 map: 272 channels sampled per point
      instead of 624, a 17 x 256 raw Gemm instead of 113 x 256, no Add of projected samples:
      the point part's time on the table's octree at 256^3 is 0.88x the separate form's
      (bench/bench_decoder.py). ``merge=True`` (the projected maps conv4-conv5 only, on a 27^2
      grid) is no faster end to end (0.97-1.07x, docs/PERFORMANCE.md).

    Same parameters and outputs as SDFNet.decode_plain up to float rounding
    (tests/test_export.py checks against torch's plain form).
    """

    def __init__(self, net: SDFNet, raw: tuple[int, ...] | None = None, merge: bool | str = False):
        super().__init__()
        self.net = net
        self.raw, self.merged = map_split(net, raw, merge)
        if self.merged:
            sizes = [map_sizes(net)[k] for k in self.merged]
            pos = union_positions(sizes)
            cells = lattice_cells(sizes)
            self.lattice_cells = cells if cells <= MAX_TABLE_CELLS else 0
            if self.lattice_cells:
                # the union cell of each lattice cell (the union positions are lattice nodes):
                # finding a point's union cell is one table lookup
                lattice = np.arange(cells) * (2.0 / cells) - 1.0
                table = np.searchsorted(np.round(pos, 9), np.round(lattice, 9), side="right") - 1
                self.register_buffer("union_table", torch.tensor(table, dtype=torch.int64), persistent=False)
            else:  # a point's union cell: the number of interior union nodes at or below it
                self.register_buffer("union_inner", torch.tensor(pos[1:-1], dtype=torch.float32), persistent=False)
            # each union cell's lower node and 1 / width
            self.register_buffer("union_low", torch.tensor(pos[:-1], dtype=torch.float32), persistent=False)
            self.register_buffer(
                "union_inv_width", torch.tensor(1.0 / np.diff(pos), dtype=torch.float32), persistent=False
            )
            self.union_nodes = len(pos)
        if net.uses_local:
            stream = net.local_stream
            offset = net.config.encoder.global_dim if net.config.variant == "one-stream" else 0
            blocks, start = [], offset
            for k, c in enumerate(net.config.encoder.widths):
                if k in self.raw:
                    blocks.append(stream.feature_weight(start, start + c))
                start += c
            # (sum of raw channels + 1, H): the raw maps' weight blocks and the bias as last row
            self.register_buffer(
                "raw_weight",
                torch.cat([*blocks, stream.first.bias[:, None]], 1).t().detach() if blocks else torch.zeros(0),
                persistent=False,
            )

    def _union_grid(self, grid):
        """(1, 1, N, 2) clamped image grid -> the same points' grid on the merged map: the
        piecewise-linear map from image coordinates to fractional union-grid pixels, per axis."""
        g = grid.reshape(-1, 2)
        if self.lattice_cells:
            lattice = ((g + 1.0) * (self.lattice_cells / 2.0)).floor().clamp(0, self.lattice_cells - 1).long()
            cell = self.union_table[lattice]  # (N, 2) union cell index
        else:
            cell = (g.unsqueeze(-1) >= self.union_inner).sum(-1)
        pixel = cell.to(g.dtype) + (g - self.union_low[cell]) * self.union_inv_width[cell]
        return (pixel * (2.0 / self.union_nodes) + (1.0 / self.union_nodes - 1.0)).reshape(1, 1, -1, 2)

    @staticmethod
    def _first_layer(stream, p, term):
        """ReLU(p W_p^T + term): the point part of the first Linear, as one Gemm with C = term."""
        return F.relu(torch.addmm(term, p, stream.first.weight[:, : stream.point_dim].t()))

    def forward(self, points, K, RT, global_term, map0, map1, map2, map3, map4):
        net = self.net
        variant = net.config.variant
        global_row = global_term.reshape(1, -1)
        out = 0
        if net.uses_local:
            cam = points @ RT[0, :, :3].t() + RT[0, :, 3]
            uvw = cam @ K[0].t()
            uv = uvw[:, :2] / uvw[:, 2:3].clamp(min=1e-6)
            grid = (uv * (2.0 / float(net.config.image_size_px)) - 1.0).clamp(-1.0, 1.0).reshape(1, 1, -1, 2)
            projected = 0
            raw = []
            for k, m in enumerate((map0, map1, map2, map3, map4)):
                if k in self.merged:
                    if k != self.merged[0]:
                        continue  # a placeholder: its map is part of the merged one
                    sample = F.grid_sample(m, self._union_grid(grid), mode="bilinear", align_corners=False).reshape(
                        m.shape[1], -1
                    )
                else:
                    sample = F.grid_sample(m, grid, mode="bilinear", align_corners=False).reshape(m.shape[1], -1)
                if k in self.raw:
                    raw.append(sample)
                else:
                    projected = projected + sample
            if raw:
                ones = torch.ones_like(raw[0][:1])
                raw_term = torch.cat([*raw, ones], 0).t()  # (N, raw channels + 1)
                local = (
                    raw_term @ self.raw_weight
                    if isinstance(projected, int)
                    else torch.addmm(projected.t(), raw_term, self.raw_weight)
                )  # (N, H)
            else:
                local = projected.t() + net.local_stream.first.bias
        if variant in ("two-stream", "binary", "global"):
            stream = net.global_stream
            out = out + stream.rest(self._first_layer(stream, stream.point_mlp(points), global_row + stream.first.bias))
        if variant in ("two-stream", "binary"):
            stream = net.local_stream
            out = out + stream.rest(self._first_layer(stream, stream.point_mlp(points), local))
        if variant == "one-stream":
            stream = net.local_stream
            out = stream.rest(self._first_layer(stream, stream.point_mlp(points), global_row + local))
        if variant == "binary":
            return out[:, 1] - out[:, 0]
        return out.reshape(-1) / cv.SDF_SCALE


def _export(module, args, path: Path, input_names, output_names, dynamic_axes) -> None:
    import warnings

    module.eval()
    with warnings.catch_warnings():
        # the traced shape checks are static for a given model; the legacy exporter is the one
        # that handles dynamic point counts with GridSample simply
        warnings.simplefilter("ignore")
        _export_quiet(module, args, path, input_names, output_names, dynamic_axes)


def _export_quiet(module, args, path, input_names, output_names, dynamic_axes) -> None:
    torch.onnx.export(
        module,
        args,
        str(path),
        input_names=input_names,
        output_names=output_names,
        dynamic_axes=dynamic_axes,
        opset_version=OPSET,
        dynamo=False,
    )


def _set_metadata(path: Path, meta: dict) -> None:
    model = onnx.load(str(path))
    del model.metadata_props[:]
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, str(v)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def quantize_point_part(src: Path, dst: Path) -> None:
    """Write ``src``'s point part with dynamically quantised int8 weights to ``dst``: onnxruntime's
    dynamic quantisation of the MatMul/Gemm layers, one weight scale per output channel, the
    activations quantised per call.

    Each MLP stream's first layer (3 -> 64, on the raw coordinates) and last layer (-> 1, the
    SDF) stay fp32: they are < 1 % of the FLOPs, and quantised they cost the most accuracy
    (an 8-bit input quantises the coordinates to ~1/128 of their range, about one 256^3 cell;
    measured on model 0.3.0, keeping them fp32: mean |error| 2.3e-3 -> 1.4e-3, sign flips within
    0.05 of the surface 1.4 % -> 0.7 %; mesh terms in docs/PERFORMANCE.md).  The metadata is
    ``src``'s with ``precision`` = int8.
    """
    from onnxruntime.quantization import QuantType, quantize_dynamic

    model = onnx.load(str(src))
    weights = {init.name: tuple(init.dims) for init in model.graph.initializer}
    keep = []
    for node in model.graph.node:
        if node.op_type not in ("Gemm", "MatMul"):
            continue
        dims = [weights[i] for i in node.input[1:2] if i in weights]
        if dims and len(dims[0]) == 2 and (3 in dims[0] or 1 in dims[0]):
            # the quantiser first rewrites a Gemm into a MatMul named <name>_MatMul: exclude both
            keep += [node.name, f"{node.name}_MatMul"]
    root = logging.getLogger()
    level = root.level
    root.setLevel(logging.ERROR)  # the quantiser logs a "consider pre-processing" hint per call
    try:
        quantize_dynamic(
            str(src),
            str(dst),
            weight_type=QuantType.QInt8,
            per_channel=True,
            op_types_to_quantize=["MatMul", "Gemm"],
            nodes_to_exclude=keep,
        )
    finally:
        root.setLevel(level)
    meta = {p.key: p.value for p in model.metadata_props}
    _set_metadata(dst, {**meta, "precision": "int8"})


def export_checkpoint(
    checkpoint: Path,
    out: Path,
    model_version: str = "0.1.0",
    image_size_px: int = cv.IMAGE_SIZE_PX,
    pose_checkpoint: Path | None = None,
    merge: bool | str = SHIPPED_MERGE,
) -> dict:
    """Export a training checkpoint's networks to ``out``; returns the manifest.

    ``pose_checkpoint``: take the pose network from another run (the networks are trained
    separately, as in the paper)."""
    state = combined_state(checkpoint, pose_checkpoint)
    sdf_net, pose_net = build_models(state)
    pose_steps = state.get("pose_step", state["step"])
    if sdf_net is None or pose_net is None:
        raise SystemExit(f"{checkpoint}: needs both the pose and the SDF network (or --pose-checkpoint)")
    out.mkdir(parents=True, exist_ok=True)
    image = torch.rand(1, 3, image_size_px, image_size_px)
    common = conventions_metadata(
        image_size_px,
        model_version,
        normalisation="unit sphere: area-weighted surface centroid, max vertex radius 1",
        background_rgb=json.dumps(cv.BACKGROUND_RGB),
        training_steps=state["step"],
        categories=json.dumps(state.get("categories", [])),
    )
    with torch.no_grad():
        _export(PosePart(pose_net), (image,), out / "pose.onnx", ["image"], ["RT"], None)
        _set_metadata(
            out / "pose.onnx",
            {
                **common,
                "role": "pose",
                "training_steps": pose_steps,
                "parametrisation": pose_net.config.parametrisation,
                "encoder": pose_net.config.encoder.arch,
                "config_hash": config_hash(state["pose_config"]),
                "config": json.dumps(state["pose_config"]),
            },
        )
        image_part = SDFImagePart(sdf_net, merge=merge)
        feats = image_part(image)
        map_names = [f"map{i}" for i in range(N_MAPS)]
        _export(image_part, (image,), out / "sdf_image.onnx", ["image"], ["global_term", *map_names], None)
        variant = sdf_net.config.variant
        sdf_meta = {
            **common,
            "variant": variant,
            "encoder": sdf_net.config.encoder.arch,
            "merge": json.dumps({"raw": image_part.raw, "merged": image_part.merged}),
            "config_hash": config_hash(state["sdf_config"]),
            "config": json.dumps(state["sdf_config"]),
            "multiview": "false",
        }
        _set_metadata(out / "sdf_image.onnx", {**sdf_meta, "role": "sdf_image"})
        points = torch.rand(1000, 3) * 2 - 1
        RT = pose_net(image)["RT"]
        K = torch.tensor(cv.intrinsics(image_size_px), dtype=torch.float32)[None]
        _export(
            SDFPointPart(sdf_net, merge=merge),
            (points, K, RT, *feats),
            out / "sdf_points.onnx",
            ["points", "K", "RT", "global_term", *map_names],
            ["sdf"],
            {"points": {0: "n"}, "sdf": {0: "n"}},
        )
        _set_metadata(out / "sdf_points.onnx", {**sdf_meta, "role": "sdf_points", "precision": "fp32"})
    quantize_point_part(out / "sdf_points.onnx", out / POINT_FILES["int8"])
    return write_manifest(
        out,
        (*MODEL_FILES, POINT_FILES["int8"]),
        model_version,
        variant,
        image_size_px,
        training_steps=state["step"],
        pose_training_steps=pose_steps,
        input_framing=input_framing(state.get("train_config") or {}),
    )


def input_framing(train_config: dict) -> dict:
    """The manifest's record of the images the SDF network was trained on: re-cropped as the CLI
    frames its input (``--framing``, with K transformed to match) or as rendered.  The CLI then
    re-crops also when a camera is given (disn_cli.runtime.Model.reframes_known_cameras)."""
    if train_config.get("framing"):
        return {"reframed": True, "foreground_ratio": float(train_config.get("foreground_ratio", 0.8))}
    return {"reframed": False}


def combined_state(checkpoint: Path, pose_checkpoint: Path | None = None) -> dict:
    """``checkpoint``'s state with the pose network (config, weights and its step as
    ``pose_step``) taken from ``pose_checkpoint`` when given: what the export ships."""
    state = load_checkpoint(checkpoint)
    if pose_checkpoint is None:
        return state
    pose_state = load_checkpoint(pose_checkpoint)
    return {
        **state,
        "pose_config": pose_state["pose_config"],
        "pose_state": pose_state["pose_state"],
        # a combined checkpoint (the shipped one) records its pose network's own step
        "pose_step": pose_state.get("pose_step", pose_state["step"]),
    }


def weights_only_checkpoint(checkpoint: Path, out: Path, pose_checkpoint: Path | None = None) -> dict:
    """Write the shipped networks' weights-only checkpoint (``models/checkpoints/default.pt``):
    :func:`combined_state` without the Adam moments (a run resumed from it restarts them).
    Returns the state written."""
    state = {**combined_state(checkpoint, pose_checkpoint), "opt_sdf": None, "opt_pose": None}
    out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(state, out)
    return state


def torch_reference(checkpoint: Path):
    """(sdf_fn(image, RT, points) -> sdf, pose_fn(image) -> RT) in torch, for parity checks."""
    sdf_net, pose_net = build_models(load_checkpoint(checkpoint))

    @torch.no_grad()
    def sdf_fn(image, K, RT, points):
        out = sdf_net(image, K, RT, points[None], fast=False)
        return SDFNet.to_sdf(out, sdf_net.config.variant)[0]

    @torch.no_grad()
    def pose_fn(image):
        return pose_net(image)["RT"]

    return sdf_fn, pose_fn


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m export.onnx_export", description=__doc__.split("\n")[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--model-version", default="0.1.0")
    parser.add_argument("--pose-checkpoint", type=Path, default=None, help="take the pose network from this checkpoint")
    parser.add_argument(
        "--weights-checkpoint",
        type=Path,
        default=None,
        help="also write the exported networks' weights-only checkpoint here "
        "(the shipped one: models/checkpoints/default.pt)",
    )
    merges = {"lattice": "lattice", "projected": True, "none": False}
    parser.add_argument(
        "--merge",
        choices=tuple(merges),
        default=next(k for k, v in merges.items() if v == SHIPPED_MERGE),
        help="local maps sampled as one merged map (see merged_map_indices): lattice "
        "(the shipped form), projected (the projected maps only) or none (each apart)",
    )
    args = parser.parse_args(argv)
    merge = merges[args.merge]
    manifest = export_checkpoint(
        args.checkpoint, args.out, args.model_version, pose_checkpoint=args.pose_checkpoint, merge=merge
    )
    if args.weights_checkpoint is not None:
        weights_only_checkpoint(args.checkpoint, args.weights_checkpoint, args.pose_checkpoint)
    print(json.dumps(manifest, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
