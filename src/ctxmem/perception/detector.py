"""The detector interface and the geometry every YOLO needs: letterboxing, decoding, NMS.

A detector is anything with this shape (a :class:`typing.Protocol`)::

    class Detector(Protocol):
        class_names: Sequence[str]
        def detect(self, image: Image) -> Detections: ...

``image`` is RGB ``uint8`` (H, W, 3); :class:`Detections` holds boxes in that
image's pixels. The paper ignores YOLO's own labels and re-classifies every
crop with its NCM, so detectors here can run *class-agnostic*
(``DetectorParams(class_agnostic=True)``): suppression across classes, and the
score is the detector's confidence that *some* object is there.

The helpers are pure functions, tested on their own: :func:`letterbox_geometry`
(darknet's aspect-preserving resize into the network input),
:func:`unletterbox_boxes` (back to image pixels) and :func:`nms` (greedy
non-maximum suppression, per class or across classes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import torch
import torch.nn.functional as F

from ctxmem._typing import FloatArray, IntArray
from ctxmem._validation import check_bool, check_int, check_number, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import ShapeError, UnknownLabelError, ValidationError
from ctxmem.perception.preprocess import Image, check_image, image_to_tensor

__all__ = [
    "Detections",
    "Detector",
    "DetectorParams",
    "LetterboxGeometry",
    "box_iou",
    "cxcywh_to_xyxy",
    "letterbox",
    "letterbox_geometry",
    "nms",
    "postprocess",
    "read_class_names",
    "resolve_classes",
    "unletterbox_boxes",
]


@dataclass(frozen=True)
class Detections:
    """What a detector found in one image.

    Parameters
    ----------
    boxes : ndarray of shape (N, 4)
        ``(x1, y1, x2, y2)`` in the image's pixels.
    scores : ndarray of shape (N,)
        Confidence in [0, 1], sorted decreasing.
    class_ids : ndarray of shape (N,)
        Index into ``class_names`` of the detector's best class.
    class_names : tuple of str
        The detector's vocabulary (COCO's 80 names for the YOLOs).
    """

    boxes: FloatArray
    scores: FloatArray
    class_ids: IntArray
    class_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = self.scores.shape[0]
        if self.boxes.shape != (n, 4) or self.class_ids.shape != (n,):
            raise ShapeError(
                f"Detections need boxes (N, 4), scores (N,), class_ids (N,); got "
                f"{self.boxes.shape}, {self.scores.shape}, {self.class_ids.shape}"
            )

    def __len__(self) -> int:
        return int(self.scores.shape[0])

    @property
    def labels(self) -> list[str]:
        """The detector's class name of each box."""
        return [self.class_names[int(i)] for i in self.class_ids]

    def to_detections(self) -> list[Detection]:
        """As :class:`ctxmem.encoding.Detection` records with the detector's own labels."""
        return [
            Detection(label, float(s), (float(b[0]), float(b[1]), float(b[2]), float(b[3])))
            for label, s, b in zip(self.labels, self.scores, self.boxes, strict=True)
        ]

    @classmethod
    def empty(cls, class_names: Sequence[str] = ()) -> Detections:
        """No detections."""
        return cls(np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype=np.int64), tuple(class_names))


@runtime_checkable
class Detector(Protocol):
    """Finds objects in an RGB ``uint8`` image (H, W, 3)."""

    @property
    def class_names(self) -> Sequence[str]:
        """The names ``Detections.class_ids`` index."""
        ...

    def detect(self, image: Image) -> Detections:
        """Boxes in the image's pixels, scores, class ids."""
        ...


@dataclass(frozen=True)
class DetectorParams:
    """Post-processing of raw YOLO outputs.

    Parameters
    ----------
    conf_threshold : float in [0, 1], default 0.25
        Keep boxes whose score (objectness × class probability) reaches this.
    iou_threshold : float in [0, 1], default 0.45
        NMS: a box overlapping a higher-scored kept box more than this is dropped.
    class_agnostic : bool, default False
        Suppress across classes (proposals for re-classification) instead of per class.
    max_detections : int ≥ 1, default 100
        Keep at most this many boxes, best first.
    classes : tuple of str, optional
        Keep only these detector classes (names must be in the detector's list).
    letterbox : bool, default True
        Resize preserving aspect ratio and pad with grey (darknet); false: stretch
        to the input size (what ``cv2.dnn.blobFromImage`` does).
    """

    conf_threshold: float = 0.25
    iou_threshold: float = 0.45
    class_agnostic: bool = False
    max_detections: int = 100
    classes: tuple[str, ...] | None = None
    letterbox: bool = True

    def __post_init__(self) -> None:
        owner = "DetectorParams"
        check_number(self.conf_threshold, "conf_threshold", owner, low=0.0, high=1.0)
        check_number(self.iou_threshold, "iou_threshold", owner, low=0.0, high=1.0)
        check_bool(self.class_agnostic, "class_agnostic", owner)
        check_int(self.max_detections, "max_detections", owner, low=1)
        check_bool(self.letterbox, "letterbox", owner)
        if self.classes is not None and (
            isinstance(self.classes, str) or not all(isinstance(c, str) for c in self.classes)
        ):
            raise ValidationError(must("classes", owner, "a tuple of class names", self.classes))


