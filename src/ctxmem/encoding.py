"""Object vocabulary and the conceptual-space encoding of views (paper §II-C).

A view of a context becomes a *latent variable* (LV): a point of a conceptual
space with one non-negative quality dimension per object category. By default
a dimension holds 1 when the category was detected in the view and 0 otherwise
(presence); counts and the highest confidence are options.

The :class:`Vocabulary` fixes the order of the dimensions. It only grows, so an
LV encoded against an older, shorter vocabulary is the prefix of one encoded
now; :meth:`Encoder.pad` and :func:`pad_lv` extend it with zeros for comparison.

Item names are compared through one normalisation, :func:`normalize_name`
(Unicode NFC, case-folded, surrounding whitespace stripped and inner runs of
whitespace made one space): " Milk", "milk" and "MILK" are one category,
displayed with the spelling it was first taught with.

Examples
--------
>>> vocab = Vocabulary(["milk", "apple"])
>>> enc = Encoder(vocab)
>>> enc.encode([Detection("apple"), Detection("apple", 0.6)])
array([0., 1.])
>>> enc.decode([0.0, 1.0])
['apple']
"""

from __future__ import annotations

import unicodedata
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_in, check_number, must
from ctxmem.exceptions import ShapeError, UnknownLabelError, ValidationError

__all__ = [
    "Box",
    "Detection",
    "Encoder",
    "EncodingMode",
    "Vocabulary",
    "display_name",
    "near_duplicates",
    "normalize_name",
    "pad_lv",
]

#: A box in pixels: (x1, y1, x2, y2), top-left and bottom-right corners.
Box = tuple[float, float, float, float]

#: How an :class:`Encoder` fills a dimension from the detections of its category.
EncodingMode = Literal["presence", "count", "confidence"]
ENCODING_MODES: tuple[str, ...] = ("presence", "count", "confidence")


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


def display_name(name: str) -> str:
    """``name`` as shown to a user: Unicode NFC, surrounding whitespace stripped.

    >>> display_name("  Milk ")
    'Milk'
    """
    return unicodedata.normalize("NFC", name).strip()


def normalize_name(name: str) -> str:
    """The key under which an item name is compared everywhere in ctxmem.

    Unicode NFC, case-folded, surrounding whitespace stripped and every inner
    run of whitespace made one space. Names that differ only there are one
    object category: a detection " Milk" is crossed off by a user's "milk".

    >>> normalize_name("  Orange\tJUICE ")
    'orange juice'
    >>> normalize_name("Cafe\u0301") == normalize_name("caf\u00e9")
    True
    """
    key = _NORMALIZED.get(name)
    if key is None:
        folded = unicodedata.normalize("NFC", unicodedata.normalize("NFC", name).casefold())
        key = " ".join(folded.split())
        if len(_NORMALIZED) < _NORMALIZED_MAX:
            _NORMALIZED[name] = key
    return key


def near_duplicates(name: str, known: Iterable[str]) -> tuple[str, ...]:
    """The names of ``known`` that ``name`` is probably a slip for, closest first.

    Names that :func:`normalize_name` makes equal are the same name, not near
    duplicates. Beyond that, two names are near duplicates when they differ only
    in their separators (``"home office"``, ``"home_office"``, ``"Home-Office"``)
    or, for names of five letters or more, by one letter added, dropped, changed
    or two swapped (``"kitchn"``, ``"kicthen"``). Names whose digits differ
    (``"bedroom 1"``, ``"bedroom 2"``) are never near duplicates.

    >>> near_duplicates("kitchn", ["kitchen", "office"])
    ('kitchen',)
    >>> near_duplicates("home-office", ["home office"])
    ('home office',)
    >>> near_duplicates("bedroom 2", ["bedroom 1"])
    ()
    """
    key = normalize_name(name)
    bare = _bare(key)
    digits = [c for c in key if c.isdigit()]
    found = []
    for other in known:
        other_key = normalize_name(other)
        if other_key == key or [c for c in other_key if c.isdigit()] != digits:
            continue
        other_bare = _bare(other_key)
        if other_bare == bare:
            found.append((0, other))
        elif min(len(bare), len(other_bare)) >= 5 and _one_edit(bare, other_bare):
            found.append((1, other))
    return tuple(other for _, other in sorted(found, key=lambda f: f[0]))


def _bare(key: str) -> str:
    """A normalised name without its separators (spaces, ``_``, ``-``, ``.``, ``/``)."""
    return "".join(c for c in key if c.isalnum())


