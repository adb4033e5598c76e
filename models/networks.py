"""DISN's networks in torch: image encoder, camera-pose network, SDF network (all variants).

Frames and units follow :mod:`disn_cli.conventions`.  Images are (B, 3, H, W) float32 in [0, 1]
composited on the training background: the VGG encoder takes them as they are (no mean
subtraction, as DISN's code), the pretrained EfficientNet-Lite0 encoder (:mod:`models.encoders`)
normalises them with ImageNet's mean and std inside the network.  Cameras are
K (B, 3, 3) and RT (B, 3, 4) mapping object-frame points to pixels (u right, v down).

The two exact speed-ups of docs/ARCHITECTURE.md are built in and selected by ``fast=True``:
1. split first-layer weights: W [p | g] = W_p p + W_g g, with W_g g computed once per image;
2. project-then-sample: W_l sample(F) = sample(W_l F) because bilinear sampling is linear, so
   each feature map is projected to the decoder width once per image and the per-point cost of
   the local stream becomes a few gathers.
The plain form (concatenate, then one matrix product) is kept as the test oracle; both use the
very same parameters.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from disn_cli import conventions as cv
from models.encoders import LITE0_MAP_CHANNELS, Lite0Encoder, lite0_map_sizes
from models.symmetry import candidate_turns

VGG16_BLOCKS = (2, 2, 3, 3, 3)
VGG16_WIDTHS = (64, 128, 256, 512, 512)


@dataclass
class EncoderConfig:
    """The image encoder.  ``arch`` "vgg16": VGG-16 topology (13 convs in 5 blocks), ``width``
    scales the channel counts; "lite0": EfficientNet-Lite0 (:mod:`models.encoders`; ``width``,
    ``global_pool_px`` and ``batch_norm`` do not apply), ImageNet-pretrained when ``pretrained``."""

    width: float = 1.0  # 1.0 = the paper's VGG-16; 0.25 = the slim CPU variant
    input_size_px: int = 224  # images are resized to this inside the network (DISN: 137 -> 224)
    global_dim: int = 1024
    global_pool_px: int = 7  # conv5 output is average-pooled to this before the global linear
    batch_norm: bool = True  # from-scratch training converges far faster with it
    arch: str = "vgg16"  # vgg16 | lite0
    pretrained: bool = False  # a fresh run starts from the ImageNet weights (lite0)

    ARCHS = ("vgg16", "lite0")

    def __post_init__(self):
        if self.arch not in self.ARCHS:
            raise ValueError(f"unknown encoder {self.arch!r}; choose from {self.ARCHS}")

    @property
    def widths(self) -> tuple[int, ...]:
        """Channels of the five local feature maps."""
        if self.arch == "lite0":
            return LITE0_MAP_CHANNELS
        return tuple(max(8, int(round(w * self.width))) for w in VGG16_WIDTHS)

    def map_sizes(self) -> list[int]:
        """Pixels per side of the five (square) local feature maps."""
        if self.arch == "lite0":
            return lite0_map_sizes(self.input_size_px)
        size, sizes = self.input_size_px, []
        for k in range(len(VGG16_BLOCKS)):
            if k:
                size //= 2  # max-pooling before every block after the first
            sizes.append(size)
        return sizes

    @property
    def local_dim(self) -> int:
        """Channels of the concatenated local features (1472 for the paper's VGG-16)."""
        return sum(self.widths)


@dataclass
class SDFConfig:
    variant: str = "two-stream"  # two-stream | one-stream | global | binary
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    point_widths: tuple[int, ...] = (64, 256, 512)  # per-stream point MLP 3 -> 64 -> 256 -> 512
    decoder_widths: tuple[int, ...] = (512, 256)  # [point | feature] -> 512 -> 256 -> 1
    image_size_px: int = cv.IMAGE_SIZE_PX  # side of the image the cameras' pixels refer to

    VARIANTS = ("two-stream", "one-stream", "global", "binary")

    def __post_init__(self):
        if isinstance(self.encoder, dict):
            self.encoder = EncoderConfig(**self.encoder)
        self.point_widths = tuple(self.point_widths)
        self.decoder_widths = tuple(self.decoder_widths)
        if self.variant not in self.VARIANTS:
            raise ValueError(f"unknown SDF variant {self.variant!r}; choose from {self.VARIANTS}")


@dataclass
class PoseConfig:
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    hidden: int = 512
    parametrisation: str = "lookat"  # lookat: 6D rotation + distance ratio (+ shift); free: 6D + t
    # lookat: the distance is CAMERA_DISTANCE_UNIT x a ratio in this range (the code's 0.6-1.0
    # covers the renders; a view re-cropped as the CLI does is seen up to ~2.3x closer)
    distance_ratio_range: tuple[float, float] = (0.6, 1.0)
    predict_shift: bool = False  # the code's shift head, for off-centre ("hard") views
    image_size_px: int = cv.IMAGE_SIZE_PX

    def __post_init__(self):
        if isinstance(self.encoder, dict):
            self.encoder = EncoderConfig(**self.encoder)
        if self.parametrisation not in ("lookat", "free"):
            raise ValueError("parametrisation must be 'lookat' or 'free'")


def slim_encoder() -> EncoderConfig:
    """The CPU variant: same topology, quarter width, native 137 px input."""
    return EncoderConfig(width=0.25, input_size_px=cv.IMAGE_SIZE_PX, global_dim=256, global_pool_px=4)


def lite0_encoder(input_size_px: int = cv.IMAGE_SIZE_PX, global_dim: int = 256) -> EncoderConfig:
    """EfficientNet-Lite0, ImageNet-pretrained: local maps 16-24-40-112-320 (512 channels),
    global ``global_dim`` from the 1280-channel head; images resized to ``input_size_px``."""
    return EncoderConfig(input_size_px=input_size_px, global_dim=global_dim, arch="lite0", pretrained=True)


def make_encoder(config: EncoderConfig) -> nn.Module:
    """The encoder module of a config: forward(images (B,3,H,W)) -> (global (B, G), 5 maps)."""
    return Lite0Encoder(config) if config.arch == "lite0" else Encoder(config)


def config_dict(config) -> dict:
    return asdict(config)


class Encoder(nn.Module):
    """VGG-16-style CNN.  forward(images (B,3,H,W)) -> (global (B, G), [feature maps (B, C_k, h_k, w_k)])

    The five local maps are the outputs of conv1_2, conv2_2, conv3_3, conv4_3 and conv5_3.
    """

    def __init__(self, config: EncoderConfig):
        super().__init__()
        self.config = config
        blocks = []
        in_ch = 3
        for n_convs, out_ch in zip(VGG16_BLOCKS, config.widths):
            layers = []
            for _ in range(n_convs):
                layers.append(nn.Conv2d(in_ch, out_ch, 3, padding=1, bias=not config.batch_norm))
                if config.batch_norm:
                    layers.append(nn.BatchNorm2d(out_ch))
                layers.append(nn.ReLU(inplace=True))
                in_ch = out_ch
            blocks.append(nn.Sequential(*layers))
        self.blocks = nn.ModuleList(blocks)
        pool = config.global_pool_px
        self.global_fc = nn.Linear(in_ch * pool * pool, config.global_dim)

    def forward(self, images: torch.Tensor):
        size = self.config.input_size_px
        x = images
        if x.shape[-1] != size or x.shape[-2] != size:
            x = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False)
        maps = []
        for i, block in enumerate(self.blocks):
            if i > 0:
                x = F.max_pool2d(x, 2)
            x = block(x)
            maps.append(x)
        pooled = F.adaptive_avg_pool2d(F.max_pool2d(x, 2), self.config.global_pool_px)
        return F.relu(self.global_fc(pooled.flatten(1))), maps


