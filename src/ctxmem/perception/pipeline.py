"""The perceptual system: RGB frame → detections of the household's own categories.

The paper's pipeline (§II-B): a COCO detector proposes boxes, every crop is
embedded by an ImageNet backbone, and a nearest-class-mean classifier trained on
a few images of the household's objects names it. YOLO's own labels are
ignored. :class:`PerceptionPipeline` does exactly that, with all crops of a
frame in one backbone batch, and NCM rejection so that clutter becomes
``"unknown"`` (dropped by default) instead of a phantom household object::

    frame (H, W, 3) uint8 ─► detector.detect ─► crops ─► backbone.embed (one batch)
                          ─► NearestClassMean ─► list[Detection] ─► Encoder.encode

Teaching: :func:`teach_from_folder` reads ``DIR/<category>/*.jpg`` (one
sub-folder per category), and :meth:`PerceptionPipeline.save` writes the
class means with the identity of the backbone that made them;
:meth:`PerceptionPipeline.load` refuses a file made by another backbone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ctxmem._optional import require
from ctxmem._validation import check_bool, check_int, check_number, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import NotFittedError, ValidationError
from ctxmem.perception.backbone import Backbone
from ctxmem.perception.detector import Detector
from ctxmem.perception.ncm import NearestClassMean, load_classifier, save_classifier
from ctxmem.perception.preprocess import Image, check_image

__all__ = [
    "IMAGE_EXTENSIONS",
    "PerceptionPipeline",
    "PipelineParams",
    "crop_boxes",
    "read_image",
    "teach_from_folder",
]

#: File suffixes :func:`teach_from_folder` reads.
IMAGE_EXTENSIONS: tuple[str, ...] = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")


class _Encodes(Protocol):
    def encode(self, detections: Sequence[Detection], *, ignore_unknown: bool = ...) -> Any: ...


@dataclass(frozen=True)
class PipelineParams:
    """How detections become classified crops.

    Parameters
    ----------
    crop_margin : float ≥ 0, default 0.1
        Each box grows by this fraction of its width/height on every side
        before cropping (context helps the backbone; clipped to the image).
    min_box_size : int ≥ 1, default 8
        Boxes with a side shorter than this many pixels are dropped.
    keep_unknown : bool, default False
        Report crops the classifier rejects, labelled ``unknown_label``.
    min_confidence : float in [0, 1], default 0.0
        Drop detections whose confidence (detector score × classifier
        probability) is below this.
    """

    crop_margin: float = 0.1
    min_box_size: int = 8
    keep_unknown: bool = False
    min_confidence: float = 0.0

    def __post_init__(self) -> None:
        owner = "PipelineParams"
        check_number(self.crop_margin, "crop_margin", owner, low=0.0, high=2.0)
        check_int(self.min_box_size, "min_box_size", owner, low=1)
        check_bool(self.keep_unknown, "keep_unknown", owner)
        check_number(self.min_confidence, "min_confidence", owner, low=0.0, high=1.0)


def crop_boxes(
    image: Image, boxes: np.ndarray, margin: float = 0.0, min_size: int = 1
) -> tuple[list[Image], np.ndarray]:
    """Crops of ``image`` for boxes (N, 4) xyxy grown by ``margin``; returns crops, kept indices.

    Boxes are clipped to the image and rounded outwards; those with a side under
    ``min_size`` pixels after clipping are skipped. Crops are views, not copies.
    """
    h, w = image.shape[:2]
    crops: list[Image] = []
    kept: list[int] = []
    for i, (x1, y1, x2, y2) in enumerate(np.asarray(boxes, dtype=np.float64).reshape(-1, 4)):
        mx, my = (x2 - x1) * margin, (y2 - y1) * margin
        a = max(0, int(np.floor(x1 - mx)))
        b = max(0, int(np.floor(y1 - my)))
        c = min(w, int(np.ceil(x2 + mx)))
        d = min(h, int(np.ceil(y2 + my)))
        if c - a >= min_size and d - b >= min_size:
            crops.append(image[b:d, a:c])
            kept.append(i)
    return crops, np.array(kept, dtype=np.int64)


class PerceptionPipeline:
    """Detector → crops → backbone → NCM, producing :class:`ctxmem.encoding.Detection` lists.

    Parameters
    ----------
    backbone : Backbone
        Embeds crops (:func:`~ctxmem.perception.backbone.load_backbone`).
    detector : Detector, optional
        Proposes boxes; best run class-agnostic. ``None``: the whole image is
        one crop (useful when the camera already frames one object).
    classifier : NearestClassMean, optional
        Names crops; a new, empty one (cosine, distance rejection) by default.
    params : PipelineParams, optional

    Examples
    --------
    >>> pipeline = PerceptionPipeline(load_backbone(), detector)   # doctest: +SKIP
    >>> pipeline.teach([milk_photo_1, milk_photo_2], "milk")       # doctest: +SKIP
    >>> pipeline.detect(frame)                                     # doctest: +SKIP
    [Detection(label='milk', confidence=0.61, box=(102.0, 40.5, 188.2, 230.0))]
    """

    def __init__(
        self,
        backbone: Backbone,
        detector: Detector | None = None,
        classifier: NearestClassMean | None = None,
        params: PipelineParams | None = None,
    ) -> None:
        if not isinstance(backbone, Backbone):
            raise ValidationError(must("backbone", "PerceptionPipeline", "a Backbone", backbone))
        if detector is not None and not isinstance(detector, Detector):
            raise ValidationError(must("detector", "PerceptionPipeline", "a Detector", detector))
        if classifier is not None and not isinstance(classifier, NearestClassMean):
            raise ValidationError(
                must("classifier", "PerceptionPipeline", "a NearestClassMean", classifier)
            )
        self.backbone = backbone
        self.detector = detector
        self.classifier = classifier if classifier is not None else NearestClassMean()
        self.params = params if params is not None else PipelineParams()

    # -- teaching ----------------------------------------------------------------------
    def teach(self, images: Sequence[Image], label: str) -> int:
        """Learn ``label`` from whole images of it (one backbone batch); returns how many.

        Raises
        ------
        ShapeError, ValidationError
            If an image is not (H, W, 3) ``uint8`` or the label is invalid; nothing
            is learned then.
        """
        for im in images:
            check_image(im, "images", "PerceptionPipeline.teach")
        if len(images) == 0:
            return 0
        feats = self.backbone.embed(list(images))
        self.classifier.learn_many(feats, [label] * len(images))
        return len(images)

    # -- seeing ------------------------------------------------------------------------
    def crops(self, image: Image) -> tuple[list[Image], np.ndarray, np.ndarray]:
        """The crops to classify, their boxes (N, 4) and detector scores (N,)."""
        check_image(image, "image", "PerceptionPipeline.detect")
        h, w = image.shape[:2]
        if self.detector is None:
            return [image], np.array([[0.0, 0.0, w, h]]), np.ones(1)
        found = self.detector.detect(image)
        crops, kept = crop_boxes(
            image, found.boxes, self.params.crop_margin, self.params.min_box_size
        )
        return crops, found.boxes[kept], found.scores[kept]

    def detect(self, image: Image) -> list[Detection]:
        """Objects of the household's categories in an RGB ``uint8`` frame (H, W, 3).

        Each :class:`~ctxmem.encoding.Detection` has the NCM label, confidence
        ``detector score × classifier probability``, and the detector's box in
        image pixels. Rejected crops are dropped unless ``keep_unknown``.

        Raises
        ------
        NotFittedError
            If nothing has been taught.
        ShapeError, ValidationError
            If ``image`` is not (H, W, 3) ``uint8``.
        """
        crops, boxes, scores = self.crops(image)
        if not self.classifier.classes_:
            raise NotFittedError(
                "PerceptionPipeline.detect: no object category taught yet; call teach() or "
                "teach_from_folder() first"
            )
        if not crops:
            return []
        feats = self.backbone.embed(crops)
        columns, proba = self.classifier.predict_proba(feats)
        unknown = self.classifier.params.unknown_label
        out: list[Detection] = []
        for box, score, p in zip(boxes, scores, proba, strict=True):
            k = int(p.argmax())
            label = columns[k]
            confidence = float(np.clip(score * p[k], 0.0, 1.0))
            if label == unknown and not self.params.keep_unknown:
                continue
            if confidence < self.params.min_confidence:
                continue
            b = (float(box[0]), float(box[1]), float(box[2]), float(box[3]))
            out.append(Detection(label, confidence, b))
        return out

    __call__ = detect

    def observe(self, image: Image, encoder: _Encodes) -> Any:
        """``encoder.encode(self.detect(image), ignore_unknown=True)``: the frame's LV."""
        return encoder.encode(self.detect(image), ignore_unknown=True)

    # -- saving ------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the taught class means and the backbone identity to an ``.npz``."""
        return save_classifier(path, self.classifier, self.backbone.identity)

    @classmethod
    def load(
        cls,
        path: str | Path,
        backbone: Backbone,
        detector: Detector | None = None,
        params: PipelineParams | None = None,
    ) -> PerceptionPipeline:
        """A pipeline with the classifier saved at ``path``.

        Raises
        ------
        WeightsError
            If the file is unreadable or was made with another backbone.
        """
        classifier, _ = load_classifier(path, backbone.identity)
        return cls(backbone, detector, classifier, params)