def _one_edit(a: str, b: str) -> bool:
    """Whether ``a`` and ``b`` differ by one insertion, deletion, substitution or swap."""
    if abs(len(a) - len(b)) > 1 or a == b:
        return False
    if len(a) > len(b):
        a, b = b, a
    i = 0
    while i < len(a) and a[i] == b[i]:
        i += 1
    if len(a) < len(b):
        return a[i:] == b[i + 1 :]
    if a[i + 1 :] == b[i + 1 :]:
        return True
    return i + 1 < len(a) and a[i] == b[i + 1] and a[i + 1] == b[i] and a[i + 2 :] == b[i + 2 :]


#: Names already normalised (a view's detections name the same few hundred labels again
#: and again); capped so that a stream of distinct names cannot grow it without bound.
_NORMALIZED: dict[str, str] = {}
_NORMALIZED_MAX = 100_000


def _check_label(label: Any, name: str, owner: str) -> str:
    """``label`` if it is a string with some non-whitespace character, else raise."""
    if not isinstance(label, str) or not normalize_name(label):
        raise ValidationError(must(name, owner, "a non-empty, non-blank string", label))
    return label


class Vocabulary:
    """The ordered, growing set of object categories: one LV dimension each.

    Parameters
    ----------
    labels : iterable of str, optional
        Initial categories, in order. Repeats are kept once.

    Notes
    -----
    Labels are looked up by :func:`normalize_name`, so "Milk", " milk" and
    "MILK" are one category; :attr:`labels` shows each with the spelling it
    was first added with (by :func:`display_name`).

    Examples
    --------
    >>> v = Vocabulary(["milk"])
    >>> v.add("honey"), v.add("milk"), v.add(" Milk")
    (1, 0, 0)
    >>> v.labels, len(v), "HONEY" in v
    (('milk', 'honey'), 2, True)
    """

    def __init__(self, labels: Iterable[str] = ()) -> None:
        self._labels: list[str] = []
        self._index: dict[str, int] = {}
        self.extend(labels)

    def add(self, label: str) -> int:
        """Add ``label`` if new; return its dimension index."""
        _check_label(label, "label", "Vocabulary.add")
        key = normalize_name(label)
        if key not in self._index:
            self._index[key] = len(self._labels)
            self._labels.append(display_name(label))
        return self._index[key]

    def extend(self, labels: Iterable[str]) -> None:
        """Add every label of ``labels`` (all are checked before any is added)."""
        new = list(labels)
        for label in new:
            _check_label(label, "labels", "Vocabulary.extend")
        for label in new:
            self.add(label)

    def index(self, label: str) -> int:
        """The dimension of ``label``; :class:`UnknownLabelError` if it is not known."""
        try:
            return self._index[normalize_name(label)]
        except (KeyError, TypeError, AttributeError):
            raise UnknownLabelError(
                must("label", "Vocabulary.index", f"one of the {len(self)} known categories", label)
            ) from None

    def indices(self, labels: Iterable[str]) -> list[int]:
        """The dimensions of several labels (unknown ones raise)."""
        return [self.index(label) for label in labels]

    @property
    def labels(self) -> tuple[str, ...]:
        """The categories in dimension order."""
        return tuple(self._labels)

    def copy(self) -> Vocabulary:
        """An independent copy."""
        return Vocabulary(self._labels)

    def __len__(self) -> int:
        return len(self._labels)

    def __contains__(self, label: object) -> bool:
        return isinstance(label, str) and normalize_name(label) in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(self._labels))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Vocabulary) and self._labels == other._labels

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        return f"Vocabulary({self._labels!r})"


def pad_lv(lv: Any, size: int) -> FloatArray:
    """Extend an LV (or a stack of LVs, last axis) with zeros up to ``size`` dimensions.

    LVs only ever lack the dimensions of categories taught after they were
    encoded, and such a category was, by construction, not seen in them.

    >>> pad_lv([1.0, 0.0], 4)
    array([1., 0., 0., 0.])
    """
    arr = as_float_array(lv, "lv", "pad_lv", nonnegative=True)
    if arr.ndim not in (1, 2):
        raise ShapeError(must("lv", "pad_lv", "a 1-D or 2-D array", arr))
    have = arr.shape[-1]
    if have > size:
        raise ShapeError(must("lv", "pad_lv", f"at most {size} dimensions wide", arr))
    if have == size:
        return arr
    width = [(0, 0)] * (arr.ndim - 1) + [(0, size - have)]
    return np.pad(arr, width)


