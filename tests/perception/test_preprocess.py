"""Preprocessing: bounded work for elongated crops, and bad images refused everywhere."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="perception needs torch (ctxmem[perception])")

import ctxmem.perception.preprocess as pp  # noqa: E402
from ctxmem.exceptions import ShapeError, ValidationError  # noqa: E402


def _gradient(h: int, w: int) -> np.ndarray:
    ramp = np.add.outer(np.linspace(0, 120, h), np.linspace(0, 120, w))
    return np.repeat(ramp[..., None], 3, axis=-1).astype(np.uint8)


def _full_resize_reference(image: np.ndarray, p: pp.Preprocess) -> torch.Tensor:
    """The ImageNet transform with the whole image resized (what torchvision does)."""
    h, w = image.shape[:2]
    scale = p.resize / min(h, w)
    nh, nw = (p.resize, int(w * scale)) if h <= w else (int(h * scale), p.resize)
    x = pp._resize(pp.image_to_tensor(image)[None], max(nh, p.crop), max(nw, p.crop))
    top, left = round((x.shape[-2] - p.crop) / 2), round((x.shape[-1] - p.crop) / 2)
    x = x[..., top : top + p.crop, left : left + p.crop]
    mean = torch.tensor(p.normalization.mean).view(1, 3, 1, 1)
    std = torch.tensor(p.normalization.std).view(1, 3, 1, 1)
    return ((x - mean) / std)[0]


@pytest.mark.parametrize("shape", [(1, 4000), (4000, 1), (2, 100_000), (3, 3)])
def test_elongated_crops_cost_a_bounded_resize(
    shape: tuple[int, int], monkeypatch: pytest.MonkeyPatch
) -> None:
    sizes: list[tuple[int, int]] = []
    resize = pp._resize

    def recording(x: torch.Tensor, h: int, w: int) -> torch.Tensor:
        sizes.append((h, w))
        return resize(x, h, w)

    monkeypatch.setattr(pp, "_resize", recording)
    p = pp.Preprocess()
    out = p(np.zeros((*shape, 3), np.uint8))
    assert out.shape == (3, 224, 224)
    ((h, w),) = sizes
    assert h * w <= 6 * p.resize**2  # not 256 × 1 024 000 px for a 1 × 4000 crop


@pytest.mark.parametrize("shape", [(300, 1100), (280, 290), (1000, 260), (40, 30)])
def test_ordinary_crops_are_resized_exactly_as_before(shape: tuple[int, int]) -> None:
    image = _gradient(*shape)
    p = pp.Preprocess()
    assert torch.equal(p(image), _full_resize_reference(image, p))


@pytest.mark.parametrize(
    "shape", [(100, 700), (700, 90), (256, 1400), (20, 3000), (1, 4000), (3, 5000)]
)
def test_elongated_crops_match_the_full_resize(shape: tuple[int, int]) -> None:
    image = _gradient(*shape)
    image[:, shape[1] // 2] = 255  # a sharp line through the centre must stay in place
    image[shape[0] // 2, :] = 255
    p = pp.Preprocess()
    got, want = p(image), _full_resize_reference(image, p)
    assert float((got - want).abs().mean()) < 0.01  # 1/255 is 0.017 after normalising
    assert float((got - want).abs().max()) < 0.05


BAD_IMAGES = [
    (np.zeros((10, 10), np.uint8), ShapeError),
    (np.zeros((10, 10, 4), np.uint8), ShapeError),
    (np.zeros((0, 10, 3), np.uint8), ShapeError),
    (np.zeros((10, 10, 3), np.float32), ValidationError),
    (np.full((10, 10, 3), np.nan), ValidationError),
    ("photo.jpg", ValidationError),
]


@pytest.mark.parametrize(("image", "error"), BAD_IMAGES)
def test_every_preprocessing_entry_point_refuses_a_bad_image(image: object, error: type) -> None:
    p = pp.Preprocess()
    for call in (
        p,
        pp.imagenet_preprocess,
        pp.image_to_tensor,
        lambda im: p.batch([im]),
        lambda im: pp.Preprocess(mode="squash")(im),
    ):
        with pytest.raises(error, match="'image"):
            call(image)


def test_a_batch_must_be_a_list_of_images() -> None:
    p = pp.Preprocess()
    with pytest.raises(ValidationError, match="wrap one image in a list"):
        p.batch(np.zeros((10, 10, 3), np.uint8))  # type: ignore[arg-type]
    for not_a_list in (None, 3, "a.jpg"):
        with pytest.raises(ValidationError, match="'images'"):
            p.batch(not_a_list)  # type: ignore[arg-type]
    assert p.batch([]).shape == (0, 3, 224, 224)