def resolve_classes(classes: Sequence[str] | None, class_names: Sequence[str]) -> IntArray | None:
    """Indices of ``classes`` in ``class_names``.

    Raises
    ------
    UnknownLabelError
        If a name is not one of the detector's classes.
    """
    if classes is None:
        return None
    index = {name: i for i, name in enumerate(class_names)}
    unknown = [c for c in classes if c not in index]
    if unknown:
        shown = ", ".join(repr(c) for c in list(class_names)[:8])
        raise UnknownLabelError(
            must(
                "classes",
                "DetectorParams",
                f"names of the detector's classes ({shown}, ...)",
                unknown[0],
            )
        )
    return np.array([index[c] for c in classes], dtype=np.int64)


def read_class_names(source: str | Path | Sequence[str]) -> tuple[str, ...]:
    """Class names from a ``.names`` file (one per line) or a sequence of names."""
    if isinstance(source, str | Path):
        p = Path(source)
        if not p.is_file():
            raise ValidationError(must("names", "read_class_names", "an existing file", str(p)))
        names = tuple(line.strip() for line in p.read_text().splitlines() if line.strip())
    else:
        names = tuple(str(n) for n in source)
    if not names:
        raise ValidationError(must("names", "read_class_names", "at least one class name", source))
    return names


@dataclass(frozen=True)
class LetterboxGeometry:
    """Where an (h, w) image sits in the network input: ``x_net = x·scale + pad``."""

    scale_x: float
    scale_y: float
    pad_x: float
    pad_y: float
    new_w: int
    new_h: int