def mlp(widths: list[int], last_activation: bool) -> nn.Sequential:
    layers = []
    for i in range(len(widths) - 1):
        layers.append(nn.Linear(widths[i], widths[i + 1]))
        if i < len(widths) - 2 or last_activation:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


def to_camera(points: torch.Tensor, RT: torch.Tensor) -> torch.Tensor:
    """(..., N, 3) object-frame points mapped by RT (..., 3, 4) into camera space (..., N, 3)."""
    return points @ RT[..., :3].transpose(-1, -2) + RT[..., None, :, 3]


def project_points(points: torch.Tensor, K: torch.Tensor, RT: torch.Tensor) -> torch.Tensor:
    """(..., N, 3) object-frame points -> (..., N, 2) pixel coordinates (u right, v down), with
    K (..., 3, 3) and RT (..., 3, 4) broadcast over the leading dimensions."""
    uvw = to_camera(points, RT) @ K.transpose(-1, -2)
    z = uvw[..., 2:3].clamp(min=1e-6)
    return uvw[..., :2] / z


def pixels_to_grid(uv: torch.Tensor, image_size_px: int) -> torch.Tensor:
    """(B, N, 2) pixels -> (B, N, 1, 2) grid_sample coordinates, clamped to the image (DISN)."""
    g = uv * (2.0 / image_size_px) - 1.0
    return g.clamp(-1.0, 1.0)[:, :, None, :]


