"""YOLO detectors exported to ONNX, run by onnxruntime.

Most YOLO exporters (ultralytics YOLOv5/v8/v11, YOLOX-style heads, darknet
conversions) end the graph with the boxes already decoded. Two layouts are read:

``"yolov5"``
    one output (1, M, 5 + C): ``cx, cy, w, h`` in input pixels, objectness,
    C class probabilities;
``"yolov8"``
    one output (1, 4 + C, M): ``cx, cy, w, h``, C class scores, no objectness.

``layout="auto"`` picks the one that fits the class count. The input is RGB in
[0, 1], NCHW float32, letterboxed like darknet (``DetectorParams.letterbox``).
onnxruntime is optional: ``pip install onnxruntime``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ctxmem._optional import require
from ctxmem._typing import FloatArray
from ctxmem._validation import check_in, check_int, must
from ctxmem.exceptions import ShapeError, ValidationError, WeightsError
from ctxmem.perception.detector import (
    DetectorParams,
    _LetterboxYolo,
    read_class_names,
    resolve_classes,
)

if TYPE_CHECKING:
    import torch

__all__ = ["OnnxYoloDetector", "rows_from_output"]


def rows_from_output(out: Any, num_classes: int, layout: str = "auto") -> np.ndarray:
    """An exporter's output → rows (M, 5 + C) as :func:`~.detector.postprocess` reads them.

    Raises
    ------
    ShapeError
        If the output fits neither layout for ``num_classes``.
    """
    arr = np.asarray(out, dtype=np.float64)
    if arr.ndim == 3 and arr.shape[0] == 1:
        arr = arr[0]
    if arr.ndim != 2:
        raise ShapeError(must("output", "OnnxYoloDetector", "a (1, M, K) or (1, K, M) array", arr))
    c = num_classes
    if layout == "auto":
        if arr.shape[1] == 5 + c:
            layout = "yolov5"
        elif arr.shape[0] == 4 + c:
            layout = "yolov8"
        else:
            raise ShapeError(
                must(
                    "output",
                    "OnnxYoloDetector",
                    f"(1, M, 5+{c}) (yolov5) or (1, 4+{c}, M) (yolov8) for {c} classes",
                    arr,
                )
            )
    if layout == "yolov5":
        if arr.shape[1] != 5 + c:
            raise ShapeError(must("output", "OnnxYoloDetector", f"(1, M, {5 + c})", arr))
        return arr
    if arr.shape[0] != 4 + c:
        raise ShapeError(must("output", "OnnxYoloDetector", f"(1, {4 + c}, M)", arr))
    t = arr.T
    return np.concatenate([t[:, :4], np.ones((t.shape[0], 1)), t[:, 4:]], axis=1)


class OnnxYoloDetector(_LetterboxYolo):
    """A :class:`~ctxmem.perception.detector.Detector` for a YOLO ``.onnx`` file.

    Parameters
    ----------
    model : str or Path
        The ``.onnx`` file.
    names : str, Path or sequence of str
        A ``.names`` file (one per line) or the class names.
    params : DetectorParams, optional
    layout : {"auto", "yolov5", "yolov8"}, default "auto"
    input_size : (int, int), optional
        (height, width) when the graph's input has dynamic sides; default 640 × 640.
    providers : sequence of str, optional
        onnxruntime execution providers; default: CUDA when available, then CPU.

    Raises
    ------
    WeightsError
        If the file is missing or onnxruntime cannot load it.
    MissingDependencyError
        If onnxruntime is not installed.
    """

    _owner = "OnnxYoloDetector.detect"

    def __init__(
        self,
        model: str | Path,
        names: str | Path | Sequence[str],
        params: DetectorParams | None = None,
        *,
        layout: str = "auto",
        input_size: tuple[int, int] | None = None,
        providers: Sequence[str] | None = None,
    ) -> None:
        ort = require("onnxruntime", "perception")
        self.params = params if params is not None else DetectorParams()
        self.layout = check_in(layout, "layout", "OnnxYoloDetector", ("auto", "yolov5", "yolov8"))
        self._class_names = read_class_names(names)
        self._keep = resolve_classes(self.params.classes, self._class_names)
        path = Path(model)
        if not path.is_file():
            raise WeightsError(f"ONNX model {str(path)!r} does not exist")
        available = ort.get_available_providers()
        chosen = (
            list(providers)
            if providers is not None
            else [p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in available]
        )
        try:
            self.session = ort.InferenceSession(str(path), providers=chosen)
        except Exception as e:  # onnxruntime raises its own exception types
            raise WeightsError(f"onnxruntime cannot load {str(path)!r}: {e}") from e
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or len(inputs[0].shape) != 4:
            raise WeightsError(f"{str(path)!r}: expected one NCHW image input")
        self.input_name: str = inputs[0].name
        _, _, h, w = inputs[0].shape
        if isinstance(h, int) and isinstance(w, int):
            self.input_size = (h, w)
        else:
            size = input_size if input_size is not None else (640, 640)
            if len(size) != 2:
                raise ValidationError(
                    must("input_size", "OnnxYoloDetector", "(height, width)", size)
                )
            self.input_size = (
                check_int(size[0], "input_size", "OnnxYoloDetector", low=1),
                check_int(size[1], "input_size", "OnnxYoloDetector", low=1),
            )

    def _network_input(self) -> tuple[int, int, None]:
        h, w = self.input_size
        return h, w, None

    def _rows(self, x: torch.Tensor) -> FloatArray:
        out = self.session.run(None, {self.input_name: x.numpy().astype(np.float32)})[0]
        return rows_from_output(out, len(self._class_names), self.layout)