class Encoder:
    """Encode detections as conceptual-space LVs, and decode LVs to labels.

    Parameters
    ----------
    vocabulary : Vocabulary
        Fixes the dimensions. The encoder reads it live, so categories added
        later widen the LVs encoded after that.
    mode : {"presence", "count", "confidence"}, default "presence"
        ``presence``: 1 if the category was detected; ``count``: how many
        times; ``confidence``: the highest confidence among its detections.
    min_confidence : float, default 0.0
        Detections below this confidence are ignored.
    """

    def __init__(
        self,
        vocabulary: Vocabulary,
        mode: EncodingMode = "presence",
        min_confidence: float = 0.0,
    ) -> None:
        if not isinstance(vocabulary, Vocabulary):
            raise ValidationError(must("vocabulary", "Encoder", "a Vocabulary", vocabulary))
        check_in(mode, "mode", "Encoder", ENCODING_MODES)
        check_number(min_confidence, "min_confidence", "Encoder", low=0.0, high=1.0)
        self.vocabulary = vocabulary
        self.mode = mode
        self.min_confidence = min_confidence

    def _checked(
        self, detections: Sequence[Detection], grow: bool, name: str, owner: str
    ) -> list[Detection]:
        if isinstance(detections, (str, bytes)) or not isinstance(detections, Iterable):
            raise ValidationError(must(name, owner, "a sequence of Detection objects", detections))
        kept: list[Detection] = []
        unknown: list[str] = []
        for det in detections:
            if not isinstance(det, Detection):
                raise ValidationError(must(name, owner, "a sequence of Detection objects", det))
            _check_label(det.label, name, owner)
            check_number(det.confidence, name, owner, low=0.0, high=1.0)
            if det.confidence < self.min_confidence:
                continue
            if det.label not in self.vocabulary and not grow:
                unknown.append(det.label)
            kept.append(det)
        if unknown:
            raise UnknownLabelError(
                must(name, owner, "labelled with known categories (or pass grow=True)", unknown)
            )
        return kept

    def encode(
        self, detections: Sequence[Detection], *, grow: bool = False, ignore_unknown: bool = False
    ) -> FloatArray:
        """The LV of one view, shape ``(len(vocabulary),)``.

        Labels are matched by :func:`normalize_name`: " Milk" and "milk" fill
        one dimension.

        Parameters
        ----------
        detections : sequence of Detection
        grow : bool, default False
            Add unknown categories to the vocabulary (teaching). Otherwise an
            unknown label raises :class:`UnknownLabelError`, unless
            ``ignore_unknown`` drops it.
        ignore_unknown : bool, default False
            Drop detections of unknown categories (patrol: the household's
            vocabulary is what was taught).

        Raises
        ------
        UnknownLabelError
            A label is not in the vocabulary and neither ``grow`` nor ``ignore_unknown``.
        ValidationError
            A detection is malformed (blank label, confidence outside [0, 1]).
        """
        return self._encode(detections, grow, ignore_unknown, "detections", "Encoder.encode")

    def _encode(
        self,
        detections: Sequence[Detection],
        grow: bool,
        ignore_unknown: bool,
        name: str,
        owner: str,
    ) -> FloatArray:
        """:meth:`encode`, with errors naming the caller's parameter ``name`` of ``owner``."""
        kept = self._checked(detections, grow or ignore_unknown, name, owner)
        if not grow:
            kept = [d for d in kept if d.label in self.vocabulary]
        else:
            for det in kept:  # only after every detection was checked: no half-grown vocabulary
                self.vocabulary.add(det.label)
        lv = np.zeros(len(self.vocabulary))
        for det in kept:
            j = self.vocabulary.index(det.label)
            if self.mode == "presence":
                lv[j] = 1.0
            elif self.mode == "count":
                lv[j] += 1.0
            else:
                lv[j] = max(lv[j], det.confidence)
        return lv

    def pad(self, lv: Any) -> FloatArray:
        """``lv`` padded with zeros to the vocabulary's current size."""
        return pad_lv(lv, len(self.vocabulary))

    def decode(self, lv: Any, threshold: float = 0.5) -> list[str]:
        """The categories whose dimension of ``lv`` is at least ``threshold``, in order.

        A shorter LV (older vocabulary) is padded with zeros; a longer one raises.
        """
        check_number(threshold, "threshold", "Encoder.decode")
        arr = self.pad(as_float_array(lv, "lv", "Encoder.decode", ndim=1, nonnegative=True))
        labels = self.vocabulary.labels
        return [labels[j] for j in np.flatnonzero(arr >= threshold)]