def sample_maps(maps: list[torch.Tensor], grid: torch.Tensor) -> torch.Tensor:
    """Bilinear samples of each map at grid (B, N, 1, 2) -> (B, N, sum C_k)."""
    feats = [F.grid_sample(m, grid, mode="bilinear", align_corners=False)[..., 0] for m in maps]
    return torch.cat(feats, dim=1).transpose(1, 2)


def sample_sum(maps: list[torch.Tensor], grid: torch.Tensor) -> torch.Tensor:
    """Sum over maps of bilinear samples (maps share the channel count) -> (B, N, C)."""
    total = 0
    for m in maps:
        total = total + F.grid_sample(m, grid, mode="bilinear", align_corners=False)[..., 0]
    return total.transpose(1, 2)


class Stream(nn.Module):
    """Point MLP + decoder over [point feature | image feature] -> out_dim.

    The decoder's first layer is one Linear over the concatenation (the plain form); the fast
    form applies slices of the same weight (split weights / project-then-sample).
    """

    def __init__(self, point_widths, feature_dim: int, decoder_widths, out_dim: int):
        super().__init__()
        self.point_mlp = mlp([3, *point_widths], last_activation=True)
        self.point_dim = point_widths[-1]
        self.first = nn.Linear(self.point_dim + feature_dim, decoder_widths[0])
        self.rest = mlp([*decoder_widths, out_dim], last_activation=False)

    def plain(self, points, features):
        p = self.point_mlp(points)
        h = self.first(torch.cat([p, features], dim=-1))
        return self.rest(F.relu(h))

    def fast(self, points, feature_term):
        """feature_term (B, N or 1, H): W_feature x feature, already computed per image/point."""
        p = self.point_mlp(points)
        h = F.linear(p, self.first.weight[:, : self.point_dim], self.first.bias) + feature_term
        return self.rest(F.relu(h))

    def feature_weight(self, start: int, stop: int) -> torch.Tensor:
        """(H, stop - start) block of the first-layer weight for feature channels [start, stop)."""
        return self.first.weight[:, self.point_dim + start : self.point_dim + stop]


