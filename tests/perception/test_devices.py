"""Backbone devices and inputs: what this machine lacks, and malformed batches, are clear errors."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")

from ctxmem.exceptions import ShapeError, UnknownLabelError, ValidationError  # noqa: E402
from ctxmem.perception.backbone import TorchBackbone, load_backbone, resolve_device  # noqa: E402
from ctxmem.perception.preprocess import Preprocess  # noqa: E402
from ctxmem.perception.resnet import ResNet18  # noqa: E402


def _backbone(
    module: torch.nn.Module, device: str, name: str = "resnet18", identity: str = "resnet18:random"
) -> TorchBackbone:
    """A ResNet-18 backbone on 32-pixel crops."""
    return TorchBackbone(
        module,
        name=name,
        identity=identity,
        feature_dim=512,
        preprocess=Preprocess(64, 32),
        device=device,
    )


@pytest.fixture(scope="module")
def tiny() -> TorchBackbone:
    torch.manual_seed(0)
    return _backbone(ResNet18(), "cpu")


def test_cpu_and_the_default_device_resolve() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(torch.device("cpu")) == torch.device("cpu")
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device(None).type == expected


@pytest.mark.parametrize(
    ("device", "match"),
    [
        ("gpu", "a device name"),
        ("", "a device name"),
        (3, "a device name"),
        (["cpu"], "a device name"),
        ("meta", "one of"),
        ("cuda:99", "GPU|CUDA"),
    ],
)
def test_devices_torch_cannot_use_here_are_refused(device: object, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        resolve_device(device)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'device' parameter of load_backbone"):
        load_backbone(device=device)  # type: ignore[arg-type]


def test_cuda_is_refused_without_cuda_and_matches_the_cpu_with_it(tiny: TorchBackbone) -> None:
    """One test for both kinds of machine, so neither branch is ever skipped."""
    if not torch.cuda.is_available():
        with pytest.raises(ValidationError, match="use 'cpu'"):
            resolve_device("cuda")
        with pytest.raises(ValidationError, match="TorchBackbone"):
            _backbone(ResNet18(), "cuda", name="r", identity="r:0")
        return
    gpu = _backbone(tiny.module, "cuda")
    images = [np.random.default_rng(s).integers(0, 256, (50, 40, 3), np.uint8) for s in range(3)]
    np.testing.assert_allclose(gpu.embed(images), tiny.embed(images), rtol=1e-3, atol=1e-3)
    assert resolve_device("cuda:0").type == "cuda"


def test_load_backbone_checks_its_arguments() -> None:
    with pytest.raises(UnknownLabelError, match="'name'"):
        load_backbone(["resnet18"])  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'weights'"):
        load_backbone(weights=3)  # type: ignore[arg-type]


def test_embed_takes_a_list_of_images(tiny: TorchBackbone) -> None:
    image = np.zeros((20, 20, 3), np.uint8)
    with pytest.raises(ValidationError, match="wrap one image in a list"):
        tiny.embed(image)  # type: ignore[arg-type]
    for bad in (None, 5, "photo.jpg"):
        with pytest.raises(ValidationError, match="'images'"):
            tiny.embed(bad)  # type: ignore[arg-type]
    assert tiny.embed((image,)).shape == (1, 512)


@pytest.mark.parametrize(
    ("batch", "error"),
    [
        (np.zeros((1, 3, 32, 32), np.float32), ValidationError),  # not a tensor
        (torch.zeros((1, 3, 32, 32), dtype=torch.uint8), ValidationError),
        (torch.full((1, 3, 32, 32), float("nan")), ValidationError),
        (torch.zeros((3, 32, 32)), ShapeError),
        (torch.zeros((1, 4, 32, 32)), ShapeError),
    ],
)
def test_features_refuse_malformed_batches(tiny: TorchBackbone, batch: object, error: type) -> None:
    with pytest.raises(error, match="'batch'"):
        tiny.features(batch)  # type: ignore[arg-type]


def test_backbone_parts_are_checked_when_built() -> None:
    from ctxmem.perception.backbone import register_backbone
    from ctxmem.perception.preprocess import Normalization

    with pytest.raises(ValidationError, match="'std'"):
        Normalization((0.5, 0.5, 0.5), (0.5, float("nan"), 0.5))
    with pytest.raises(ValidationError, match="'mean'"):
        Normalization((0.5, 0.5), (0.5, 0.5, 0.5))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'normalization'"):
        Preprocess(normalization="imagenet")  # type: ignore[arg-type]
    kwargs = {"name": "r", "identity": "r:0", "feature_dim": 512, "preprocess": Preprocess()}
    for key, bad in (("feature_dim", "512"), ("identity", ""), ("preprocess", None)):
        with pytest.raises(ValidationError, match=f"'{key}'"):
            TorchBackbone(ResNet18(), **{**kwargs, key: bad}, device="cpu")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'factory'"):
        register_backbone("broken", "not callable")  # type: ignore[arg-type]
