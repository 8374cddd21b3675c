"""Pictures for the GUI's camera view: a simulated room, boxes on real frames, JPEG.

:func:`render_view` draws what the simulated robot sees in a context: a plain room
with each object on a shelf, drawn as a labelled shape, and a detector-like box
(label and confidence) around each detection of the view. An object the noisy
camera missed is drawn without a box; a detection under another label boxes an
object with the wrong name, and clutter boxes an empty spot, so the picture shows
the perception noise the simulator models. :func:`draw_detections` draws boxes on
a real camera frame; :func:`encode_jpeg` makes the bytes ``GET /api/camera.jpg``
sends. Needs numpy and Pillow only (the ``gui`` extra).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from io import BytesIO
from typing import TYPE_CHECKING, Any

import numpy as np

from ctxmem._optional import require
from ctxmem._validation import check_rgb_array, must
from ctxmem.encoding import Detection
from ctxmem.exceptions import ValidationError

if TYPE_CHECKING:
    from PIL import ImageDraw, ImageFont

__all__ = ["VIEW_SIZE", "draw_detections", "encode_jpeg", "render_view"]

#: Width and height of a rendered view, in pixels.
VIEW_SIZE: tuple[int, int] = (800, 500)

_BOX = (255, 214, 0)  # detector boxes: a yellow that reads on every colour below
_INK = (20, 20, 20)
_PAPER = (250, 250, 245)
_SLOTS_PER_ROW = 4
_SHAPES = ("jar", "box", "ball", "bottle")


def _pil() -> Any:
    return require("PIL.Image", "gui")


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has one bitmap size
        return ImageFont.load_default()


def _colour(name: str) -> tuple[int, int, int]:
    """A stable, mid-bright colour for ``name`` (the same object, the same colour)."""
    h = hashlib.sha256(name.encode("utf-8")).digest()
    return (60 + h[0] % 150, 60 + h[1] % 150, 60 + h[2] % 150)


def _wall(context: str) -> tuple[int, int, int]:
    h = hashlib.sha256(("wall:" + context).encode("utf-8")).digest()
    return (200 + h[0] % 40, 195 + h[1] % 40, 185 + h[2] % 40)


def _checked_detections(detections: Any, owner: str) -> list[Detection]:
    if isinstance(detections, (str, bytes)) or not isinstance(detections, Sequence):
        raise ValidationError(must("detections", owner, "a sequence of Detection", detections))
    out = list(detections)
    for d in out:
        if not isinstance(d, Detection):
            raise ValidationError(must("detections", owner, "made of Detection objects", d))
    return out


def _label(
    draw: ImageDraw.ImageDraw,
    xy: tuple[float, float],
    text: str,
    font: Any,
    fill: tuple[int, int, int],
    ink: tuple[int, int, int],
) -> None:
    """``text`` on a filled tag whose top-left corner is ``xy``."""
    x, y = xy
    _, _, right, bottom = draw.textbbox((x + 4, y + 2), text, font=font)
    draw.rectangle((x, y, right + 4, bottom + 3), fill=fill)
    draw.text((x + 4, y + 2), text, font=font, fill=ink)


def _caption(detection: Detection) -> str:
    if detection.confidence >= 1.0:
        return detection.label
    return f"{detection.label} {detection.confidence:.0%}"


def _box(
    draw: ImageDraw.ImageDraw, box: tuple[float, float, float, float], text: str, font: Any
) -> None:
    x1, y1, x2, y2 = box
    draw.rectangle((x1, y1, x2, y2), outline=_BOX, width=4)
    tag_y = y1 - 26 if y1 >= 26 else y1 + 2
    _label(draw, (x1, tag_y), text, font, _BOX, _INK)


def _shape(draw: ImageDraw.ImageDraw, name: str, cx: float, base: float, font: Any) -> None:
    """One object standing on a shelf at ``base``: a shape in its colour, its name below."""
    colour = _colour(name)
    kind = _SHAPES[hashlib.sha256(name.encode("utf-8")).digest()[3] % len(_SHAPES)]
    if kind == "jar":
        draw.rounded_rectangle((cx - 32, base - 80, cx + 32, base), radius=12, fill=colour)
        draw.rectangle((cx - 24, base - 92, cx + 24, base - 80), fill=_INK)
    elif kind == "box":
        draw.rectangle((cx - 38, base - 100, cx + 38, base), fill=colour, outline=_INK, width=2)
    elif kind == "ball":
        draw.ellipse((cx - 40, base - 80, cx + 40, base), fill=colour, outline=_INK, width=2)
    else:
        draw.rounded_rectangle((cx - 20, base - 90, cx + 20, base), radius=8, fill=colour)
        draw.rectangle((cx - 8, base - 112, cx + 8, base - 90), fill=colour)
    text_box = draw.textbbox((0, 0), name, font=font)
    width = text_box[2] - text_box[0]
    _label(draw, (cx - width / 2 - 4, base + 6), name, font, _PAPER, _INK)


def render_view(
    context: str,
    objects: Sequence[str],
    detections: Sequence[Detection],
    *,
    caption: str = "",
) -> np.ndarray[Any, np.dtype[np.uint8]]:
    """A picture of one simulated view of ``context``.

    Parameters
    ----------
    context : str
        The place, written at the top left.
    objects : sequence of str
        What is really there (one entry per copy), each drawn on a shelf.
    detections : sequence of Detection
        What the simulated detector reported for the view. Each is drawn as a
        box: around an object of its label when one is there, else around an
        object nothing else boxed (a confusion), else around an empty spot
        (clutter).
    caption : str, optional
        A line written at the top right ("day 3 · visit 2").

    Returns
    -------
    numpy.ndarray
        RGB ``uint8`` of shape ``(500, 800, 3)`` (:data:`VIEW_SIZE`).

    Raises
    ------
    ValidationError
        ``context`` or an object is not a string, or a detection is not a Detection.

    Examples
    --------
    >>> from ctxmem.encoding import Detection
    >>> img = render_view("kitchen", ["milk", "apple"], [Detection("milk")])
    >>> img.shape, img.dtype.name
    ((500, 800, 3), 'uint8')
    """
    owner = "render_view"
    if not isinstance(context, str):
        raise ValidationError(must("context", owner, "a string", context))
    if isinstance(objects, (str, bytes)) or not all(isinstance(o, str) for o in objects):
        raise ValidationError(must("objects", owner, "a sequence of object names", objects))
    dets = _checked_detections(detections, owner)
    image_mod = _pil()
    from PIL import ImageDraw

    width, height = VIEW_SIZE
    img = image_mod.new("RGB", VIEW_SIZE, _wall(context))
    draw = ImageDraw.Draw(img)
    big, small = _font(30), _font(20)
    draw.rectangle((0, height - 70, width, height), fill=(150, 120, 90))  # the floor
    _label(draw, (12, 10), context.replace("_", " "), big, _INK, _PAPER)
    if caption:
        box = draw.textbbox((0, 0), caption, font=small)
        _label(draw, (width - (box[2] - box[0]) - 24, 14), caption, small, _PAPER, _INK)
    # Slots on two shelves: each object gets one, then clutter boxes take the empty ones.
    n_slots = max(2 * _SLOTS_PER_ROW, len(objects) + len(dets))
    per_row = max(_SLOTS_PER_ROW, min(len(objects), 6), -(-n_slots // 2))
    shelves = (200.0, 400.0)  # far enough apart that a box's tag never covers a name above
    slots = [
        (width * (i + 0.5) / per_row, shelves[row]) for row in range(2) for i in range(per_row)
    ]
    for base in shelves:
        draw.rectangle((0, base, width, base + 8), fill=(110, 80, 50))
    for (cx, base), name in zip(slots, objects, strict=False):
        _shape(draw, name, cx, base, small)
    boxed: set[int] = set()
    pending: list[Detection] = []
    for d in dets:  # a detection of an object's own label boxes that object
        i = next(
            (
                k
                for k, o in enumerate(objects)
                if k not in boxed and o == d.label and k < len(slots)
            ),
            None,
        )
        if i is None:
            pending.append(d)
            continue
        boxed.add(i)
        cx, base = slots[i]
        _box(draw, (cx - 48, base - 122, cx + 48, base + 4), _caption(d), small)
    legend = "white: what is there    yellow box: what the robot detected"
    _label(draw, (12, height - 50), legend, small, _PAPER, _INK)
    free = list(range(len(objects), len(slots)))
    for d in pending:
        i = next((k for k in range(len(objects)) if k not in boxed), None)
        if i is None:
            if not free:
                continue
            i = free.pop(0)
        boxed.add(i)
        cx, base = slots[i]
        _box(draw, (cx - 48, base - 122, cx + 48, base + 4), _caption(d), small)
    return np.asarray(img, dtype=np.uint8)


def draw_detections(
    image: np.ndarray[Any, Any], detections: Sequence[Detection]
) -> np.ndarray[Any, np.dtype[np.uint8]]:
    """A copy of ``image`` with a box and a label for each detection that has a box.

    Parameters
    ----------
    image : numpy.ndarray
        RGB ``uint8``, shape ``(H, W, 3)``.
    detections : sequence of Detection
        Boxes are ``(x1, y1, x2, y2)`` in pixels; detections without one are
        listed along the bottom edge instead.

    Returns
    -------
    numpy.ndarray
        A new array of the same shape.

    Raises
    ------
    ShapeError
        ``image`` is not an RGB ``uint8`` array.
    ValidationError
        A detection is not a Detection.

    Examples
    --------
    >>> import numpy as np
    >>> from ctxmem.encoding import Detection
    >>> cup = Detection("cup", 0.8, (5, 5, 40, 50))
    >>> out = draw_detections(np.zeros((60, 80, 3), np.uint8), [cup])
    >>> out.shape, bool(out.any())
    ((60, 80, 3), True)
    """
    owner = "draw_detections"
    img_array = check_rgb_array(image, owner)
    dets = _checked_detections(detections, owner)
    image_mod = _pil()
    from PIL import ImageDraw

    img = image_mod.fromarray(np.ascontiguousarray(img_array), "RGB")
    draw = ImageDraw.Draw(img)
    font = _font(max(12, min(28, img.height // 24)))
    unplaced = []
    for d in dets:
        if d.box is None:
            unplaced.append(_caption(d))
            continue
        x1, y1, x2, y2 = (float(v) for v in d.box)
        _box(draw, (min(x1, x2), min(y1, y2), max(x1, x2), max(y1, y2)), _caption(d), font)
    if unplaced:
        text = ", ".join(unplaced)
        _label(draw, (4, max(0, img.height - 40)), text, font, _BOX, _INK)
    return np.asarray(img, dtype=np.uint8)


def encode_jpeg(image: np.ndarray[Any, Any], quality: int = 85) -> bytes:
    """``image`` (RGB ``uint8``) as JPEG bytes.

    Raises
    ------
    ShapeError
        ``image`` is not an RGB ``uint8`` array.

    Examples
    --------
    >>> import numpy as np
    >>> encode_jpeg(np.zeros((8, 8, 3), np.uint8))[:2]
    b'\\xff\\xd8'
    """
    img_array = check_rgb_array(image, "encode_jpeg")
    image_mod = _pil()
    out = BytesIO()
    image_mod.fromarray(np.ascontiguousarray(img_array), "RGB").save(
        out, format="JPEG", quality=quality
    )
    return out.getvalue()
