"""Exp. 1 in an idealised model, and with real SUSTAIN teaching, side by side.

The idealised model: perfect teaching (noise-free taught views) and the perception rates
known to the reasoner (the default noise: detected with p = 0.6 x 0.96 = 0.576, a false
detection of a given item in a view about 0.03). "Real" teaching: the taught views go
through the same noise as the patrol views and the reasoner estimates the rates itself
(from the taught views, then from its patrol views).

    python benchmarks/idealised_exp1.py [--seeds A:B]

prints mean F1 and false alarms per week over the seeds for the paper's rule with random
patrol and for ctxmem's probabilistic reasoner with random and active patrol (and, with real
teaching, with the rates given instead of estimated).
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable, Sequence

import numpy as np

from ctxmem.reasoning import REASONERS, BeliefParams, ProbabilisticReasoner
from ctxmem.sim.noise import NoiseModel
from ctxmem.sim.runner import apply_overrides, run_scenario
from ctxmem.sim.scenario import Perception, resolve_scenario

KNOWN = BeliefParams(detection_rate=0.576, false_detection_rate=0.03)


def perfect_teaching() -> Callable[[Perception, Sequence[str], np.random.Generator], NoiseModel]:
    """A perceiver factory whose first stream (teaching) makes no error."""
    calls = [0]

    def make(params: Perception, labels: Sequence[str], rng: np.random.Generator) -> NoiseModel:
        calls[0] += 1
        clean = Perception(miss=0.0, confuse=0.0, spurious_per_visit=0.0)
        return NoiseModel(clean if calls[0] == 1 else params, labels, rng)

    return make


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:100")
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    REASONERS["probabilistic-known-rates"] = lambda: ProbabilisticReasoner(KNOWN)
    arms = [
        ("idealised", "product", "random"),
        ("idealised", "probabilistic-known-rates", "random"),
        ("idealised", "probabilistic-known-rates", "active"),
        ("real teaching", "product", "random"),
        ("real teaching", "probabilistic", "random"),
        ("real teaching", "probabilistic", "active"),
        ("real teaching", "probabilistic-known-rates", "active"),
    ]
    print(f"paper-exp1, seeds {lo}..{hi - 1}: mean F1 and false alarms/week over seeds")
    for model, reasoner, patrol in arms:
        scenario = apply_overrides(resolve_scenario(1), reasoner=reasoner, patrol=patrol)
        runs = [
            run_scenario(
                scenario,
                seed,
                perceiver=perfect_teaching() if model == "idealised" else NoiseModel,
            )
            for seed in range(lo, hi)
        ]
        f1 = statistics.fmean(r.totals.f1 for r in runs)
        fa = statistics.fmean(r.totals.false_alarms_per_week for r in runs)
        print(f"{model:<13} | {reasoner:<25} | {patrol:<6} | F1 {f1:.3f} | {fa:.2f} alarms/week")


if __name__ == "__main__":
    main()
