"""Perception: detector → crops → backbone features → nearest-class-mean (paper §II-B, §IV-A).

Install with ``pip install 'ctxmem[perception]'`` (torch, OpenCV). Importing
this package loads neither: each name below is imported on first use, so
``ctxmem --help`` and the numpy-only core stay light. The parts:

- backbones (:mod:`~ctxmem.perception.backbone`): :class:`ResNet18` (torchvision
  layout, your weights) and :class:`EfficientNetLite0` (ImageNet weights shipped
  on PyPI; the default), behind the :class:`Backbone` protocol;
- detectors (:mod:`~ctxmem.perception.detector`): the :class:`Detector` protocol,
  NMS, letterboxing; :class:`DarknetDetector` (YOLOv2/v3/v3-tiny cfg + weights,
  run by torch) and :class:`OnnxYoloDetector` (onnxruntime);
- :class:`NearestClassMean`, the open-set NCM classifier (numpy only);
- :class:`PerceptionPipeline`: RGB frame → ``list[Detection]`` for the encoder;
  :func:`load_pipeline` (a ready pipeline from a file of taught objects),
  :func:`crop_boxes`, :func:`read_image`, :func:`teach_from_folder` and
  :func:`find_category_images` (the teaching folder's layout, without torch).

Without torch, every name except :class:`NearestClassMean`, its save/load
functions, :func:`find_category_images` and :func:`recommended_threads` raises
:class:`~ctxmem.exceptions.MissingDependencyError` naming the extra to install
(:func:`set_threads` when it is called). :func:`set_threads` and
:func:`recommended_threads` are the thread policy of
:mod:`~ctxmem.perception.threads`.

See ``docs/perception.md`` for the guide.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctxmem.perception.backbone import (
        Backbone,
        TorchBackbone,
        available_backbones,
        load_backbone,
        register_backbone,
    )
    from ctxmem.perception.darknet import DarknetDetector, DarknetModel, parse_cfg
    from ctxmem.perception.detector import (
        Detections,
        Detector,
        DetectorParams,
        letterbox,
        nms,
    )
    from ctxmem.perception.efficientnet import EfficientNetLite0
    from ctxmem.perception.folders import find_category_images
    from ctxmem.perception.ncm import NearestClassMean, load_classifier, save_classifier
    from ctxmem.perception.onnx_yolo import OnnxYoloDetector
    from ctxmem.perception.pipeline import (
        PerceptionPipeline,
        PipelineParams,
        crop_boxes,
        load_pipeline,
        read_image,
        teach_from_folder,
    )
    from ctxmem.perception.preprocess import imagenet_preprocess
    from ctxmem.perception.resnet import ResNet18
    from ctxmem.perception.threads import recommended_threads, set_threads

_EXPORTS: dict[str, str] = {
    "Backbone": "backbone",
    "TorchBackbone": "backbone",
    "available_backbones": "backbone",
    "load_backbone": "backbone",
    "register_backbone": "backbone",
    "DarknetDetector": "darknet",
    "DarknetModel": "darknet",
    "parse_cfg": "darknet",
    "Detections": "detector",
    "Detector": "detector",
    "DetectorParams": "detector",
    "letterbox": "detector",
    "nms": "detector",
    "EfficientNetLite0": "efficientnet",
    "find_category_images": "folders",
    "NearestClassMean": "ncm",
    "load_classifier": "ncm",
    "save_classifier": "ncm",
    "OnnxYoloDetector": "onnx_yolo",
    "PerceptionPipeline": "pipeline",
    "PipelineParams": "pipeline",
    "crop_boxes": "pipeline",
    "load_pipeline": "pipeline",
    "read_image": "pipeline",
    "teach_from_folder": "pipeline",
    "imagenet_preprocess": "preprocess",
    "ResNet18": "resnet",
    "recommended_threads": "threads",
    "set_threads": "threads",
}

__all__ = [
    "Backbone",
    "DarknetDetector",
    "DarknetModel",
    "Detections",
    "Detector",
    "DetectorParams",
    "EfficientNetLite0",
    "NearestClassMean",
    "OnnxYoloDetector",
    "PerceptionPipeline",
    "PipelineParams",
    "ResNet18",
    "TorchBackbone",
    "available_backbones",
    "crop_boxes",
    "find_category_images",
    "imagenet_preprocess",
    "letterbox",
    "load_backbone",
    "load_classifier",
    "load_pipeline",
    "nms",
    "parse_cfg",
    "read_image",
    "recommended_threads",
    "register_backbone",
    "save_classifier",
    "set_threads",
    "teach_from_folder",
]


#: Modules that work without torch (numpy only; OpenCV only when an image is sniffed).
_TORCH_FREE = frozenset({"ncm", "folders", "threads"})


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ctxmem.perception' has no attribute {name!r}")
    if module not in _TORCH_FREE:
        from ctxmem._optional import require

        require("torch", "perception")
    return getattr(importlib.import_module(f"ctxmem.perception.{module}"), name)


def __dir__() -> list[str]:
    return list(__all__)
