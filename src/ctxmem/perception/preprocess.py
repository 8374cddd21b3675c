"""Image checks and the preprocessing each backbone expects.

Images enter ctxmem as RGB ``uint8`` arrays of shape (H, W, 3), the layout
OpenCV gives after ``cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)`` and scikit-image
and PIL give directly. :func:`imagenet_preprocess` is the standard ImageNet
evaluation transform — shorter side resized to 256 (bilinear, antialiased),
centre crop 224 × 224, per-channel mean/std normalisation — the transform
torchvision applies for its ResNet-18 weights, written with torch only.

>>> import numpy as np
>>> from ctxmem.perception.preprocess import imagenet_preprocess
>>> imagenet_preprocess(np.zeros((480, 640, 3), dtype=np.uint8)).shape
torch.Size([3, 224, 224])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
import torch
import torch.nn.functional as F

from ctxmem._validation import check_in, check_int, must
from ctxmem.exceptions import ShapeError, ValidationError

__all__ = [
    "IMAGENET_NORMALIZATION",
    "INCEPTION_NORMALIZATION",
    "Image",
    "Normalization",
    "Preprocess",
    "check_image",
    "image_to_tensor",
    "imagenet_preprocess",
]

#: An RGB image: (H, W, 3) ``uint8``.
Image: TypeAlias = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class Normalization:
    """Per-channel ``(x / 255 − mean) / std`` on RGB.

    Parameters
    ----------
    mean, std : tuple of 3 floats
        Channel means and standard deviations on the [0, 1] scale; ``std > 0``.
    """

    mean: tuple[float, float, float]
    std: tuple[float, float, float]

    def __post_init__(self) -> None:
        if len(self.mean) != 3 or len(self.std) != 3:
            raise ValidationError(
                must("mean/std", "Normalization", "3 values each", (self.mean, self.std))
            )
        if min(self.std) <= 0:
            raise ValidationError(must("std", "Normalization", "positive", self.std))


#: torchvision's ImageNet statistics (ResNet-18).
IMAGENET_NORMALIZATION = Normalization((0.485, 0.456, 0.406), (0.229, 0.224, 0.225))
#: ``(x − 0.5) / 0.5``: TensorFlow/Inception scaling to [−1, 1] (EfficientNet-Lite).
INCEPTION_NORMALIZATION = Normalization((0.5, 0.5, 0.5), (0.5, 0.5, 0.5))


@dataclass(frozen=True)
class Preprocess:
    """How a crop becomes a network input.

    Parameters
    ----------
    resize : int, default 256
        ``mode="center"``: the shorter side is resized to this many pixels.
    crop : int, default 224
        Side of the square network input.
    mode : {"center", "squash"}, default "center"
        ``"center"``: resize the shorter side to ``resize``, then take the
        central ``crop × crop`` (ImageNet evaluation). ``"squash"``: resize the
        whole image to ``crop × crop`` ignoring its aspect ratio (keeps all of a
        tight detection box).
    normalization : Normalization, default IMAGENET_NORMALIZATION
    """

    resize: int = 256
    crop: int = 224
    mode: str = "center"
    normalization: Normalization = IMAGENET_NORMALIZATION

    def __post_init__(self) -> None:
        check_int(self.crop, "crop", "Preprocess", low=8)
        check_int(self.resize, "resize", "Preprocess", low=self.crop)
        check_in(self.mode, "mode", "Preprocess", ("center", "squash"))

    def __call__(self, image: Image, device: torch.device | None = None) -> torch.Tensor:
        """One image (H, W, 3) uint8 → a float32 tensor (3, crop, crop)."""
        x = image_to_tensor(check_image(image, "image", "Preprocess"), device)[None]
        h, w = x.shape[-2:]
        if self.mode == "squash":
            x = _resize(x, self.crop, self.crop)
        else:
            scale = self.resize / min(h, w)
            # torchvision: the shorter side gets exactly `resize`, the other int(size·ratio)
            nh, nw = (self.resize, int(w * scale)) if h <= w else (int(h * scale), self.resize)
            x = _resize(x, max(nh, self.crop), max(nw, self.crop))
            top = round((x.shape[-2] - self.crop) / 2.0)
            left = round((x.shape[-1] - self.crop) / 2.0)
            x = x[..., top : top + self.crop, left : left + self.crop]
        mean = torch.tensor(self.normalization.mean, device=x.device).view(1, 3, 1, 1)
        std = torch.tensor(self.normalization.std, device=x.device).view(1, 3, 1, 1)
        return ((x - mean) / std)[0]

    def batch(self, images: Sequence[Image], device: torch.device | None = None) -> torch.Tensor:
        """Several images of any sizes → one float32 batch (N, 3, crop, crop)."""
        if len(images) == 0:
            return torch.empty((0, 3, self.crop, self.crop), device=device)
        return torch.stack([self(im, device) for im in images])


def _resize(x: torch.Tensor, h: int, w: int) -> torch.Tensor:
    if x.shape[-2] == h and x.shape[-1] == w:
        return x
    return F.interpolate(x, size=(h, w), mode="bilinear", antialias=True, align_corners=False)


def check_image(image: Any, name: str, owner: str) -> Image:
    """Return ``image`` if it is an RGB ``uint8`` array (H, W, 3) with H, W ≥ 1, or raise.

    Raises
    ------
    ShapeError
        If it is not a 3-D array with 3 channels, or has an empty side.
    ValidationError
        If it is not a numpy array of dtype ``uint8``.
    """
    if not isinstance(image, np.ndarray):
        raise ValidationError(must(name, owner, "a numpy array (H, W, 3) of uint8", image))
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ShapeError(must(name, owner, "an RGB image of shape (H, W, 3)", image))
    if image.dtype != np.uint8:
        raise ValidationError(
            must(name, owner, "of dtype uint8 (scale float images by 255 and cast)", image)
        )
    return image


def image_to_tensor(image: Image, device: torch.device | None = None) -> torch.Tensor:
    """(H, W, 3) uint8 → (3, H, W) float32 tensor scaled to [0, 1]."""
    t = torch.from_numpy(np.ascontiguousarray(image))
    if device is not None:
        t = t.to(device)
    return t.permute(2, 0, 1).float().div_(255.0)


def imagenet_preprocess(
    image: Image,
    *,
    resize: int = 256,
    crop: int = 224,
    normalization: Normalization = IMAGENET_NORMALIZATION,
) -> torch.Tensor:
    """The ImageNet evaluation transform: (H, W, 3) uint8 → (3, crop, crop) float32.

    Shorter side resized to ``resize`` (bilinear with antialiasing, like
    torchvision's ``Resize``), centre crop ``crop × crop``, then
    ``(x / 255 − mean) / std`` per RGB channel.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), dtype uint8
        An RGB image.
    resize, crop : int
        Shorter side after resizing; side of the square crop.
    normalization : Normalization
        Defaults to the ImageNet statistics used by torchvision's ResNet-18.

    Returns
    -------
    torch.Tensor of shape (3, crop, crop)

    Raises
    ------
    ShapeError, ValidationError
        If ``image`` is not an (H, W, 3) ``uint8`` array.
    """
    return Preprocess(resize, crop, "center", normalization)(image)