class SDFNet(nn.Module):
    """Image + camera + query points -> predicted SDF_SCALE x SDF (or binary logits).

    forward(images (B,3,H,W), K (B,3,3), RT (B,3,4), points (B,N,3)) -> (B, N) for the regression
    variants, (B, N, 2) logits [inside, outside] for ``binary``.  ``predict_sdf`` returns a
    field whose zero level is the surface for every variant (binary: logit_out - logit_in).
    """

    def __init__(self, config: SDFConfig):
        super().__init__()
        self.config = config
        enc = config.encoder
        self.encoder = make_encoder(enc)
        out_dim = 2 if config.variant == "binary" else 1
        pw, dw = config.point_widths, config.decoder_widths
        v = config.variant
        self.global_stream = None
        self.local_stream = None
        if v in ("two-stream", "binary", "global"):
            self.global_stream = Stream(pw, enc.global_dim, dw, out_dim)
        if v in ("two-stream", "binary"):
            self.local_stream = Stream(pw, enc.local_dim, dw, out_dim)
        if v == "one-stream":
            self.local_stream = Stream(pw, enc.global_dim + enc.local_dim, dw, out_dim)
        self.uses_local = v != "global"

    # --- image part (once per image) -------------------------------------------------------
    def image_features(self, images):
        """-> (global (B, G), maps list of (B, C_k, h, w))."""
        return self.encoder(images)

    def projected_image_features(self, images):
        """The fast form's per-image precomputation.

        Returns (global_term (B, 1, H) or None, local_maps list of (B, H, h_k, w_k) or None,
        one_stream_global_term (B, 1, H) or None) where each local map is the feature map
        multiplied by its block of the local decoder's first-layer weight (a 1x1 conv).
        """
        g, maps = self.encoder(images)
        v = self.config.variant
        global_term = projected = None
        if self.global_stream is not None:
            global_term = F.linear(g, self.global_stream.feature_weight(0, g.shape[1]))[:, None]
        if self.local_stream is not None:
            offset = g.shape[1] if v == "one-stream" else 0
            projected = []
            for m in maps:
                w = self.local_stream.feature_weight(offset, offset + m.shape[1])
                projected.append(torch.einsum("hc,bcxy->bhxy", w, m))
                offset += m.shape[1]
            if v == "one-stream":
                global_term = F.linear(g, self.local_stream.feature_weight(0, g.shape[1]))[:, None]
        return global_term, projected

    # --- point part ------------------------------------------------------------------------
    def decode_plain(self, g, maps, K, RT, points):
        v = self.config.variant
        out = 0
        if self.uses_local:
            grid = pixels_to_grid(project_points(points, K, RT), self._image_size(K))
            local = sample_maps(maps, grid)
        if self.global_stream is not None:
            gexp = g[:, None, :].expand(-1, points.shape[1], -1)
            out = out + self.global_stream.plain(points, gexp)
        if v in ("two-stream", "binary"):
            out = out + self.local_stream.plain(points, local)
        if v == "one-stream":
            gexp = g[:, None, :].expand(-1, points.shape[1], -1)
            out = self.local_stream.plain(points, torch.cat([gexp, local], dim=-1))
        return out.squeeze(-1) if out.shape[-1] == 1 else out

    def decode_fast(self, global_term, projected, K, RT, points):
        v = self.config.variant
        out = 0
        if self.uses_local:
            grid = pixels_to_grid(project_points(points, K, RT), self._image_size(K))
            local_term = sample_sum(projected, grid)
        if v in ("two-stream", "binary", "global"):
            out = out + self.global_stream.fast(points, global_term)
        if v in ("two-stream", "binary"):
            out = out + self.local_stream.fast(points, local_term)
        if v == "one-stream":
            out = self.local_stream.fast(points, global_term + local_term)
        return out.squeeze(-1) if out.shape[-1] == 1 else out

    def _image_size(self, K):
        # pixels refer to the model-input image (a constant of the model), whatever K is
        return float(self.config.image_size_px)

    def forward(self, images, K, RT, points, fast: bool = True):
        if fast:
            global_term, projected = self.projected_image_features(images)
            return self.decode_fast(global_term, projected, K, RT, points)
        g, maps = self.image_features(images)
        return self.decode_plain(g, maps, K, RT, points)

    def forward_multiview(self, images, K, RT, points):
        """Multi-view: images (B, V, 3, H, W), K (B, V, 3, 3), RT (B, V, 3, 4), points (B, N, 3).

        Global features and sampled local features are max-pooled over the V views before the
        decoders (the plain form: max-pooling does not commute with the projection).
        """
        B, V = images.shape[:2]
        g, maps = self.encoder(images.flatten(0, 1))
        g = g.view(B, V, -1).amax(dim=1)
        N = points.shape[1]
        pts = points[:, None].expand(-1, V, -1, -1).flatten(0, 1)
        Kf, RTf = K.flatten(0, 1), RT.flatten(0, 1)
        grid = pixels_to_grid(project_points(pts, Kf, RTf), self._image_size(Kf))
        local = sample_maps(maps, grid).view(B, V, N, -1).amax(dim=1)
        v = self.config.variant
        out = 0
        gexp = g[:, None, :].expand(-1, N, -1)
        if self.global_stream is not None:
            out = out + self.global_stream.plain(points, gexp)
        if v in ("two-stream", "binary"):
            out = out + self.local_stream.plain(points, local)
        if v == "one-stream":
            out = self.local_stream.plain(points, torch.cat([gexp, local], dim=-1))
        return out.squeeze(-1) if out.shape[-1] == 1 else out

    @staticmethod
    def to_sdf(output: torch.Tensor, variant: str) -> torch.Tensor:
        """Network output -> metric field with the surface at 0 (negative inside)."""
        if variant == "binary":
            return output[..., 1] - output[..., 0]
        return output / cv.SDF_SCALE