def letterbox_geometry(
    h: int, w: int, net_h: int, net_w: int, keep_aspect: bool = True
) -> LetterboxGeometry:
    """Darknet's ``letterbox_image`` geometry (integer sizes, image centred).

    >>> letterbox_geometry(480, 640, 416, 416)
    LetterboxGeometry(scale_x=0.65, scale_y=0.65, pad_x=0.0, pad_y=52.0, new_w=416, new_h=312)
    """
    if not keep_aspect:
        return LetterboxGeometry(net_w / w, net_h / h, 0.0, 0.0, net_w, net_h)
    if net_w / w < net_h / h:
        new_w, new_h = net_w, max(1, (h * net_w) // w)
    else:
        new_w, new_h = max(1, (w * net_h) // h), net_h
    pad_x, pad_y = (net_w - new_w) // 2, (net_h - new_h) // 2
    return LetterboxGeometry(new_w / w, new_h / h, float(pad_x), float(pad_y), new_w, new_h)


def letterbox(
    image: Image,
    net_h: int,
    net_w: int,
    *,
    keep_aspect: bool = True,
    fill: float = 0.5,
    device: torch.device | None = None,
) -> tuple[torch.Tensor, LetterboxGeometry]:
    """An RGB ``uint8`` image → a network input (1, 3, net_h, net_w) in [0, 1] and its geometry.

    Bilinear resize keeping the aspect ratio, centred on a ``fill`` grey canvas
    (darknet uses 0.5); ``keep_aspect=False`` stretches instead.
    """
    check_image(image, "image", "letterbox")
    h, w = image.shape[:2]
    g = letterbox_geometry(h, w, net_h, net_w, keep_aspect)
    x = image_to_tensor(image, device)[None]
    x = F.interpolate(x, size=(g.new_h, g.new_w), mode="bilinear", align_corners=False)
    if (g.new_h, g.new_w) == (net_h, net_w):
        return x.contiguous(), g
    canvas = torch.full((1, 3, net_h, net_w), fill, dtype=x.dtype, device=x.device)
    px, py = int(g.pad_x), int(g.pad_y)
    canvas[:, :, py : py + g.new_h, px : px + g.new_w] = x
    return canvas, g


def unletterbox_boxes(boxes: FloatArray, g: LetterboxGeometry, h: int, w: int) -> FloatArray:
    """Boxes (N, 4) xyxy in network pixels → image pixels, clipped to the (h, w) image."""
    out = np.empty_like(boxes)
    out[:, [0, 2]] = (boxes[:, [0, 2]] - g.pad_x) / g.scale_x
    out[:, [1, 3]] = (boxes[:, [1, 3]] - g.pad_y) / g.scale_y
    out[:, [0, 2]] = out[:, [0, 2]].clip(0, w)
    out[:, [1, 3]] = out[:, [1, 3]].clip(0, h)
    return out


def cxcywh_to_xyxy(b: FloatArray) -> FloatArray:
    """(N, 4) centre/size → corners."""
    half = b[:, 2:4] / 2
    return np.concatenate([b[:, 0:2] - half, b[:, 0:2] + half], axis=1)


def box_iou(a: FloatArray, b: FloatArray) -> FloatArray:
    """Intersection over union of boxes (N, 4) and (M, 4), xyxy → (N, M)."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a = np.prod(np.clip(a[:, 2:] - a[:, :2], 0, None), axis=1)
    area_b = np.prod(np.clip(b[:, 2:] - b[:, :2], 0, None), axis=1)
    union = area_a[:, None] + area_b[None, :] - inter
    out: FloatArray = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return out


def nms(
    boxes: FloatArray,
    scores: FloatArray,
    iou_threshold: float = 0.45,
    class_ids: IntArray | None = None,
    max_detections: int | None = None,
) -> IntArray:
    """Greedy non-maximum suppression; indices of the kept boxes, best first.

    Parameters
    ----------
    boxes : ndarray (N, 4), xyxy
    scores : ndarray (N,)
    iou_threshold : float
        A box whose IoU with a kept, higher-scored box exceeds this is dropped.
    class_ids : ndarray (N,), optional
        Suppress only within a class; ``None``: across all boxes (class-agnostic).
    max_detections : int, optional
        Stop after this many.

    Notes
    -----
    Ties in score keep the lower index first (stable sort), so the result is
    deterministic.
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    scores = np.asarray(scores, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4 or scores.shape != (boxes.shape[0],):
        raise ShapeError(
            must("boxes/scores", "nms", "arrays (N, 4) and (N,)", (boxes.shape, scores.shape))
        )
    order = np.argsort(-scores, kind="stable")
    keep: list[int] = []
    limit = boxes.shape[0] if max_detections is None else max_detections
    suppressed = np.zeros(boxes.shape[0], dtype=bool)
    for pos, i in enumerate(order):
        if suppressed[i]:
            continue
        keep.append(int(i))
        if len(keep) >= limit:
            break
        rest = order[pos + 1 :]
        rest = rest[~suppressed[rest]]
        if class_ids is not None:
            rest = rest[class_ids[rest] == class_ids[i]]
        if rest.size:
            iou = box_iou(boxes[i : i + 1], boxes[rest])[0]
            suppressed[rest[iou > iou_threshold]] = True
    return np.array(keep, dtype=np.int64)


def postprocess(
    pred: FloatArray,
    geometry: LetterboxGeometry,
    image_hw: tuple[int, int],
    params: DetectorParams,
    class_names: Sequence[str],
    keep_classes: IntArray | None = None,
) -> Detections:
    """Raw YOLO rows (M, 5 + C) → :class:`Detections` in image pixels.

    Each row is ``cx, cy, w, h`` in network-input pixels, objectness, then C class
    probabilities. A row's score is ``objectness × max class probability``
    (restricted to ``keep_classes`` if given); rows under ``conf_threshold`` go,
    then NMS per class (or across classes when ``class_agnostic``).
    """
    if pred.ndim != 2 or pred.shape[1] != 5 + len(class_names):
        raise ShapeError(
            must("pred", "postprocess", f"rows of 5 + {len(class_names)} values", pred)
        )
    cls = pred[:, 5:]
    if keep_classes is not None:
        masked = np.zeros_like(cls)
        masked[:, keep_classes] = cls[:, keep_classes]
        cls = masked
    class_ids = cls.argmax(axis=1).astype(np.int64)
    scores = pred[:, 4] * cls[np.arange(cls.shape[0]), class_ids]
    ok = scores >= max(params.conf_threshold, 1e-12)
    if not ok.any():
        return Detections.empty(class_names)
    boxes = cxcywh_to_xyxy(pred[ok, :4])
    scores, class_ids = scores[ok], class_ids[ok]
    keep = nms(
        boxes,
        scores,
        params.iou_threshold,
        None if params.class_agnostic else class_ids,
        params.max_detections,
    )
    h, w = image_hw
    return Detections(
        unletterbox_boxes(boxes[keep], geometry, h, w),
        scores[keep],
        class_ids[keep],
        tuple(class_names),
    )


class _LetterboxYolo:
    """What the YOLO detectors share: :meth:`detect` letterboxes the image into the network's
    input (:meth:`_network_input`) and post-processes the rows the network gives for it
    (:meth:`_rows`), each detector's own."""

    params: DetectorParams
    _class_names: tuple[str, ...]
    _keep: IntArray | None
    _owner: str  # who checks the image: "DarknetDetector.detect", ...

    @property
    def class_names(self) -> tuple[str, ...]:
        """The detector's class names, one for each class of the network."""
        return self._class_names

    def detect(self, image: Image) -> Detections:
        """Objects in an RGB ``uint8`` image (H, W, 3), boxes in its pixels.

        Raises
        ------
        ShapeError, ValidationError
            If ``image`` is not (H, W, 3) ``uint8``, or (ONNX) the output fits no layout.
        """
        check_image(image, "image", self._owner)
        h, w, device = self._network_input()
        x, geometry = letterbox(image, h, w, keep_aspect=self.params.letterbox, device=device)
        return postprocess(
            self._rows(x), geometry, image.shape[:2], self.params, self._class_names, self._keep
        )

    def _network_input(self) -> tuple[int, int, torch.device | None]:
        """The height and width of the network's input, and its device."""
        raise NotImplementedError

    def _rows(self, x: torch.Tensor) -> FloatArray:
        """The network's rows (M, 5 + C) for the letterboxed input ``x``."""
        raise NotImplementedError
