"""How far a better patrol could take the reminders: the active patrol against a clairvoyant one.

The clairvoyant patrol reads the simulator's true household, which no robot can: before each
view it takes the patrolled context whose view is expected, over the detections the *true*
state gives, to bring the reasoner's P(gone) of the tracked items closest to the truth
(squared error). Its reasoner is ctxmem's default one, fed the same noisy views as any other
arm. So it bounds what choosing the views alone can add for that reasoner with the same
number of visits: where the clairvoyant arm is far above the active one, the views, not the
inference from them, are what limits the reminders.

Three arms on the same seeds: the paper's system (product rule, random patrol), ctxmem's
defaults (probabilistic reasoner, active patrol) and the reasoner with the clairvoyant
patrol. It prints F1 and false alarms per week (mean over seeds) and the paired F1 difference
of each of the last two from the first, with its 95 % confidence interval. Run from the
repository root::

    python benchmarks/patrol_bound.py [--seeds 0:100] [--workers 2] [--scenarios 1,2,...]
"""

from __future__ import annotations

import numpy as np
from households import ci95, mean_of, print_table

import ctxmem.sim.runner as runner
from ctxmem.reasoning import ProbabilisticReasoner
from ctxmem.reasoning.patrol import register_patrol
from ctxmem.runtime import GroceryReminder
from ctxmem.sim.compare import Comparison
from ctxmem.sim.scenario import Scenario
from ctxmem.sim.world import World

ARMS = [("product", "random"), ("probabilistic", "active"), ("probabilistic", "clairvoyant")]
HEADER = (
    "paper: product + random | ctxmem: probabilistic + active | probabilistic + clairvoyant "
    "| ΔF1 active, 95 % CI | ΔF1 clairvoyant, 95 % CI"
)


class _SeenWorld(World):
    """The simulator's world, remembered where the clairvoyant patrol can read it."""

    current: World | None = None

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        _SeenWorld.current = self


# At import, so that worker processes (forked or spawned) run their seeds with it too.
runner.World = _SeenWorld  # type: ignore[attr-defined]


class ClairvoyantPatrol:
    """The view that most reduces the squared error of P(gone) against the true state."""

    name = "clairvoyant"

    def next_context(
        self, reminder: GroceryReminder, day: int, visits_left: int, rng: np.random.Generator
    ) -> str:
        r = reminder.reasoner
        world = _SeenWorld.current
        if not isinstance(r, ProbabilisticReasoner) or world is None:
            raise TypeError("the clairvoyant patrol needs the probabilistic reasoner in the sim")
        contexts = r.contexts_
        b = np.exp(r.beliefs_on(day))  # (n, 1 + C)
        there = np.array([[world.state[c][label] > 0 for c in contexts] for label in r.labels_])
        truth = (~there.any(axis=1)).astype(float)  # gone from the patrolled contexts
        before = (b[:, 0] - truth) ** 2
        f = r.p_false_
        values = []
        for c in range(len(contexts)):
            q = 1.0 - (1.0 - r.p_detect_[:, c]) * (1.0 - f)
            seen = np.repeat(f[:, None], b.shape[1], axis=1)
            seen[:, 1 + c] = q
            p_seen = (b * seen)[:, 0] / (b * seen).sum(axis=1)  # P(gone | detected)
            p_missed = (b * (1 - seen))[:, 0] / (b * (1 - seen)).sum(axis=1)
            chance = np.where(there[:, c], q, f)  # P(detected) in the true state
            after = chance * (p_seen - truth) ** 2 + (1 - chance) * (p_missed - truth) ** 2
            values.append(float(np.sum((before - after)[r.tracked_])))
        return contexts[int(np.argmax(values))]


register_patrol("clairvoyant", ClairvoyantPatrol)


def main() -> None:
    print_table(__doc__.splitlines()[0], HEADER, ARMS, _row)


def _row(c: Comparison) -> list[str]:
    figures = [
        (mean_of(a.per_seed("f1")), mean_of(a.per_seed("false_alarms_per_week"))) for a in c.arms
    ]
    cells = [f"{f1:.3f}, {fa:.2f} FA/wk" for f1, fa in figures]
    diffs = [c.difference(i, "f1") for i in (1, 2)]
    return [*cells, *(f"{d.mean:+.3f} ± {ci95(d.sd, d.n):.3f}" for d in diffs)]


if __name__ == "__main__":
    main()
