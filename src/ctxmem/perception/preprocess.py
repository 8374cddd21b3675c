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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from ctxmem.exceptions import MissingDependencyError

try:
    import torch
    import torch.nn.functional as F
except ImportError as e:  # a core-only install
    raise MissingDependencyError(
        "'torch' is needed for perception; install it with: pip install 'ctxmem[perception]'"
    ) from e

from ctxmem._validation import check_in, check_int, must
from ctxmem.exceptions import ShapeError, ValidationError

__all__ = [
    "IMAGENET_NORMALIZATION",
    "INCEPTION_NORMALIZATION",
    "Image",
    "Normalization",
    "Preprocess",
    "check_image",
    "check_images",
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
        for name, values in (("mean", self.mean), ("std", self.std)):
            try:
                floats = [float(v) for v in values]
            except (TypeError, ValueError) as e:
                raise ValidationError(must(name, "Normalization", "3 real numbers", values)) from e
            if len(floats) != 3 or not all(math.isfinite(v) for v in floats):
                raise ValidationError(must(name, "Normalization", "3 finite numbers", values))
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

    Notes
    -----
    Resizing the shorter side of a very elongated crop to ``resize`` would make
    its longer side huge (a 1 × 4000 px crop: 256 × 1 024 000 px, 3 GB of
    floats) only for the centre crop to throw almost all of it away. When the
    resized image would hold more than ``4 · resize²`` pixels (an aspect ratio
    above 4), only the central part of the crop that the centre crop keeps
    (plus the resampling filter's reach) is resized, so the resized image never
    exceeds ``6 · resize²`` pixels whatever the crop's shape (the filter's reach
    adds at most 5 source pixels, ≤ 5 · resize output pixels, to the crop); the
    result matches the full resize up to a sub-pixel shift. Crops of aspect
    ratio up to 4 are resized exactly as torchvision does.
    """

    resize: int = 256
    crop: int = 224
    mode: str = "center"
    normalization: Normalization = IMAGENET_NORMALIZATION

    def __post_init__(self) -> None:
        check_int(self.crop, "crop", "Preprocess", low=8)
        check_int(self.resize, "resize", "Preprocess", low=self.crop)
        check_in(self.mode, "mode", "Preprocess", ("center", "squash"))
        if not isinstance(self.normalization, Normalization):
            raise ValidationError(
                must("normalization", "Preprocess", "a Normalization", self.normalization)
            )

    def __call__(self, image: Image, device: torch.device | None = None) -> torch.Tensor:
        """One image (H, W, 3) uint8 → a float32 tensor (3, crop, crop).

        Raises
        ------
        ShapeError, ValidationError
            If ``image`` is not an RGB ``uint8`` array (H, W, 3) with H, W ≥ 1.
        """
        image = check_image(image, "image", "Preprocess")
        if self.mode == "squash":
            x = _resize(image_to_tensor(image, device)[None], self.crop, self.crop)
        else:
            h, w = image.shape[:2]
            scale = self.resize / min(h, w)
            # torchvision: the shorter side gets exactly `resize`, the other int(size·ratio)
            nh, nw = (self.resize, int(w * scale)) if h <= w else (int(h * scale), self.resize)
            nh, nw = max(nh, self.crop), max(nw, self.crop)
            top, left = round((nh - self.crop) / 2.0), round((nw - self.crop) / 2.0)
            if nh * nw > 4 * self.resize**2:
                image, nh, nw, top, left = _central_part(image, nh, nw, top, left, self.crop)
            x = _resize(image_to_tensor(image, device)[None], nh, nw)
            x = x[..., top : top + self.crop, left : left + self.crop]
        mean = torch.tensor(self.normalization.mean, device=x.device).view(1, 3, 1, 1)
        std = torch.tensor(self.normalization.std, device=x.device).view(1, 3, 1, 1)
        return ((x - mean) / std)[0]

    def batch(self, images: Sequence[Image], device: torch.device | None = None) -> torch.Tensor:
        """Several images of any sizes → one float32 batch (N, 3, crop, crop).

        Raises
        ------
        ShapeError, ValidationError
            If ``images`` is not a list of RGB ``uint8`` arrays (H, W, 3).
        """
        images = check_images(images, "images", "Preprocess.batch", each=False)
        if len(images) == 0:
            return torch.empty((0, 3, self.crop, self.crop), device=device)
        return torch.stack([self(im, device) for im in images])


def _central_part(
    image: Image, nh: int, nw: int, top: int, left: int, crop: int
) -> tuple[Image, int, int, int, int]:
    """The part of ``image`` that the crop at (top, left) of its (nh, nw) resize sees.

    Along the longer axis (source length L resized to n, so L / n source pixels
    per output pixel), the crop starting at output pixel ``off`` covers source
    ``[off · L/n, (off + crop) · L/n)``; the bilinear, antialiased filter reaches
    ``max(1, L / n)`` source pixels further on each side, plus one for rounding.
    That slab is kept and resized to the same scale; returns it, its resized
    size and where the crop starts in it.
    """
    h, w = image.shape[:2]
    axis, length, n, off = (0, h, nh, top) if nh >= nw else (1, w, nw, left)
    ratio = length / n
    reach = math.ceil(max(1.0, ratio)) + 1
    first, last = off * ratio, (off + crop) * ratio
    start = max(0, math.floor(first) - reach)
    stop = min(length, math.ceil(last) + reach)
    keep = stop - start
    size = max(crop, round(keep / ratio))
    off2 = min(round((first - start) * size / keep), size - crop)
    part: Image = image[start:stop] if axis == 0 else image[:, start:stop]
    return (part, size, nw, off2, left) if axis == 0 else (part, nh, size, top, off2)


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
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 4)):
        hint = (
            "an RGB image of shape (H, W, 3) (a grey image g: np.stack([g] * 3, axis=-1); "
            "RGBA: image[:, :, :3])"
        )
        raise ShapeError(must(name, owner, hint, image))
    if image.ndim != 3 or image.shape[2] != 3:
        raise ShapeError(must(name, owner, "an RGB image of shape (H, W, 3)", image))
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise ShapeError(must(name, owner, "an image with at least one pixel", image))
    if image.dtype != np.uint8:
        raise ValidationError(
            must(name, owner, "of dtype uint8 (scale float images by 255 and cast)", image)
        )
    return image


def check_images(images: Any, name: str, owner: str, *, each: bool = True) -> list[Image]:
    """Return ``images`` as a list if it is a sequence of RGB ``uint8`` images, or raise.

    ``each=False`` checks only that it is a list or tuple (the images are checked later).

    Raises
    ------
    ValidationError
        If ``images`` is one array or not a list/tuple, or an image has another dtype.
    ShapeError
        If an image is not (H, W, 3) with H, W ≥ 1.
    """
    if isinstance(images, np.ndarray):
        raise ValidationError(
            must(name, owner, "a list of images (wrap one image in a list)", images)
        )
    if not isinstance(images, Sequence) or isinstance(images, (str, bytes)):
        raise ValidationError(must(name, owner, "a list of RGB uint8 images", images))
    out = list(images)
    if each:
        for im in out:
            check_image(im, name, owner)
    return out


def image_to_tensor(image: Image, device: torch.device | None = None) -> torch.Tensor:
    """(H, W, 3) uint8 → (3, H, W) float32 tensor scaled to [0, 1].

    Raises
    ------
    ShapeError, ValidationError
        If ``image`` is not an RGB ``uint8`` array (H, W, 3) with H, W ≥ 1.
    """
    check_image(image, "image", "image_to_tensor")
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