def sdf_loss(pred: torch.Tensor, sdf_gt: torch.Tensor, variant: str) -> torch.Tensor:
    """DISN's losses.  pred: (B, N) scaled SDF or (B, N, 2) logits; sdf_gt: (B, N) metric SDF.

    Regression: weighted L1 on SDF_SCALE x SDF, weight 4 where SDF < delta = 0.01, else 1.
    Binary: softmax cross-entropy of inside (sdf < 0, class 0) vs outside (class 1).
    """
    if variant == "binary":
        target = (sdf_gt >= 0).long()
        return F.cross_entropy(pred.reshape(-1, 2), target.reshape(-1))
    weight = torch.where(sdf_gt < cv.SDF_NEAR_DELTA, cv.SDF_NEAR_WEIGHT, cv.SDF_FAR_WEIGHT)
    return (weight * (pred - cv.SDF_SCALE * sdf_gt).abs()).mean()


# --- camera pose ----------------------------------------------------------------------------


def rotation_from_6d(b: torch.Tensor) -> torch.Tensor:
    """(B, 6) -> (B, 3, 3) rotation (Zhou et al. 2019, as the paper): rows R_x, R_y, R_z.

    R_x = N(b_x), R_z = N(R_x x b_y), R_y = R_z x R_x.  Rows are the camera axes (right, down,
    forward) in the object frame, matching :func:`disn_cli.camera.look_at_rotation`.
    """
    bx, by = b[:, :3], b[:, 3:]
    rx = F.normalize(bx, dim=1)
    rz = F.normalize(torch.cross(rx, by, dim=1), dim=1)
    ry = torch.cross(rz, rx, dim=1)
    return torch.stack([rx, ry, rz], dim=1)


class PoseNet(nn.Module):
    """Image -> camera.  forward(images (B,3,H,W)) -> dict with RT (B, 3, 4) and the raw heads.

    ``lookat``: the camera looks at the object's origin from distance 1.75 x ratio,
    ratio = sigmoid in ``distance_ratio_range`` (the code's 0.6-1.0 by default), so
    t = (0, 0, d) (+ R shift with the shift head); ``free``: t is regressed directly (the paper).
    RT includes conventions.VIEW_SCALE: RT = [VIEW_SCALE R | t].
    """

    def __init__(self, config: PoseConfig):
        super().__init__()
        self.config = config
        self.encoder = make_encoder(config.encoder)
        n_out = 6 + (1 if config.parametrisation == "lookat" else 3) + (3 if config.predict_shift else 0)
        self.head = nn.Sequential(
            nn.Linear(config.encoder.global_dim, config.hidden),
            nn.ReLU(inplace=True),
            nn.Linear(config.hidden, config.hidden),
            nn.ReLU(inplace=True),
            nn.Linear(config.hidden, n_out),
        )
        # start near the identity-free average camera: b = (x, y) axes, ratio 0.8
        with torch.no_grad():
            self.head[-1].weight.mul_(0.01)
            self.head[-1].bias.zero_()
            self.head[-1].bias[:6] = torch.tensor([0.0, 0.0, 1.0, 0.0, 1.0, 0.0])

    def forward(self, images):
        g, _ = self.encoder(images)
        out = self.head(g)
        R = rotation_from_6d(out[:, :6])
        B = images.shape[0]
        if self.config.parametrisation == "lookat":
            low, high = self.config.distance_ratio_range
            ratio = torch.sigmoid(out[:, 6]) * (high - low) + low
            t = torch.zeros(B, 3, dtype=out.dtype, device=out.device)
            t = t + torch.stack(
                [torch.zeros_like(ratio), torch.zeros_like(ratio), cv.CAMERA_DISTANCE_UNIT * ratio], dim=1
            )
            rest = out[:, 7:]
        else:
            ratio = None
            t = out[:, 6:9] + out.new_tensor([0.0, 0.0, cv.CAMERA_DISTANCE_UNIT * 0.8])
            rest = out[:, 9:]
        if self.config.predict_shift:
            shift = torch.tanh(rest[:, :3]) * cv.VIEW_REGIMES["hard"]["shift"]
            t = t + (R @ shift[:, :, None])[..., 0]
        RT = torch.cat([cv.VIEW_SCALE * R, t[:, :, None]], dim=2)
        return {"RT": RT, "R": R, "t": t, "ratio": ratio}


