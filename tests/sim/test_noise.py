"""The noise model: its rates converge to their parameters; errors are what they claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxmem.encoding import Detection
from ctxmem.sim.noise import NoiseCounts, NoiseModel, Perceiver
from ctxmem.sim.scenario import NOISE_PRESETS, Perception

LABELS = ("apple", "banana", "book", "cereal", "milk")


@pytest.mark.parametrize("preset", ["default", "counted"])
def test_rates_converge_to_parameters(preset: str) -> None:
    p = NOISE_PRESETS[preset]
    m = NoiseModel(p, LABELS, np.random.default_rng(12345))
    views = 20_000
    objects = ["apple", "milk", "book"]
    for _ in range(views):
        m.view(objects)
    c = m.counts
    n = c.objects
    assert n == 3 * views and c.views == views
    # generous bounds: 6 standard errors of a binomial / Poisson mean
    for rate, want in ((c.missed / n, p.miss), (c.confused / n, p.confuse)):
        se = math.sqrt(want * (1 - want) / n)
        assert abs(rate - want) < 6 * se + 1e-9
    lam = p.spurious_per_visit
    assert abs(c.spurious / views - lam) < 6 * math.sqrt(lam / views)


def test_detections_are_the_correct_ones_plus_errors() -> None:
    m = NoiseModel(Perception(0.3, 0.3, 0.5), LABELS, np.random.default_rng(1))
    correct = wrong = 0
    for _ in range(2000):
        before = NoiseCounts(**vars_of(m.counts))
        dets = m.view(["milk"])
        assert all(isinstance(d, Detection) and d.label in LABELS for d in dets)
        after = m.counts
        spurious = after.spurious - before.spurious
        assert len(dets) == (1 - (after.missed - before.missed)) + spurious
        if after.confused > before.confused:
            assert dets[0].label != "milk"  # a confusion is never the true label
            wrong += 1
        elif after.missed == before.missed:
            assert dets[0].label == "milk"
            correct += 1
    assert correct > 0 and wrong > 0


def vars_of(c: NoiseCounts) -> dict[str, int]:
    return {k: getattr(c, k) for k in ("views", "objects", "missed", "confused", "spurious")}


def test_confusions_spread_over_the_other_labels() -> None:
    m = NoiseModel(Perception(0.0, 1.0, 0.0), LABELS, np.random.default_rng(3))
    seen = [m.view(["cereal"])[0].label for _ in range(5000)]
    counts = {lab: seen.count(lab) for lab in LABELS}
    assert counts["cereal"] == 0
    for lab in ("apple", "banana", "book", "milk"):
        assert 1000 < counts[lab] < 1500  # 1250 expected


def test_noiseless_model_is_exact_and_seeded_runs_repeat() -> None:
    m = NoiseModel(Perception(0.0, 0.0, 0.0), LABELS, np.random.default_rng(0))
    assert [d.label for d in m.view(["milk", "milk", "book"])] == ["milk", "milk", "book"]
    assert m.view([]) == []
    a = NoiseModel(NOISE_PRESETS["counted"], LABELS, np.random.default_rng(7))
    b = NoiseModel(NOISE_PRESETS["counted"], LABELS, np.random.default_rng(7))
    for _ in range(50):
        assert a.view(["milk", "apple"]) == b.view(["milk", "apple"])
    assert a.counts == b.counts


def test_counts_add_and_serialise() -> None:
    c = NoiseCounts(1, 3, 1, 1, 2).add(NoiseCounts(1, 2, 0, 1, 0))
    assert c == NoiseCounts(2, 5, 1, 2, 2)
    assert c.to_dict() == {
        "views": 2,
        "objects": 5,
        "missed": 1,
        "confused": 2,
        "errors": 3,
        "spurious": 2,
    }
    assert isinstance(NoiseModel(Perception(), LABELS, np.random.default_rng(0)), Perceiver)
