"""The EfficientNet-Lite0 encoder: its ImageNet weights map tensor by tensor and classify real
photos; map sizes; the normalisation and resize inside the network; the DISN interface."""

from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from models.encoders import (
    LITE0_MAP_CHANNELS,
    Lite0Backbone,
    imagenet_weights_path,
    lite0_map_sizes,
    load_imagenet_weights,
)
from models.networks import PoseConfig, PoseNet, SDFConfig, SDFNet, lite0_encoder

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "photos"
#: (photo, ImageNet class index): rocking chair 765, pill bottle 720, mailbag 636
PHOTO_CLASSES = [
    ("triposr/chair.png", 765),
    ("abo_aws-samples/B07GTFSCHB/844a1cce.jpg", 720),
    ("abo_aws-samples/B0799CK52K/528c608a.jpg", 636),
]


def test_every_pretrained_tensor_maps_shape_by_shape():
    state = torch.load(imagenet_weights_path(), map_location="cpu", weights_only=True)
    backbone = Lite0Backbone()
    own = backbone.state_dict()
    assert set(state) - set(own) == {"_fc.weight", "_fc.bias"}
    assert set(own) == set(state) - {"_fc.weight", "_fc.bias"}
    for key, value in own.items():
        assert state[key].shape == value.shape, key
    classifier = load_imagenet_weights(backbone)
    assert classifier.weight.shape == (1000, 1280)
    for key, value in backbone.state_dict().items():
        assert torch.equal(value, state[key]), key


def test_a_mismatching_file_is_refused(tmp_path):
    state = torch.load(imagenet_weights_path(), map_location="cpu", weights_only=True)
    state["_blocks.3._bn1.weight"] = torch.zeros(7)
    del state["_conv_head.weight"]
    bad = tmp_path / "bad.pth"
    torch.save(state, bad)
    with pytest.raises(ValueError, match="_conv_head.weight"):
        load_imagenet_weights(Lite0Backbone(), bad)


def _photo(path: Path, size: int) -> torch.Tensor:
    """A photo as the project feeds it: size x size RGB in [0, 1], transparency on white."""
    rgba = np.asarray(Image.open(path).convert("RGBA").resize((size, size), Image.BICUBIC), np.float32) / 255
    rgb = rgba[..., :3] * rgba[..., 3:] + (1.0 - rgba[..., 3:])
    return torch.from_numpy(rgb.transpose(2, 0, 1).copy())[None]


@pytest.mark.skipif(not PHOTOS.is_dir(), reason="../shared/data/photos not present")
def test_pretrained_encoder_classifies_real_photos():
    """137 px inputs in [0, 1] (what the project feeds), resized to 224 and ImageNet-normalised
    inside the network: the pretrained classifier's top-1 class is the photo's."""
    net = SDFNet(SDFConfig(encoder=lite0_encoder(224), point_widths=(16,), decoder_widths=(16,))).eval()
    classifier = load_imagenet_weights(net.encoder.backbone)
    with torch.no_grad():
        for name, expected in PHOTO_CLASSES:
            logits = net.encoder.classify(_photo(PHOTOS / name, 137), classifier)
            assert int(logits.argmax()) == expected, (name, logits.topk(3).indices.tolist())


@pytest.mark.parametrize("input_px", [137, 224])
def test_maps_and_global_feature_shapes(input_px):
    enc = lite0_encoder(input_px, global_dim=48)
    assert enc.widths == LITE0_MAP_CHANNELS == (16, 24, 40, 112, 320) and enc.local_dim == 512
    net = PoseNet(PoseConfig(encoder=enc, hidden=16)).eval()
    with torch.no_grad():
        g, maps = net.encoder(torch.rand(2, 3, 137, 137))
    assert g.shape == (2, 48)
    assert [m.shape[1] for m in maps] == list(enc.widths)
    assert [m.shape[-1] for m in maps] == [m.shape[-2] for m in maps] == enc.map_sizes() == lite0_map_sizes(input_px)
    assert lite0_map_sizes(137) == [69, 35, 18, 9, 5] and lite0_map_sizes(224) == [112, 56, 28, 14, 7]


def test_normalisation_is_inside_the_network():
    """A white image (the background) is normalised to ImageNet's white, not fed as 1.0."""
    net = SDFNet(SDFConfig(encoder=lite0_encoder(137), point_widths=(16,), decoder_widths=(16,)))
    x = net.encoder.prepare(torch.ones(1, 3, 137, 137))
    assert torch.allclose(
        x[0, :, 0, 0], (1 - torch.tensor([0.485, 0.456, 0.406])) / torch.tensor([0.229, 0.224, 0.225])
    )
    assert net.encoder.prepare(torch.ones(1, 3, 137, 137)).shape[-1] == 137
    net224 = SDFNet(SDFConfig(encoder=lite0_encoder(224), point_widths=(16,), decoder_widths=(16,)))
    assert net224.encoder.prepare(torch.ones(1, 3, 137, 137)).shape[-1] == 224
