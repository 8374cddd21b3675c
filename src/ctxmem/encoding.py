"""Object vocabulary and the conceptual-space encoding of views (paper §II-C).

(Work in progress: the encoder lands in the next commit.)
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Box", "Detection"]

#: A box in pixels: (x1, y1, x2, y2), top-left and bottom-right corners.
Box = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class Detection:
    """One object found in a view.

    Parameters
    ----------
    label : str
        The object category (a name of the household's vocabulary).
    confidence : float, default 1.0
        The detector's or classifier's confidence in [0, 1].
    box : tuple of 4 floats or None
        ``(x1, y1, x2, y2)`` in pixels, when the detection came from an image.
    """

    label: str
    confidence: float = 1.0
    box: Box | None = None
