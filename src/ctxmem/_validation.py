"""Validation at the public boundary.

Every public entry point checks its arguments here, so that messages read the
same everywhere: "The 'x' parameter of Y must be …. Got … instead."
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem.exceptions import ShapeError, ValidationError

__all__ = [
    "as_float_array",
    "check_bool",
    "check_in",
    "check_int",
    "check_number",
    "check_probability",
    "check_rgb_array",
    "describe",
    "did_you_mean",
    "must",
]


def describe(value: Any) -> str:
    """A short printable description of ``value`` for error messages."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        # repr() of an int past Python's 4300-digit limit raises ValueError.
        digits = math.floor(value.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits:,} digits"
    try:
        text = repr(value)
    except Exception:  # a user object whose __repr__ fails must not hide the real error
        return f"an object of type {type(value).__name__}"
    return text if len(text) <= 80 else text[:77] + "..."


def did_you_mean(word: Any, options: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``options`` to ``word``, or ``""``.

    A slip of case alone ("Milk" for "milk") counts, though difflib's ratio is below its
    cutoff there.

    >>> did_you_mean("kitchn", ["kitchen", "office"])
    "; did you mean 'kitchen'?"
    >>> did_you_mean("garage", ["kitchen"])
    ''
    """
    if not isinstance(word, str):
        return ""
    options = list(options)
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    if not close:
        folded = {o.casefold(): o for o in options}
        close = [folded[word.casefold()]] if word.casefold() in folded else []
    return f"; did you mean {close[0]!r}?" if close else ""


def must(name: str, owner: str, constraint: str, value: Any) -> str:
    """The standard message: "The 'name' parameter of owner must be constraint. Got value."""
    return f"The {name!r} parameter of {owner} must be {constraint}. Got {describe(value)} instead."


def check_rgb_array(image: Any, owner: str) -> np.ndarray[Any, np.dtype[np.uint8]]:
    """Return the parameter ``image`` of ``owner`` if it is an RGB ``uint8`` array (H, W, 3)
    with H, W ≥ 1, else raise :class:`ShapeError`."""
    if (
        not isinstance(image, np.ndarray)
        or image.dtype != np.uint8
        or image.ndim != 3
        or image.shape[2] != 3
        or image.shape[0] < 1
        or image.shape[1] < 1
    ):
        raise ShapeError(must("image", owner, "an RGB array of shape (H, W, 3), uint8", image))
    return image


def check_number(
    value: Any,
    name: str,
    owner: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a finite float inside the given bounds, or raise."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValidationError(must(name, owner, "a real number", value))
    f = float(value)
    if not math.isfinite(f):
        raise ValidationError(must(name, owner, "a finite number", value))
    lo_ok = low is None or (f >= low if low_inclusive else f > low)
    hi_ok = high is None or (f <= high if high_inclusive else f < high)
    if not (lo_ok and hi_ok):
        lb = "(-inf" if low is None else f"{'[' if low_inclusive else '('}{low:g}"
        hb = "inf)" if high is None else f"{high:g}{']' if high_inclusive else ')'}"
        raise ValidationError(must(name, owner, f"a number in {lb}, {hb}", value))
    return f


def check_probability(value: Any, name: str, owner: str) -> float:
    """Return ``value`` as a float in [0, 1], or raise."""
    return check_number(value, name, owner, low=0.0, high=1.0)


def check_int(
    value: Any, name: str, owner: str, *, low: int | None = None, high: int | None = None
) -> int:
    """Return ``value`` as an int inside [low, high], or raise (bools are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValidationError(must(name, owner, "an integer", value))
    i = int(value)
    if (low is not None and i < low) or (high is not None and i > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise ValidationError(must(name, owner, f"an integer in [{lo}, {hi}]", value))
    return i


def check_bool(value: Any, name: str, owner: str) -> bool:
    """Return ``value`` if it is a bool, or raise."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValidationError(must(name, owner, "a bool", value))
    return bool(value)


def check_in(value: Any, name: str, owner: str, options: Sequence[Any]) -> Any:
    """Return ``value`` if it is one of ``options``, or raise."""
    try:
        ok = value in options
    except TypeError:
        ok = False
    if not ok:
        shown = ", ".join(repr(o) for o in options)
        raise ValidationError(must(name, owner, f"one of {{{shown}}}", value))
    return value


def _shape_matches(actual: tuple[int, ...], wanted: tuple[int | None, ...]) -> bool:
    return len(actual) == len(wanted) and all(
        w is None or w == a for a, w in zip(actual, wanted, strict=True)
    )


def as_float_array(
    value: Any,
    name: str,
    owner: str,
    *,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    allow_nan: bool = False,
    nonnegative: bool = False,
) -> FloatArray:
    """Convert ``value`` to a float64 array and check rank, shape and values.

    ``shape`` may hold ``None`` for a free axis. NaN is refused unless ``allow_nan``;
    infinities are always refused. The returned array is a fresh copy when the
    input was not already float64, so callers may keep it.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValidationError(must(name, owner, "an array of real numbers", value)) from e
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(must(name, owner, f"a {ndim}-D array", arr))
    if shape is not None and not _shape_matches(arr.shape, shape):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(must(name, owner, f"an array of shape {want}", arr))
    if np.isinf(arr).any():
        raise ValidationError(must(name, owner, "free of infinities", arr))
    if not allow_nan and np.isnan(arr).any():
        raise ValidationError(must(name, owner, "free of NaN", arr))
    if nonnegative and (np.nan_to_num(arr, nan=0.0) < 0).any():
        raise ValidationError(
            must(name, owner, "non-negative", arr) + f" (minimum {np.nanmin(arr):g})"
        )
    return arr
