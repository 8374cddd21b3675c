"""ResNet-18 layout, EfficientNet-Lite0 on a real photo, preprocessing, the backbone registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")

from ctxmem.exceptions import ShapeError, UnknownLabelError, ValidationError, WeightsError  # noqa: E402
from ctxmem.perception.backbone import (  # noqa: E402
    Backbone,
    TorchBackbone,
    load_backbone,
    load_weights,
    register_backbone,
)
from ctxmem.perception.efficientnet import EfficientNetLite0, packaged_weights_path  # noqa: E402
from ctxmem.perception.preprocess import (  # noqa: E402
    IMAGENET_NORMALIZATION,
    Preprocess,
    imagenet_preprocess,
)
from ctxmem.perception.resnet import ResNet18  # noqa: E402

DATA = Path(__file__).parent / "data"


def _reference_layout() -> list[tuple[str, tuple[int, ...]]]:
    rows = []
    for line in (DATA / "resnet18_state_dict.txt").read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        name, shape = line.split()
        dims = tuple(int(s) for s in shape.strip("()").split(",") if s)
        rows.append((name, dims))
    return rows


@pytest.fixture(scope="module")
def resnet() -> ResNet18:
    torch.manual_seed(0)
    return ResNet18().eval()


@pytest.fixture(scope="module")
def lite0() -> TorchBackbone:
    backbone = load_backbone(device="cpu")
    assert isinstance(backbone, TorchBackbone)
    return backbone


@pytest.fixture(scope="module")
def coffee() -> np.ndarray:
    data = pytest.importorskip("skimage.data", reason="the test photo comes with scikit-image")
    return np.asarray(data.coffee())


def test_resnet18_state_dict_matches_torchvision_layout(resnet: ResNet18) -> None:
    got = [(k, tuple(v.shape)) for k, v in resnet.state_dict().items()]
    assert got == _reference_layout()


def test_resnet18_strict_round_trip_and_feature_shape(resnet: ResNet18, tmp_path: Path) -> None:
    path = tmp_path / "resnet18.pth"
    torch.save(resnet.state_dict(), path)
    other = load_weights(ResNet18(), path).eval()
    x = torch.randn(2, 3, 224, 224)
    with torch.inference_mode():
        a, b = resnet.features(x), other.features(x)
        logits = other(x)
    assert a.shape == (2, 512)
    assert logits.shape == (2, 1000)
    assert torch.equal(a, b)


def test_resnet18_backbone_needs_weights_and_names_them(resnet: ResNet18, tmp_path: Path) -> None:
    with pytest.raises(WeightsError, match="resnet18-f37072fd"):
        load_backbone("resnet18")
    path = tmp_path / "r18.pth"
    torch.save(resnet.state_dict(), path)
    backbone = load_backbone(weights=path, device="cpu")  # weights given: resnet18 by default
    assert backbone.identity.startswith("resnet18:")
    feats = backbone.embed([np.zeros((40, 30, 3), np.uint8), np.full((300, 200, 3), 9, np.uint8)])
    assert feats.shape == (2, 512)
    assert feats.dtype == np.float64


def test_corrupt_truncated_and_mismatched_weights_raise(resnet: ResNet18, tmp_path: Path) -> None:
    good = tmp_path / "good.pth"
    torch.save(resnet.state_dict(), good)
    truncated = tmp_path / "truncated.pth"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    garbage = tmp_path / "garbage.pth"
    garbage.write_bytes(b"not a checkpoint at all" * 10)
    for bad in (truncated, garbage, tmp_path / "missing.pth"):
        with pytest.raises(WeightsError, match=bad.name):
            load_weights(ResNet18(), bad)
    with pytest.raises(WeightsError, match="does not match ResNet18"):
        load_weights(ResNet18(), packaged_weights_path())
    state = resnet.state_dict()
    state["fc.weight"] = torch.zeros(10, 512)
    wrong_shape = tmp_path / "wrong_shape.pth"
    torch.save(state, wrong_shape)
    with pytest.raises(WeightsError, match=r"fc\.weight"):
        load_weights(ResNet18(), wrong_shape)


def test_efficientnet_lite0_loads_packaged_weights_strictly() -> None:
    model = EfficientNetLite0()
    state = torch.load(packaged_weights_path(), map_location="cpu", weights_only=True)
    assert set(state) == set(model.state_dict())
    load_weights(model, packaged_weights_path())  # strict


def test_efficientnet_lite0_recognises_the_coffee_cup(
    lite0: TorchBackbone, coffee: np.ndarray
) -> None:
    batch = lite0.preprocess.batch([coffee])
    with torch.inference_mode():
        logits = lite0.module(batch)
    top5 = set(logits[0].topk(5).indices.tolist())
    # ImageNet 967 espresso, 968 cup, 504 coffee mug
    assert top5 & {967, 968, 504}
    assert int(logits[0].argmax()) in {967, 968, 504}


def test_default_backbone_embeds_a_batch(lite0: TorchBackbone, coffee: np.ndarray) -> None:
    assert isinstance(lite0, Backbone)
    assert lite0.identity.startswith("efficientnet-lite0:")
    assert lite0.feature_dim == 1280
    crops = [coffee, coffee[100:300, 150:400], np.zeros((5, 7, 3), np.uint8)]
    feats = lite0.embed(crops)
    assert feats.shape == (3, 1280)
    assert np.isfinite(feats).all()
    one = lite0.embed([coffee[100:300, 150:400]])
    np.testing.assert_allclose(one[0], feats[1], rtol=1e-4, atol=1e-4)  # batching changes nothing
    assert lite0.max_batch == 8
    lite0.max_batch = 2  # passes of 2 give the same features as one pass
    try:
        np.testing.assert_allclose(lite0.embed(crops), feats, rtol=1e-4, atol=1e-4)
    finally:
        lite0.max_batch = 8
    assert lite0.embed([]).shape == (0, 1280)


@pytest.mark.parametrize(
    ("image", "error"),
    [
        (np.zeros((32, 32), np.uint8), ShapeError),
        (np.zeros((32, 32, 4), np.uint8), ShapeError),
        (np.zeros((0, 32, 3), np.uint8), ShapeError),
        (np.zeros((32, 32, 3), np.float32), ValidationError),
        ([[1, 2, 3]], ValidationError),
    ],
)
def test_bad_images_are_refused(lite0: TorchBackbone, image: object, error: type) -> None:
    with pytest.raises(error, match="'image'"):
        lite0.embed([image])  # type: ignore[list-item]


def test_unknown_backbone_and_plugging_your_own() -> None:
    with pytest.raises(UnknownLabelError, match="'nope'"):
        load_backbone("nope")

    class MeanColour:
        identity = "mean-colour:v1"
        feature_dim = 3

        def embed(self, images: list[np.ndarray]) -> np.ndarray:
            return np.array([im.reshape(-1, 3).mean(axis=0) for im in images], dtype=np.float64)

    register_backbone("mean-colour", lambda weights, device: MeanColour(), replace=True)
    backbone = load_backbone("mean-colour")
    assert isinstance(backbone, Backbone)
    with pytest.raises(ValidationError, match="already|registered"):
        register_backbone("mean-colour", lambda weights, device: MeanColour())


def test_imagenet_preprocess_normalises_and_centre_crops() -> None:
    image = np.full((300, 400, 3), 128, np.uint8)
    x = imagenet_preprocess(image)
    assert x.shape == (3, 224, 224)
    mean = np.array(IMAGENET_NORMALIZATION.mean)
    std = np.array(IMAGENET_NORMALIZATION.std)
    expected = (128 / 255 - mean) / std
    np.testing.assert_allclose(x.mean(dim=(1, 2)).numpy(), expected, rtol=1e-5)
    # a wide image: the centre crop keeps the middle and drops the sides
    wide = np.zeros((256, 1024, 3), np.uint8)
    wide[:, 400:624] = 255
    y = imagenet_preprocess(wide)
    white = (1.0 - mean[0]) / std[0]
    assert torch.allclose(y[0], torch.full((224, 224), float(white)), atol=1e-4)
    squash = Preprocess(mode="squash")(wide)
    assert squash.shape == (3, 224, 224)
    assert float(squash[0].min()) < 0  # squashing keeps the black sides
    with pytest.raises(ValidationError, match="'mode'"):
        Preprocess(mode="stretch")


@pytest.mark.parametrize("model_class", [ResNet18, EfficientNetLite0])
def test_fused_batchnorm_gives_the_same_features(model_class: type) -> None:
    torch.manual_seed(1)
    model = model_class().eval()
    for m in model.modules():  # non-trivial statistics, so that folding has work to do
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    fused = model.fused()
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())  # original kept
    x = torch.randn(2, 3, 96, 128)
    with torch.inference_mode():
        a, b = model.features(x), fused.features(x)
    torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-4)
