"""The probabilistic reasoner's model: its parameters and the maths of one step.

:class:`BeliefParams` holds what the reasoner assumes of the household (how often items
run out, come back and move) and of perception (priors of the detection rates, the rule
its reports decide by). The functions here are the exact steps of the filter, pure and
vectorised over items: :func:`observation_log_likelihood` (what a view says of an item in
each state), :func:`day_transition` (what a night may change), and the visit values the
active patrol spends its visits by. :class:`~ctxmem.reasoning.probabilistic.ProbabilisticReasoner`
applies them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Final, NamedTuple

import numpy as np

from ctxmem._typing import BoolArray, FloatArray
from ctxmem._validation import check_in, check_number, must
from ctxmem.exceptions import ValidationError

__all__ = ["DECISIONS", "BeliefParams", "day_transition", "observation_log_likelihood"]

#: The rules a report may choose its items by (:attr:`BeliefParams.decision`).
DECISIONS: Final = ("threshold", "expected-f1", "pooled-f1", "cost")


@dataclass(frozen=True, slots=True)
class BeliefParams:
    """The probabilistic reasoner's model of the household and of perception.

    Parameters
    ----------
    prior_missing : float, default 0.05
        P(gone) of every item after learning and after each shopping (reset).
    run_out : float, default 0.10
        Per-day probability that a present item is used up.
    restock : float, default 0.02
        Per-day probability that a gone item comes back (put where it is expected).
    move : float, default 0.05
        Per-day probability that a present item is picked up and put down in a
        patrolled context drawn from the move destinations: uniform over the C patrolled
        contexts at first (its own included, so (C − 1)/C of these moves change where it
        is), then, with ``learn_moves``, where moved items have turned up.
    location_floor : float, default 0.05
        Share of the initial location belief spread uniformly over the patrolled
        contexts, so no context is ever ruled out for an item.
    detection_prior : tuple of 2 floats, default (2.0, 1.0)
        Beta prior (a, b) of an item's detection rate where it is (mean 2/3).
    false_detection_prior : tuple of 2 floats, default (0.5, 10.0)
        Beta prior (a, b) of an item's false-detection rate where it is not (mean ≈ 0.05).
    threshold : float, default 0.5
        An item is reported missing when P(gone) reaches it. The default reports an
        item when it is more likely gone than not: the cut of least expected cost when
        a false alarm and a miss cost the same (``decision="cost"`` with equal costs),
        so no figure is tuned into it. Lower values favour recall, higher ones fewer
        false alarms. On tuning seeds (1000 up, disjoint from the seeds 0-99 the docs
        report on) with the active patrol it has a higher F1 and fewer false alarms
        than 0.45 on each of the paper's three experiments; over the nine shipped
        scenarios about an eighth fewer false alarms at a mean F1 0.006 lower (lower
        on the noisy detector, where 0.45 does better).
        ``benchmarks/threshold_sweep.py`` and ``benchmarks/decision_rules.py
        --households`` print the trade-offs.
    learn_rates : bool, default True
        Refine the detection rates with the patrol views, not only the few taught
        views: at the end of each day, each view counts with the weight
        P(the item was there | all seen that day). Shopping (reset)
        keeps what was learned about perception; a new bind starts again.
    learn_false_rates : bool, default False
        Refine the false-detection rates with the patrol views too (with
        ``learn_rates``): each view counts toward an item's false-detection rate with
        the weight P(the item was not in the viewed context | all seen that day). The
        taught views alone underestimate the rate of a detector that sees phantoms
        (about half of it on the noisy household), and this brings the estimate close
        to the detector's; on the shipped households it did not make the reminders
        better (``docs/households.md``), so it is off by default.
    learn_run_out : bool, default True
        Learn the household's own ``run_out`` from the beliefs (an online EM): the
        expected run-outs since bind (each shopping period's growth of Σ P(gone) from
        ``prior_missing``, plus ``restock`` × the item-days gone) over the expected
        item-days present, counted a day at a time, with ``run_out_pooling`` item-days
        of ``run_out`` as the prior. An item never seen adds its prior's expectation to
        both and so does not move the estimate. A household that loses one item a week
        then stops expecting ten, and reminds less of items merely unseen: over the
        nine shipped scenarios it cut the false alarms by about a sixth at the same F1
        (``docs/households.md``).
    run_out_pooling : float, default 60
        Pseudo item-days of ``run_out`` in that estimate.
    learn_move_rate : bool, default False
        Learn the household's own ``move`` rate, as ``learn_run_out`` does the run-out
        rate: each day's expected moves given what the day's views showed (a one-day
        lag smoother: P(a move in the night before | the beliefs before it and the
        day's views)) over the expected item-days present, with ``move_pooling``
        item-days of ``move`` as the prior.
    move_pooling : float, default 60
        Pseudo item-days of ``move`` in that estimate.
    learn_moves : bool, default True
        Learn where moved items go (with ``learn_rates``): detections of items away from
        their home contexts, weighed by the belief, turn the uniform move destination
        into the household's own.
    item_pooling, context_pooling, false_pooling : float, default 30, 30 and 20
        Pseudo-views that pull each item's detection rate toward the rate pooled over
        all items, each item's rate in a context toward the item's, and each item's
        false-detection rate toward the pooled one: perception's reliability is mostly
        shared, and five taught views per context say little about one item.
    spare_prior : float, default 0.9
        P(a spare is in a storage context) for an item taught there (0.02 for any
        other item) after each shopping (reset), before the storage views since.
    spare_run_out : float, default 0.1
        Per-day probability that a spare in storage is used up. Between two looks
        into storage the belief that a spare is there decays by ``1 − spare_run_out``
        a day, so a spare seen on Monday is not taken for granted on Saturday after
        looks that missed it.
    detection_rate, false_detection_rate : float, optional
        Override the rates estimated from the taught views for every item.
    decision : {"threshold", "expected-f1", "pooled-f1", "cost"}, default "threshold"
        How a report chooses its items from their P(gone): those reaching
        ``threshold``; the set of highest expected F1 of this report under the beliefs
        (:func:`ctxmem.reasoning.decision.best_f1_set`); the set of highest expected F1 pooled
        with the reports before it since :meth:`~ProbabilisticReasoner.bind` (their
        expected true positives and misses, as a household's record is scored); or
        the set of least expected cost, P(gone) · ``miss_cost`` > (1 − P(gone)) ·
        ``false_alarm_cost`` (:func:`ctxmem.reasoning.decision.cost_set`). The active patrol
        aims its visits at the same cut: ``threshold``, the cost ratio's
        ``false_alarm_cost / (false_alarm_cost + miss_cost)``, or half the expected F1
        of the reports so far for the F1 rules (the F1-optimal cut, Lipton et al. 2014).
    false_alarm_cost, miss_cost : float, default 1.0
        The costs of ``decision="cost"``: reminding of an item that is there, and
        not reminding of one that is gone (positive; only their ratio matters).
    """

    prior_missing: float = 0.05
    run_out: float = 0.10
    restock: float = 0.02
    move: float = 0.05
    location_floor: float = 0.05
    detection_prior: tuple[float, float] = (2.0, 1.0)
    false_detection_prior: tuple[float, float] = (0.5, 10.0)
    threshold: float = 0.5
    learn_rates: bool = True
    learn_false_rates: bool = False
    learn_run_out: bool = True
    run_out_pooling: float = 60.0
    learn_move_rate: bool = False
    move_pooling: float = 60.0
    learn_moves: bool = True
    item_pooling: float = 30.0
    context_pooling: float = 30.0
    false_pooling: float = 20.0
    spare_prior: float = 0.9
    spare_run_out: float = 0.1
    detection_rate: float | None = None
    false_detection_rate: float | None = None
    decision: str = "threshold"
    false_alarm_cost: float = 1.0
    miss_cost: float = 1.0

    def __post_init__(self) -> None:
        owner = "BeliefParams"
        check_in(self.decision, "decision", owner, DECISIONS)
        for name in ("false_alarm_cost", "miss_cost"):
            check_number(getattr(self, name), name, owner, low=0.0, low_inclusive=False)
        for name in ("prior_missing", "threshold", "spare_prior"):  # open interval (0, 1)
            check_number(
                getattr(self, name),
                name,
                owner,
                low=0.0,
                high=1.0,
                low_inclusive=False,
                high_inclusive=False,
            )
        for name in ("run_out", "restock", "move", "spare_run_out"):
            check_number(getattr(self, name), name, owner, low=0.0, high=1.0, high_inclusive=False)
        check_number(
            self.location_floor, "location_floor", owner, low=0.0, high=1.0, low_inclusive=False
        )
        for name in (
            "item_pooling",
            "context_pooling",
            "false_pooling",
            "run_out_pooling",
            "move_pooling",
        ):
            check_number(getattr(self, name), name, owner, low=0.0)
        for name in ("detection_prior", "false_detection_prior"):
            pair = getattr(self, name)
            if not (isinstance(pair, tuple) and len(pair) == 2):
                raise ValidationError(must(name, owner, "a pair (a, b) of positive numbers", pair))
            for v in pair:
                check_number(v, name, owner, low=0.0, low_inclusive=False)
        for name in ("detection_rate", "false_detection_rate"):
            value = getattr(self, name)
            if value is not None:
                check_number(
                    value, name, owner, low=0.0, high=1.0, low_inclusive=False, high_inclusive=False
                )
        for name in (
            "learn_rates",
            "learn_false_rates",
            "learn_run_out",
            "learn_move_rate",
            "learn_moves",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ValidationError(must(name, owner, "a bool", getattr(self, name)))
        if (
            self.detection_rate is not None
            and self.false_detection_rate is not None
            and self.detection_rate <= self.false_detection_rate
        ):
            raise ValidationError(
                must("detection_rate", owner, "above false_detection_rate", self.detection_rate)
            )


def _logsumexp(a: FloatArray, axis: int) -> FloatArray:
    peak = np.max(a, axis=axis, keepdims=True)
    peak = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):
        out: FloatArray = np.log(np.sum(np.exp(a - peak), axis=axis)) + np.squeeze(peak, axis)
    return out


def _entropy(p: FloatArray) -> FloatArray:
    """Binary entropy in bits, 0 at p in {0, 1}."""
    q = np.clip(p, 1e-300, 1.0)
    r = np.clip(1.0 - p, 1e-300, 1.0)
    out: FloatArray = -(p * np.log2(q) + (1.0 - p) * np.log2(r))
    return out


def _shrunk(k: Any, n: Any, a: float, b: float) -> float:
    """Posterior mean of a rate with a Beta(a, b) prior after k successes in n trials."""
    return float((k + a) / (n + a + b))


def _shrunk_to(k: Any, n: Any, mean: Any, strength: float) -> FloatArray:
    """Posterior mean with a Beta prior of the given mean and ``strength`` pseudo-trials."""
    out: FloatArray = (k + strength * mean) / (n + strength)
    return out


def _expected_presence(
    views: Sequence[FloatArray],
    contexts: tuple[str, ...],
    centroids: FloatArray,
    lambdas: FloatArray,
    cluster_ctx: tuple[str, ...],
) -> FloatArray:
    """How strongly each context holds each item, shape (d, C), from the LTCM clusters.

    A context's clusters are averaged, each weighted by the share of the context's
    taught views it is nearest to (attention-weighted L1, SUSTAIN's metric). A
    cluster SUSTAIN recruited for one odd view (a phantom detection, a missed
    object) then weighs one view's worth, not as much as the context's main cluster.
    """
    d = centroids.shape[1]
    held = np.zeros((d, len(contexts)))
    for k, (ctx, x) in enumerate(zip(contexts, views, strict=True)):
        rows = [i for i, c in enumerate(cluster_ctx) if c == ctx]
        if not rows:
            continue
        mine = np.clip(centroids[rows], 0.0, 1.0)
        if len(x):
            dist = np.abs(x[:, None, :] - mine[None, :, :]) @ lambdas  # (n, r)
            wins = np.bincount(np.argmin(dist, axis=1), minlength=len(rows)).astype(np.float64)
        else:
            wins = np.ones(len(rows))
        held[:, k] = (wins / wins.sum()) @ mine
    return held


def observation_log_likelihood(
    detected: BoolArray, visited: int, p_detect: FloatArray, p_false: FloatArray
) -> FloatArray:
    """``log P(view | state)`` for every item and state, shape (n, 1 + C).

    State 0 is "gone from the patrolled contexts"; state ``1 + c`` is "in patrolled
    context c". In the visited context the item is detected with
    ``1 − (1 − p_detect)(1 − p_false)``; anywhere else, or when gone, only falsely,
    with ``p_false``. So a detection never favours "gone" and a miss never
    disfavours it: ``P(D=1 | there) ≥ P(D=1 | not there)``.

    Parameters
    ----------
    detected : bool array (n,)
    visited : int
        Index of the visited context among the C patrolled ones.
    p_detect : array (n, C)
        Detection rate of each item in each context, were it there.
    p_false : array (n,)
        False-detection rate of each item where it is not.
    """
    n_ctx = p_detect.shape[1]
    # Every column but the visited one holds the false-detection term: take the logs of
    # the (n,) rates once and repeat them, rather than of an (n, 1 + C) array.
    elsewhere = np.where(detected, np.log(p_false), np.log1p(-p_false))
    out: FloatArray = np.repeat(elsewhere[:, None], 1 + n_ctx, axis=1)
    here = 1.0 - (1.0 - p_detect[:, visited]) * (1.0 - p_false)
    out[:, 1 + visited] = np.where(detected, np.log(here), np.log1p(-here))
    return out


def day_transition(
    log_belief: FloatArray,
    days: int,
    params: BeliefParams,
    log_home: FloatArray,
    log_destination: FloatArray | None = None,
) -> FloatArray:
    """Advance beliefs (n, 1 + C) by ``days`` days of running out, restocking and moving.

    With P(gone) = g, P(in c) = b_c and ``home`` the initial location belief::

        g'   = g (1 − restock) + (1 − g) run_out
        b_c' = (1 − run_out) [(1 − move) b_c + move (1 − g) dest_c] + g restock home_c

    with ``dest`` where moved items go (``log_destination``, shape (C,), a distribution;
    uniform ``1 / C`` by default).

    P(gone) evolves on its own, whatever the locations: without evidence it drifts
    from the prior toward ``run_out / (run_out + restock)``, which is how old
    evidence fades. Nothing underflows: P(gone), P(present) and the locations given
    presence are advanced apart, the first two in logs (see ``_transition``).
    """
    if days <= 0:
        return log_belief
    n_ctx = log_belief.shape[1] - 1
    if log_destination is None:
        destination = np.full(n_ctx, 1.0 / n_ctx)
    else:
        destination = np.exp(log_destination - _logsumexp(log_destination, axis=0))
    beliefs = _transition(_factor(log_belief), days, params, _factor_home(log_home), destination)
    return _joint(beliefs)


class _Beliefs(NamedTuple):
    """Beliefs over the 1 + C states held as three factors, one row per item.

    ``log_gone`` and ``log_present`` (n,) are log P(gone) and log P(in some patrolled
    context); ``log_where`` (n, C) is log P(in context c | present), each row normalised,
    and ``where`` its exp (kept beside it: the day's transition and the active patrol
    read the probabilities). Held apart, P(present) is never computed as 1 − P(gone),
    and a view costs O(n) logs and exps, not O(n C).
    """

    log_gone: FloatArray
    log_present: FloatArray
    log_where: FloatArray
    where: FloatArray


class _Home(NamedTuple):
    """The initial location belief ``home`` (n, C) as a mass times a distribution."""

    where: FloatArray  # (n, C), home / mass: each row sums to 1
    log_where: FloatArray
    log_mass: FloatArray  # (n,), log Σ_c home_c: 0 for a tracked item


def _factor(log_belief: FloatArray) -> _Beliefs:
    """Split log-beliefs (n, 1 + C) into their factors (see :class:`_Beliefs`)."""
    loc = log_belief[:, 1:]
    log_present = _logsumexp(loc, axis=1)
    with np.errstate(invalid="ignore"):
        # an item surely gone has no location: any will do, its joint stays -inf
        log_where = np.where(
            np.isfinite(log_present)[:, None], loc - log_present[:, None], -np.log(loc.shape[1])
        )
    return _Beliefs(log_belief[:, 0].copy(), log_present, log_where, np.exp(log_where))


def _joint(beliefs: _Beliefs) -> FloatArray:
    """The log-beliefs (n, 1 + C) of factored ``beliefs``."""
    log_gone, log_present, log_where, _ = beliefs
    out = np.empty((log_where.shape[0], 1 + log_where.shape[1]))
    out[:, 0] = log_gone
    np.add(log_where, log_present[:, None], out=out[:, 1:])
    return out


def _factor_home(log_home: FloatArray) -> _Home:
    log_mass = _logsumexp(log_home, axis=1)
    log_where = log_home - log_mass[:, None]
    return _Home(np.exp(log_where), log_where, log_mass)


#: A row whose day mix (below) has a weight under this is mixed in logs: there an exp()
#: that underflowed could matter.
_SAFE_MIX = 1e-280


def _transition(
    beliefs: _Beliefs,
    days: int,
    params: BeliefParams,
    home: _Home,
    destination: FloatArray,
    *,
    with_logs: bool = True,
) -> _Beliefs:
    """:func:`day_transition` on factored beliefs.

    With g = P(gone), P = P(present), L_c = P(in c | present), ``home`` = m H (m its
    mass, H a distribution) and ``dest`` a distribution, the day's
    ``b_c' = (1 − run_out)[(1 − move) P L_c + move P dest_c] + g restock m H_c``
    sums to ``P' = (1 − run_out) P + g restock m``, hence::

        g'   = g (1 − restock) + P run_out
        P'   = P (1 − run_out) + g restock m
        L_c' = w [(1 − move) L_c + move dest_c] + (1 − w) H_c,   w = (1 − run_out) P / P'

    g' and P' add two (n,) terms each, in logs. L' mixes distributions, so it is summed
    as probabilities, and one log per entry gives log L', where the joint form takes
    three log-sum-exps over (n, 1 + C). A probability L_c that underflowed costs nothing
    while the rest of the mix, ``w move dest_c + (1 − w) H_c``, is far above it; the rare
    rows where it is not (``move`` zero, nothing restocked) are mixed in logs.

    With ``with_logs=False`` the last day's log L' is not computed: the ``log_where``
    returned is the day before's, every other factor is advanced.
    """
    with np.errstate(divide="ignore"):
        l_ro, l_keep = np.log(params.run_out), np.log1p(-params.run_out)
        l_rs, l_stay_gone = np.log(params.restock), np.log1p(-params.restock)
        l_mv, l_stay = np.log(params.move), np.log1p(-params.move)
        log_dest = np.log(destination)
    log_gone, log_present, log_where, where = beliefs
    home_floor = home.where.min(axis=1)
    for day in range(days):
        back = log_gone + l_rs + home.log_mass  # log g restock m
        kept = log_present + l_keep  # log (1 − run_out) P
        gone = np.logaddexp(log_gone + l_stay_gone, log_present + l_ro)
        present = np.logaddexp(back, kept)
        with np.errstate(invalid="ignore"):
            log_w, log_w_back = kept - present, back - present  # w and 1 − w
        nowhere = ~np.isfinite(present)  # nothing present, nothing back: locations kept
        log_w[nowhere], log_w_back[nowhere] = 0.0, -np.inf
        w, w_back = np.exp(log_w), np.exp(log_w_back)
        mix = w_back[:, None] * home.where
        mix += np.multiply.outer(w * params.move, destination)
        in_logs = np.flatnonzero(
            w_back * home_floor + w * params.move * destination.min() < _SAFE_MIX
        )
        where = where * (w * (1.0 - params.move))[:, None]
        where += mix
        where /= where.sum(axis=1, keepdims=True)
        before = log_where
        if with_logs or day < days - 1:
            with np.errstate(divide="ignore"):  # only rows mixed in logs below can hold a 0
                log_where = np.log(where)
        if len(in_logs):
            moved = np.logaddexp(before[in_logs] + l_stay, l_mv + log_dest)
            mixed = np.logaddexp(
                log_w[in_logs, None] + moved, log_w_back[in_logs, None] + home.log_where[in_logs]
            )
            mixed -= _logsumexp(mixed, axis=1)[:, None]
            where[in_logs] = np.exp(mixed)
            if log_where is not before:
                log_where[in_logs] = mixed
        total = np.logaddexp(gone, present)
        log_gone, log_present = gone - total, present - total
    return _Beliefs(log_gone, log_present, log_where, where)


def _visit_gains(
    gone: FloatArray,
    here: FloatArray,
    present: FloatArray,
    f: FloatArray,
    p_detect: FloatArray,
    loss: Callable[[FloatArray], FloatArray],
    visits: int,
    decision: bool,
    t: float,
) -> FloatArray:
    """How much ``visits`` views of a context are expected to reduce each item's loss.

    ``gone``, ``here`` and ``present`` are P(gone), P(in the viewed context) and P(in
    some context); ``f`` and ``p_detect`` the false-detection rate and the detection
    rate in the viewed context. Any shapes that broadcast together (the result has the
    broadcast shape): (n, 1) per item and (n, C) per item and context, or (E,) for E
    pairs of them.

    A view detects the item with q = 1 − (1 − p_detect)(1 − f) where it is and with f in
    every other state, so k detections among the views have binomial chances Q_k and F_k:
    P(gone, k) = gone F_k and P(present, k) = (present − here) F_k + here Q_k, taken as
    present F_k + here (Q_k − F_k): one product and one sum over items × contexts where
    the factors are per item.
    """
    before = loss(gone)
    miss = (1.0 - p_detect) * (1.0 - f)  # 1 − q
    q = 1.0 - miss
    # (1 − f)^m and (1 − q)^m for m = 0 … visits; f^k and q^k are carried along the loop.
    f_miss, q_miss = [np.ones_like(f)], [np.ones_like(q)]
    for _ in range(visits):
        f_miss.append(f_miss[-1] * (1.0 - f))
        q_miss.append(q_miss[-1] * miss)
    shape = np.broadcast_shapes(here.shape, present.shape, q.shape)
    after, rest = np.zeros(shape), np.empty(shape)
    f_pow, q_pow = np.ones_like(f), np.ones_like(q)
    for k in range(visits + 1):
        if k:
            f_pow = f_pow * f
            q_pow = q_pow * q
        binom = float(math.comb(visits, k))
        f_k = binom * f_pow * f_miss[visits - k]
        q_k = binom * q_pow * q_miss[visits - k]
        gone_k = gone * f_k  # P(gone, k detections)
        if decision:
            # P(k) · risk(P(gone | k)) = min((1 − t) P(gone, k), t P(present, k)); t goes
            # into the factors, which are per item where p_detect is.
            np.multiply(here, t * (q_k - f_k), out=rest)
            rest += t * f_k * present
            np.minimum(rest, (1.0 - t) * gone_k, out=rest)
            after += rest
        else:
            np.multiply(here, q_k - f_k, out=rest)
            rest += f_k * present  # P(present, k)
            pk = rest + gone_k
            after += pk * loss(gone_k / np.where(pk > 0, pk, 1.0))
    gains: FloatArray = np.maximum(before - after, 0.0)
    return gains