def symmetric_cameras(RT: torch.Tensor) -> torch.Tensor:
    """(B, T, 3, 4): each camera RT (B, 3, 4) with the object turned first by every candidate turn
    of :mod:`models.symmetry` (R' = R turn, t kept; T = len(TURN_ANGLES_DEG), index 0 the
    identity).  For a turn that maps the shape onto itself the turned camera sees the same image."""
    turns = torch.from_numpy(candidate_turns()).to(RT)
    rotations = RT[:, None, :, :3] @ turns[None]
    return torch.cat([rotations, RT[:, None, :, 3:].expand(-1, len(turns), -1, -1)], dim=3)


def symmetric_min(values: torch.Tensor, symmetry: torch.Tensor) -> torch.Tensor:
    """(B,) the smallest of values (B, T) over each sample's symmetries, symmetry (B, T) bool
    (column 0, the identity, always counts)."""
    allowed = symmetry.clone()
    allowed[:, 0] = True
    return values.masked_fill(~allowed, float("inf")).min(dim=1).values


def _true_cameras(RT_gt: torch.Tensor, symmetry) -> torch.Tensor:
    """(B, T, 3, 4): the true cameras alone (T = 1), or with their turned copies when the shapes'
    ``symmetry`` (B, T) is given (:func:`symmetric_cameras`)."""
    return RT_gt[:, None] if symmetry is None else symmetric_cameras(RT_gt)


def _best_turn(values: torch.Tensor, symmetry) -> torch.Tensor:
    """(B,) per-turn values (B, T) of :func:`_true_cameras`: the identity's, or the best symmetric one."""
    return values[:, 0] if symmetry is None else symmetric_min(values, symmetry)


def camera_loss(RT_pred, RT_gt, points, symmetry=None) -> torch.Tensor:
    """L_cam: mean squared distance of (B, N, 3) points mapped by predicted vs true RT (camera space).

    ``symmetry`` (B, T) bool, the shapes' turn symmetries (``models.symmetry``): each sample then
    takes the nearest of the true camera's turned copies (:func:`symmetric_cameras`) that see the
    same image, so an unobservable turn neither costs nor pulls the prediction half-way."""
    points = points[:, None]
    per_turn = ((to_camera(points, RT_pred[:, None]) - to_camera(points, _true_cameras(RT_gt, symmetry))) ** 2).sum(-1)
    return _best_turn(per_turn.mean(-1), symmetry).mean()


def reframed_camera(RT_gt, K_model, K_gt) -> torch.Tensor:
    """(B, 3, 4) rigid camera that, read with the fixed model intrinsics K_model (3, 3), sees a
    re-cropped view as its true camera (K_gt = A K_model, RT_gt) does: the crop's zoom ``s``
    brings the object ``s`` times closer and its shift moves the object's centre across the
    image; the rotation is kept.  With ``M = K_model^-1 A K_model``: t' = M t / s (exact for the
    object's centre, up to perspective across its depth).  A lookat network reaches the shift
    only with its shift head (``PoseConfig.predict_shift``)."""
    K_inv = torch.linalg.inv(K_model).expand_as(K_gt)
    A = K_gt @ K_inv
    M = K_inv @ A @ K_model.expand_as(K_gt)
    t = (M @ RT_gt[:, :, 3:4]) / A[:, 0:1, 0:1]
    return torch.cat([RT_gt[:, :, :3], t], dim=2)