def read_image(path: str | Path) -> Image:
    """An image file as RGB ``uint8`` (H, W, 3) (OpenCV decodes it).

    Raises
    ------
    ValidationError
        If the file cannot be read as an image.
    """
    cv2 = require("cv2", "perception")
    p = Path(path)
    data = np.fromfile(p, dtype=np.uint8) if p.is_file() else np.zeros(0, np.uint8)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        raise ValidationError(must("path", "read_image", "a readable image file", str(p)))
    rgb: Image = np.ascontiguousarray(bgr[:, :, ::-1])
    return rgb


def teach_from_folder(
    pipeline: PerceptionPipeline,
    root: str | Path,
    *,
    batch_size: int = 32,
    extensions: Sequence[str] = IMAGE_EXTENSIONS,
) -> dict[str, int]:
    """Teach every ``root/<category>/`` sub-folder's images as that category.

    Images are whole views of the object (they are not run through the
    detector). Categories are taught in sorted order; returns images per category.

    Raises
    ------
    ValidationError
        If ``root`` is not a folder, holds no category sub-folder with images, or
        an image cannot be read. Everything is read before anything is learned.
    """
    check_int(batch_size, "batch_size", "teach_from_folder", low=1)
    base = Path(root)
    if not base.is_dir():
        raise ValidationError(must("root", "teach_from_folder", "an existing folder", str(base)))
    suffixes = {e.lower() for e in extensions}
    plan: dict[str, list[Path]] = {}
    for folder in sorted(p for p in base.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files = sorted(f for f in folder.iterdir() if f.suffix.lower() in suffixes)
        if files:
            plan[folder.name] = files
    if not plan:
        raise ValidationError(
            must(
                "root",
                "teach_from_folder",
                "a folder with one sub-folder of images per category",
                str(base),
            )
        )
    unknown = pipeline.classifier.params.unknown_label
    if unknown in plan:
        raise ValidationError(
            must("root", "teach_from_folder", f"free of a category named {unknown!r}", str(base))
        )
    images = {label: [read_image(f) for f in files] for label, files in plan.items()}
    counts: dict[str, int] = {}
    for label, ims in images.items():
        for start in range(0, len(ims), batch_size):
            pipeline.teach(ims[start : start + batch_size], label)
        counts[label] = len(ims)
    return counts
