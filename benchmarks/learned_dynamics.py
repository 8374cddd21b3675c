"""Other ways to learn the household's dynamics, against the default reasoner (none is built in).

The default reasoner learns the run-out rate online, a day at a time, and counts where moved
items turn up: every detection of an item away from its home contexts, weighed by the belief.
Two things bias those counts. A room the robot looks into often collects more finds than a
room where more items were put, and the false-detection rate read from the taught views is
low, so phantoms read as items carried somewhere. The variants, all with the active patrol:

``learn-move-rate``
    The default with ``BeliefParams(learn_move_rate=True)``.
``per-view-1in3``, ``per-view-pooled``
    Move destinations from the finds *per view* of each context: a prior of one find in three
    views, or shrunk toward the rate pooled over all contexts with 10 pseudo-views; the move
    rate learned too.
``batch-em``
    Baum-Welch over every view since teaching: each shopping period is a hidden Markov chain
    per item (gone, or in one of the C contexts; the default's transition and detection
    model). Each day it re-estimates the run-out and move rates (with the default's pooling
    toward their priors), the destinations (from the expected moves, so where the robot looked
    is accounted for) and one false-detection rate for every item, then filters the current
    period again with them.
``batch-em-0.55``, ``batch-em-no-false``
    The same at threshold 0.55, and without the false-detection rate.

Every arm but ``batch-em-0.55`` reports at threshold 0.45, the default when they were
measured. It prints F1 and false alarms a week (means over seeds) per scenario and their mean
over the scenarios. Tuning seeds (from 1000 up) by default: these are experiments on the defaults.
Run from the repository root::

    python benchmarks/learned_dynamics.py [--seeds 1000:1100] [--scenarios ...] [--variants ...]
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from households import mean_of, scenario_args

from ctxmem._typing import FloatArray
from ctxmem.reasoning import (
    REASONERS,
    BeliefParams,
    ProbabilisticReasoner,
    observation_log_likelihood,
)
from ctxmem.sim.compare import compare


class PerViewDestinations(ProbabilisticReasoner):
    """Move destinations from the finds away from home per view of each context.

    ``pooled``: shrink each context's rate toward the rate pooled over all contexts with
    ``strength`` pseudo-views; otherwise a prior of one find in ``strength`` views.
    """

    def __init__(self, params: BeliefParams, strength: float, pooled: bool) -> None:
        super().__init__(params)
        self.strength, self.pooled = strength, pooled
        self._views: FloatArray | None = None

    def bind(self, ltcm: Any) -> None:
        self._views = None
        super().bind(ltcm)

    def _learn_from_day(self) -> None:
        if self._views is None:
            self._views = np.zeros(len(self.contexts_))
        for c, _ in self._day_views:
            self._views[c] += 1
        super()._learn_from_day()

    def _destination(self) -> FloatArray:
        n = len(self.contexts_)
        views = self._views if self._views is not None else np.zeros(n)
        found = self._moved_to - 1.0  # less the base class's pseudo-count of one
        if not self.pooled:
            rate = (1.0 + found) / (self.strength + views)
        elif views.sum() == 0 or found.sum() <= 0:
            return np.full(n, 1.0 / n)
        else:
            rate = (found + self.strength * found.sum() / views.sum()) / (views + self.strength)
        out: FloatArray = rate / rate.sum()
        return out


class BatchEM(ProbabilisticReasoner):
    """Run-out and move rates, destinations and a false-detection rate by Baum-Welch."""

    def __init__(self, params: BeliefParams, learn_false: bool = True, iterations: int = 8):
        super().__init__(params)
        self.learn_false, self.iterations = learn_false, iterations
        self._periods: list[dict[int, list[tuple[int, np.ndarray]]]] = []
        self._fit: dict[str, Any] | None = None

    def bind(self, ltcm: Any) -> None:
        self._periods, self._fit = [], None
        super().bind(ltcm)

    def reset(self) -> None:
        if self._ltcm is not None:
            self._periods.append({})  # a new shopping period: a new chain
        super().reset()

    def observe(self, observation: Any) -> None:
        super().observe(observation)
        if observation.context in self.contexts_:
            n = len(self.labels_)
            lv = observation.lv[:n]
            detected = np.zeros(n, dtype=bool)
            detected[: lv.shape[0]] = lv > 0
            c = self._context_index[observation.context]
            self._periods[-1].setdefault(observation.day, []).append((c, detected))

    def _destination(self) -> FloatArray:
        if self._fit is not None:
            out: FloatArray = self._fit["dest"]
            return out
        return super()._destination()

    def _rates(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        p_ctx, p_false, p_item = super()._rates()
        if self._fit is not None and self.learn_false:
            p_false = np.full_like(p_false, self._fit["f"])
            low = np.minimum(p_false + 1e-3, 0.999)
            p_ctx, p_item = np.maximum(p_ctx, low[:, None]), np.maximum(p_item, low)
        return p_ctx, p_false, p_item

    def _advance(self, day: int) -> None:
        new_day = self.day_ is not None and day > self.day_
        super()._advance(day)
        if new_day and any(self._periods):
            self._estimate()
            self._refilter(day)

    def _chain(self, run_out: float, move: float, dest: FloatArray) -> tuple[Any, Any]:
        """Per-item transition matrices (n, S, S) and initial beliefs (n, S), S = 1 + C."""
        pr = self.params
        n, n_ctx = self.home_.shape
        t = np.zeros((n, 1 + n_ctx, 1 + n_ctx))
        t[:, 0, 0] = 1 - pr.restock
        t[:, 0, 1:] = pr.restock * self.home_
        t[:, 1:, 0] = run_out
        t[:, 1:, 1:] = (1 - run_out) * (move * dest + (1 - move) * np.eye(n_ctx))[None]
        init = np.concatenate(
            [np.full((n, 1), pr.prior_missing), (1 - pr.prior_missing) * self.home_], axis=1
        )
        return t, init

    def _emission(self, views: list[tuple[int, np.ndarray]], f: float) -> FloatArray:
        """P(the day's views | state), shape (n, 1 + C): the default's detection model."""
        p_false = np.full(len(self.labels_), f)
        log_e = sum(
            (observation_log_likelihood(det, c, self.p_detect_, p_false) for c, det in views),
            start=np.zeros((len(self.labels_), 1 + len(self.contexts_))),
        )
        out: FloatArray = np.exp(log_e)
        return out

    def _forward(
        self, period: dict[int, list[tuple[int, np.ndarray]]], t: Any, init: Any, f: float
    ) -> tuple[list[int], list[FloatArray], list[FloatArray]]:
        days, alphas, emissions = sorted(period), [], []
        a = init.copy()
        for k, d in enumerate(days):
            for _ in range(d - days[k - 1] if k else 0):
                a = np.einsum("ns,nst->nt", a, t)
            e = self._emission(period[d], f)
            a = a * e
            a = a / a.sum(axis=1, keepdims=True)
            alphas.append(a)
            emissions.append(e)
        return days, alphas, emissions

    def _estimate(self) -> None:
        pr = self.params
        fit = self._fit or {
            "run_out": pr.run_out,
            "move": pr.move,
            "dest": super()._destination(),
            "f": float(np.mean(self.p_false_[self.tracked_])),
        }
        run_out, move, dest, f = fit["run_out"], fit["move"], fit["dest"].copy(), fit["f"]
        tr = self.tracked_
        for _ in range(self.iterations):
            t, init = self._chain(run_out, move, dest)
            counts = np.zeros(6)  # run-outs, present-days, moves, stays, false k, false n
            moved_to = np.zeros_like(dest)
            for period in self._periods:
                if not period:
                    continue
                days, alphas, emissions = self._forward(period, t, init, f)
                betas = [np.ones_like(alphas[-1])]
                for k in range(len(days) - 2, -1, -1):
                    step = np.linalg.matrix_power(t, days[k + 1] - days[k])
                    b = np.einsum("nst,nt->ns", step, emissions[k + 1] * betas[0])
                    betas.insert(0, b / b.sum(axis=1, keepdims=True))
                for k, d in enumerate(days):
                    g = alphas[k] * betas[k]
                    g = g / g.sum(axis=1, keepdims=True)
                    for c, det in period[d]:
                        away = (1 - g[:, 1 + c])[tr]
                        counts[4:] += (np.sum(away * det[tr]), np.sum(away))
                    if k == 0 or d - days[k - 1] != 1:
                        continue  # the nights' counts: one night between two viewed days
                    xi = alphas[k - 1][:, :, None] * t * (emissions[k] * betas[k])[:, None, :]
                    xi = (xi / xi.sum(axis=(1, 2), keepdims=True))[tr]
                    stay = xi[:, 1:, 1:]
                    to = t[tr][:, 1:, 1:]
                    moved = stay * (1 - run_out) * move * dest / np.where(to > 0, to, 1.0)
                    moved_to += moved.sum(axis=(0, 1))
                    counts[:4] += (xi[:, 1:, 0].sum(), xi[:, 1:, :].sum(), moved.sum(), stay.sum())
            run_out = (counts[0] + pr.run_out_pooling * pr.run_out) / (
                counts[1] + pr.run_out_pooling
            )
            move = (counts[2] + pr.move_pooling * pr.move) / (counts[3] + pr.move_pooling)
            dest = (moved_to + 1.0) / (moved_to.sum() + len(dest))
            a, b = pr.false_detection_prior
            if self.learn_false:
                f = (counts[4] + a) / (counts[5] + a + b)
        self._fit = {"run_out": run_out, "move": move, "dest": dest, "f": f}
        self._dynamics = replace(self._dynamics, run_out=float(run_out), move=float(move))
        if self.learn_false:
            self.p_detect_, self.p_false_, self.p_item_ = self._rates()

    def _refilter(self, day: int) -> None:
        """The current period filtered again with the new estimates, to the start of ``day``."""
        assert self._fit is not None
        period = {d: v for d, v in self._periods[-1].items() if d < day}
        if not period:
            return
        t, init = self._chain(self._fit["run_out"], self._fit["move"], self._fit["dest"])
        days, alphas, _ = self._forward(period, t, init, self._fit["f"])
        a = alphas[-1]
        for _ in range(day - days[-1]):
            a = np.einsum("ns,nst->nt", a, t)
        self.log_belief_ = np.log(np.clip(a, 1e-300, None))


# Every arm reports at threshold 0.45, the default when these were measured (it is 0.5 now).
T = 0.45
VARIANTS: dict[str, Callable[[], ProbabilisticReasoner]] = {
    "learn-move-rate": lambda: ProbabilisticReasoner(
        BeliefParams(threshold=T, learn_move_rate=True)
    ),
    "per-view-1in3": lambda: PerViewDestinations(
        BeliefParams(threshold=T, learn_move_rate=True), 3.0, False
    ),
    "per-view-pooled": lambda: PerViewDestinations(
        BeliefParams(threshold=T, learn_move_rate=True), 10.0, True
    ),
    "batch-em": lambda: BatchEM(BeliefParams(threshold=T)),
    "batch-em-0.55": lambda: BatchEM(BeliefParams(threshold=0.55)),
    "batch-em-no-false": lambda: BatchEM(BeliefParams(threshold=T), learn_false=False),
}
# At import, so that worker processes (forked or spawned) know the arms too.
REASONERS.update(VARIANTS)
REASONERS["default-0.45"] = lambda: ProbabilisticReasoner(BeliefParams(threshold=T))


def main() -> None:
    seeds, workers, scenarios, variants = scenario_args(
        __doc__.splitlines()[0], list(VARIANTS), seeds="1000:1100"
    )
    arms = [("default-0.45", "active"), *((v, "active") for v in variants)]
    print("| scenario | default at 0.45 | " + " | ".join(variants) + " |")
    print("|---" * (len(arms) + 1) + "|")
    start = time.perf_counter()
    totals = np.zeros((len(arms), 2))
    for name in scenarios:
        c = compare(name, seeds, arms, workers=workers)
        row = []
        for i, arm in enumerate(c.arms):
            f1 = mean_of(arm.per_seed("f1"))
            fa = mean_of(arm.per_seed("false_alarms_per_week"))
            totals[i] += (f1, fa)
            row.append(f"{f1:.3f} / {fa:.2f}")
        print(f"| {name} | " + " | ".join(row) + " |", flush=True)
    means = totals / len(scenarios)
    print("| mean | " + " | ".join(f"{f1:.3f} / {fa:.2f}" for f1, fa in means) + " |")
    print(f"\nF1 / false alarms a week; {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
