"""Perception noise: what a simulated camera + detector reports for a view.

For every object in view, independently: with probability ``miss`` nothing is
detected; with probability ``confuse`` it is detected under a wrong label,
drawn uniformly among the household's other labels; otherwise it is detected
correctly. On top, each view yields ``Poisson(spurious_per_visit)`` clutter
detections, each with a label drawn uniformly among all the household's
labels. The model counts what it produced (:class:`NoiseCounts`) so a run can
be held against the paper's 155 objects / 68 errors / 35 clutter detections.

Examples
--------
>>> import numpy as np
>>> from ctxmem.sim.scenario import Perception
>>> m = NoiseModel(Perception(miss=0.0, confuse=0.0, spurious_per_visit=0.0),
...                labels=("apple", "milk"), rng=np.random.default_rng(0))
>>> [d.label for d in m.view(["milk", "apple"])]
['milk', 'apple']
>>> m.counts.objects, m.counts.errors
(2, 0)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ctxmem.encoding import Detection
from ctxmem.sim.scenario import Perception

__all__ = ["NoiseCounts", "NoiseModel", "Perceiver"]


@dataclass(slots=True)
class NoiseCounts:
    """Tally of what a noise model produced.

    Attributes
    ----------
    views : int
        Views taken.
    objects : int
        Objects that were really in view.
    missed : int
        Of those, not detected.
    confused : int
        Of those, detected under a wrong label.
    spurious : int
        Clutter detections of objects that were not there.
    """

    views: int = 0
    objects: int = 0
    missed: int = 0
    confused: int = 0
    spurious: int = 0

    @property
    def errors(self) -> int:
        """Objects missed or mislabelled (the paper's "68 of 155")."""
        return self.missed + self.confused

    def add(self, other: NoiseCounts) -> NoiseCounts:
        """The sum of two tallies (a new object)."""
        return NoiseCounts(
            self.views + other.views,
            self.objects + other.objects,
            self.missed + other.missed,
            self.confused + other.confused,
            self.spurious + other.spurious,
        )

    def to_dict(self) -> dict[str, int]:
        """JSON form, with ``errors``."""
        return {
            "views": self.views,
            "objects": self.objects,
            "missed": self.missed,
            "confused": self.confused,
            "errors": self.errors,
            "spurious": self.spurious,
        }


@runtime_checkable
class Perceiver(Protocol):
    """Anything that turns the objects in view into detections (the simulated camera)."""

    counts: NoiseCounts

    def view(self, objects: Sequence[str]) -> list[Detection]:
        """Detections of one view of ``objects``."""
        ...


class NoiseModel:
    """The simulator's perception noise (missed, mislabelled, spurious).

    Parameters
    ----------
    params : Perception
        The rates.
    labels : sequence of str
        The household's object categories: wrong labels and clutter labels
        are drawn from them.
    rng : numpy.random.Generator
        Source of all randomness.

    Attributes
    ----------
    counts : NoiseCounts
        What the model produced so far.
    """

    def __init__(self, params: Perception, labels: Sequence[str], rng: np.random.Generator) -> None:
        self.params = params
        self.labels = tuple(labels)
        self.rng = rng
        self.counts = NoiseCounts()
        self._index = {lab: i for i, lab in enumerate(self.labels)}

    def view(self, objects: Sequence[str]) -> list[Detection]:
        """Detections of one view of ``objects`` (one entry per copy in view)."""
        p = self.params
        rng = self.rng
        n_labels = len(self.labels)
        out: list[Detection] = []
        c = self.counts
        c.views += 1
        c.objects += len(objects)
        if objects:
            u = rng.random(len(objects))
            for obj, ui in zip(objects, u, strict=True):
                if ui < p.miss:
                    c.missed += 1
                elif ui < p.miss + p.confuse and n_labels > 1:
                    c.confused += 1
                    # a uniform draw among the other labels: shift past the true one
                    k = int(rng.integers(n_labels - 1))
                    true = self._index.get(obj, -1)
                    if true >= 0 and k >= true:
                        k += 1
                    out.append(Detection(self.labels[k]))
                else:
                    out.append(Detection(obj))
        if p.spurious_per_visit > 0 and n_labels:
            n = int(rng.poisson(p.spurious_per_visit))
            if n:
                c.spurious += n
                out.extend(Detection(self.labels[int(k)]) for k in rng.integers(n_labels, size=n))
        return out