def perturbed_camera(RT, turn, distance_factor, offset) -> torch.Tensor:
    """(B, 3, 4) camera RT = [S R | t] moved the way a camera network's error moves it: the object
    turned about its origin by ``turn`` (B, 3, 3) rotations in the object frame (R' = R turn),
    the camera ``distance_factor`` (B,) times as far (t' = factor t) and the object's centre
    shifted in the image by ``offset`` (B, 2), a fraction of the depth (t'_xy += offset t'_z):
    an offset of 0.01 moves it by 0.01 focal lengths."""
    t = RT[:, :, 3] * distance_factor[:, None]
    t = torch.cat([t[:, :2] + offset * t[:, 2:3], t[:, 2:3]], dim=1)
    return torch.cat([RT[:, :, :3] @ turn, t[:, :, None]], dim=2)


def camera_error_parts(RT_pred, RT_true) -> dict[str, torch.Tensor]:
    """The inverse of :func:`perturbed_camera`: per sample (B,) the angle of the object-frame turn
    from RT_true to RT_pred (degrees), the distance factor t'_z / t_z and the image offset of the
    object's centre |t'_xy / t'_z - t_xy / t_z| (focal lengths).  Both cameras are read with one K."""
    R_true = RT_true[:, :, :3] / RT_true[:, :, :3].norm(dim=2, keepdim=True)
    R_pred = RT_pred[:, :, :3] / RT_pred[:, :, :3].norm(dim=2, keepdim=True)
    turn = R_true.transpose(1, 2) @ R_pred
    cos = ((turn.diagonal(dim1=1, dim2=2).sum(1) - 1.0) / 2.0).clamp(-1.0, 1.0)
    t_true, t_pred = RT_true[:, :, 3], RT_pred[:, :, 3]
    offset = t_pred[:, :2] / t_pred[:, 2:3] - t_true[:, :2] / t_true[:, 2:3]
    return {
        "turn_deg": torch.rad2deg(torch.arccos(cos)),
        "distance_factor": t_pred[:, 2] / t_true[:, 2],
        "offset": offset.norm(dim=1),
    }


def camera_loss_reframed(RT_pred, K_model, RT_gt, K_gt, points, symmetry=None) -> torch.Tensor:
    """L_cam for re-cropped views (true camera K_gt = A K, RT_gt) whose predicted RT the CLI reads
    with the fixed model intrinsics K_model (3, 3): :func:`camera_loss` against
    :func:`reframed_camera`.  (A loss on the reprojection alone lets an unsure network shrink the
    object by moving the camera away; this camera-space one does not.)  ``symmetry``: as there."""
    return camera_loss(RT_pred, reframed_camera(RT_gt, K_model, K_gt), points, symmetry)


def camera_errors(RT_pred, RT_gt, K, points, K_pred=None, symmetry=None) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample (d_3D, d_2D px): mean camera-space distance and mean reprojection error.

    ``K_pred``: intrinsics the predicted RT is read with (default ``K``, the true camera's);
    re-cropped views pass the fixed model intrinsics, their d_2D then measured in the crop.
    ``symmetry`` (B, T) bool: the symmetry-aware errors, each the smallest over the true camera's
    turned copies that see the same image (:func:`symmetric_cameras`); None: the paper's."""
    K_pred = K if K_pred is None else K_pred.expand_as(K)
    points, RT_pred, truth = points[:, None], RT_pred[:, None], _true_cameras(RT_gt, symmetry)
    d3 = (to_camera(points, RT_pred) - to_camera(points, truth)).norm(dim=-1).mean(-1)
    uv_pred = project_points(points, K_pred[:, None], RT_pred)
    d2 = (uv_pred - project_points(points, K[:, None], truth)).norm(dim=-1).mean(-1)
    return _best_turn(d3, symmetry), _best_turn(d2, symmetry)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def init_weights(module: nn.Module) -> None:
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.Linear)):
            nn.init.kaiming_uniform_(m.weight, a=math.sqrt(5))
