"""The probabilistic reasoner: P(gone) for every item, filtered visit by visit.

See :class:`ProbabilisticReasoner`; its model and the maths of each step are in
:mod:`ctxmem.reasoning.belief`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ctxmem._typing import BoolArray, FloatArray
from ctxmem._validation import check_int, must
from ctxmem.exceptions import NotFittedError, ValidationError
from ctxmem.predict import MissingItem, MissingReport
from ctxmem.reasoning.belief import (
    BeliefParams,
    _Beliefs,
    _entropy,
    _expected_presence,
    _factor,
    _factor_home,
    _joint,
    _shrunk,
    _shrunk_to,
    _transition,
    _visit_gains,
)
from ctxmem.reasoning.decision import best_f1_set, cost_set

if TYPE_CHECKING:
    from ctxmem.ltcm import LongTermMemory
    from ctxmem.stcm import Observation, ShortTermMemory

__all__ = ["HOME_TOLERANCE", "ProbabilisticReasoner"]

#: How far (total variation) an item's expected location may move when the LTCM learns
#: again for its belief to carry over; beyond it the item starts again from the prior.
HOME_TOLERANCE = 0.2

#: State a new binding keeps as it is: the day, the learned rates and their counts.
_CARRIED_AS_IS = (
    "day_",
    "_spare_day",
    "_run_out_counts",
    "_exposure",
    "_dynamics",
    "_move_counts",
    "_period_open",
    "_f1_record",
)


class ProbabilisticReasoner:
    """P(gone) for every item, filtered visit by visit (``docs/reasoner.md``).

    Each item is in one of ``1 + C`` states: gone, or in one of the ``C``
    patrolled contexts. The belief over them starts from the LTCM (where the
    clusters hold the item) and is updated exactly, by Bayes' rule, after every
    view with the likelihoods of :func:`observation_log_likelihood`; between days
    :func:`day_transition` lets items run out, come back and move. Where an item
    is expected is therefore itself a belief that follows the detections: an item
    seen in the dining area is looked for there, and its absence from the kitchen
    stops counting against it.

    Detection and false-detection rates are estimated from the taught views
    (Beta priors of :class:`BeliefParams` for few views) and, with
    ``params.learn_rates``, refined from the patrol views at the end of each day,
    unless overridden.
    Beliefs are kept as normalised log-probabilities, P(gone), P(present) and where
    an item is if present apart (:attr:`log_belief_` joins them): years of visits
    neither underflow nor drift, and a view costs O(n) logs and exps.

    Parameters
    ----------
    params : BeliefParams, optional
    """

    name = "probabilistic"

    _beliefs: _Beliefs
    _context_index: dict[str, int]
    _last_seen: dict[int, tuple[int, str]]  # item -> (day, context) it was last detected

    def __init__(self, params: BeliefParams | None = None) -> None:
        if params is not None and not isinstance(params, BeliefParams):
            raise ValidationError(
                must("params", "ProbabilisticReasoner", "a BeliefParams or None", params)
            )
        self.params = params if params is not None else BeliefParams()
        self._ltcm: LongTermMemory | None = None

    # -- learning the model from the LTCM ---------------------------------------------------
    def bind(self, ltcm: LongTermMemory) -> None:
        """Estimate locations and detection rates from what ``ltcm`` learned and was taught.

        Bound again (a view taught after learning, a place forgotten or renamed), it
        keeps what it learned wherever that still holds: an item still taught, whose
        expected location moved by at most :data:`HOME_TOLERANCE` (total variation),
        keeps its belief, its evidence count and where it was last seen; the perception
        counts of items and places that still exist, the learned rates and the day
        carry over too. Only a new item, or one whose home moved, starts from the prior.
        """
        ltcm.check_learned("ProbabilisticReasoner.bind")
        before = self._carried()
        pr = self.params
        centroids, lambdas, cluster_ctx = ltcm.patrolled_model()
        contexts = tuple(dict.fromkeys(ltcm.patrolled_contexts))
        d = centroids.shape[1]
        views = [ltcm.examples(c)[:, :d] for c in contexts]
        there = _expected_presence(views, contexts, centroids, lambdas, cluster_ctx)
        tracked = there.max(axis=1) > 0
        there = there / np.where(tracked, there.max(axis=1), 1.0)[:, None]  # 1 where it is most
        home = (1 - pr.location_floor) * there / np.where(tracked, there.sum(axis=1), 1.0)[
            :, None
        ] + pr.location_floor / len(contexts)

        n_views = np.array([len(v) for v in views], dtype=np.float64)
        k_det = np.stack([(v > 0).sum(axis=0) for v in views], axis=1).astype(np.float64)
        self._taught = (k_det, np.broadcast_to(n_views, k_det.shape).copy(), there)
        # What _rates needs of the taught views, per item: the (few) contexts it lives in
        # and its detections and views weighted by how much each context holds it.
        self._lives_in = np.nonzero(there >= 0.5)
        self._taught_own = ((there * k_det).sum(axis=1), (there * self._taught[1]).sum(axis=1))
        self._online = np.zeros((2, *k_det.shape))  # soft counts of detections, views
        self._online_false = np.zeros((2, d))  # soft counts of detections, views, away
        self._moved_to = np.ones(len(contexts))  # pseudo-counts of move destinations
        p_ctx, p_false, p_item = self._rates()

        # Storage: an item taught there (seen in at least half as many views as it is
        # detected where it lives) is believed to have a spare there.
        storage = ltcm.storage_contexts
        stored = np.zeros((d, len(storage)), dtype=bool)
        for k, ctx in enumerate(storage):
            x = ltcm.examples(ctx)[:, :d]
            stored[:, k] = (x > 0).mean(axis=0) >= 0.5 * p_item if len(x) else False
        self.storage_contexts_: tuple[str, ...] = storage
        self.spare_prior_: FloatArray = np.where(stored, pr.spare_prior, 0.02)

        self._ltcm = ltcm
        self.contexts_: tuple[str, ...] = contexts
        self.labels_: tuple[str, ...] = ltcm.vocabulary.labels[:d]
        self._label_array = np.array(self.labels_, dtype=str)  # to rank reports by
        self.tracked_: BoolArray = tracked
        # The same entries among the tracked items (every item that lives somewhere is one).
        self._lives_in_tracked = (np.cumsum(tracked)[self._lives_in[0]] - 1, self._lives_in[1])
        self.home_: FloatArray = home
        self.p_detect_: FloatArray = p_ctx
        self.p_false_: FloatArray = p_false
        self.p_item_: FloatArray = p_item
        self._day_views: list[tuple[int, BoolArray]] = []  # nothing from an earlier binding
        # Expected run-outs and item-days present of the shopping periods before this one.
        self._run_out_counts = np.zeros(2)
        self._exposure = np.zeros(2)  # item-days present and gone in this period
        self._dynamics = pr  # the params the day's transition uses (run_out, move learned)
        self._move_counts = np.zeros(2)  # expected moves, item-days present
        self._day_start: tuple[FloatArray, FloatArray] | None = None
        self._period_open = False  # no shopping period of this binding to count yet
        self._f1_record = (0.0, 0.0)  # the reports' expected tp and 2 tp + fp + fn so far
        self.reset()
        if before is not None:
            self._carry_over(before)

    def rename_context(self, old: str, new: str) -> None:
        """Call context ``old`` ``new`` in what the reasoner holds, so that the next
        :meth:`bind` carries its beliefs over to the renamed place."""
        if self._ltcm is None:
            return
        self.contexts_ = tuple(new if c == old else c for c in self.contexts_)
        self.storage_contexts_ = tuple(new if c == old else c for c in self.storage_contexts_)
        self._context_index = {c: i for i, c in enumerate(self.contexts_)}
        self._last_seen = {
            i: (day, new if c == old else c) for i, (day, c) in self._last_seen.items()
        }

    def _carried(self) -> dict[str, Any] | None:
        """What a new binding carries over (``None`` before the first binding)."""
        if self._ltcm is None:
            return None
        held = {name: getattr(self, name) for name in _CARRIED_AS_IS}
        return {
            **held,
            "labels_": self.labels_,
            "contexts_": self.contexts_,
            "storage_contexts_": self.storage_contexts_,
            "home_": self.home_,
            "tracked_": self.tracked_,
            "beliefs": self._beliefs,
            "informative": self._informative,
            "last_seen": self._last_seen,
            "spares": self.spare_log_odds_,
            "online": self._online,
            "online_false": self._online_false,
            "moved_to": self._moved_to,
            "day_views": self._day_views,
        }

    def _carry_over(self, old: dict[str, Any]) -> None:
        """Apply :meth:`_carried` of the previous binding to this fresh one (see :meth:`bind`)."""
        old_label = {label: j for j, label in enumerate(old["labels_"])}
        old_ctx = {c: k for k, c in enumerate(old["contexts_"])}
        items = [
            (i, old_label[label]) for i, label in enumerate(self.labels_) if label in old_label
        ]
        ctx = [(c, old_ctx[name]) for c, name in enumerate(self.contexts_) if name in old_ctx]
        new_i = np.array([i for i, _ in items], dtype=np.intp)
        old_i = np.array([j for _, j in items], dtype=np.intp)
        new_c = np.array([c for c, _ in ctx], dtype=np.intp)
        old_c = np.array([k for _, k in ctx], dtype=np.intp)
        fresh_c = np.setdiff1d(np.arange(len(self.contexts_)), new_c)

        # perception: the counts of items and places that still exist, and the learned rates
        for name in _CARRIED_AS_IS:
            setattr(self, name, old[name])
        if len(new_c):
            self._online[:, new_i[:, None], new_c] = old["online"][:, old_i[:, None], old_c]
            self._moved_to[new_c] = old["moved_to"][old_c]
        self._online_false[:, new_i] = old["online_false"][:, old_i]
        self.p_detect_, self.p_false_, self.p_item_ = self._rates()
        now_at = {k: c for c, k in ctx}  # an old context's index in this binding
        self._day_views = [
            (now_at[k], _moved_rows(detected, old_i, new_i, len(self.labels_)))
            for k, detected in old["day_views"]
            if k in now_at
        ]

        # beliefs: items whose expected location held
        home = np.zeros((len(items), len(self.contexts_)))
        home[:, new_c] = old["home_"][old_i[:, None], old_c]
        mass = home.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            shift = 0.5 * np.abs(home / mass[:, None] - self._home.where[new_i]).sum(axis=1)
        keep = (
            (mass > 0) & (shift <= HOME_TOLERANCE) & self.tracked_[new_i] & old["tracked_"][old_i]
        )
        new_i, old_i = new_i[keep], old_i[keep]
        if not len(new_i):
            return
        was: _Beliefs = old["beliefs"]
        fresh: _Beliefs = self._beliefs
        log_gone, log_present = fresh.log_gone.copy(), fresh.log_present.copy()
        where = fresh.where.copy()
        log_gone[new_i], log_present[new_i] = was.log_gone[old_i], was.log_present[old_i]
        if len(old_c) == len(old["contexts_"]) and not len(fresh_c):  # the same places
            where[new_i[:, None], new_c] = was.where[old_i[:, None], old_c]
            log_where = fresh.log_where.copy()
            log_where[new_i[:, None], new_c] = was.log_where[old_i[:, None], old_c]
        else:  # where it was believed, on the places kept; the new places as the LTCM says
            held = was.where[old_i[:, None], old_c]
            held_sum = held.sum(axis=1)
            ok = held_sum > 0
            rows = new_i[ok]
            unseen = self._home.where[rows[:, None], fresh_c].sum(axis=1)
            where[rows[:, None], new_c] = (1.0 - unseen)[:, None] * held[ok] / held_sum[ok, None]
            with np.errstate(divide="ignore"):
                log_where = np.log(where)
        self._beliefs = _Beliefs(log_gone, log_present, log_where, where)
        self._informative[new_i] = old["informative"][old_i]
        kept_items = dict(zip(old_i.tolist(), new_i.tolist(), strict=True))
        self._last_seen = {
            kept_items[j]: (day, c)
            for j, (day, c) in old["last_seen"].items()
            if j in kept_items and c in self._context_index
        }
        old_storage = {c: k for k, c in enumerate(old["storage_contexts_"])}
        for s_new, name in enumerate(self.storage_contexts_):
            if name in old_storage:
                self.spare_log_odds_[new_i, s_new] = old["spares"][old_i, old_storage[name]]

    def _rates(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Detection rates (d, C), false-detection rates (d,) and item rates (d,).

        From the taught views (k detections in n views of each context, weighted by
        how much the context holds the item: its own contexts tell the detection
        rate, the others the false-detection rate) plus, with ``learn_rates``, the
        patrol views' soft counts (see :meth:`_learn_from_day`). Perception's
        reliability is mostly shared, so per-item rates shrink toward the pooled rate
        and per-context rates toward the item's.
        """
        pr = self.params
        k_det, n_views, there = self._taught
        on_k, on_n = self._online
        k_own = self._taught_own[0] + on_k.sum(axis=1)  # (d,)
        n_own = self._taught_own[1] + on_n.sum(axis=1)
        p_all = _shrunk(np.sum(k_own), np.sum(n_own), *pr.detection_prior)
        p_item = _shrunk_to(k_own, n_own, p_all, strength=pr.item_pooling)
        # In a context it lives in (there >= 0.5) an item's rate is shrunk toward the
        # item's; in every other context it is the item's.
        lives_in = self._lives_in
        p_home = _shrunk_to(
            k_det[lives_in] + on_k[lives_in],
            n_views[lives_in] + on_n[lives_in],
            p_item[lives_in[0]],
            strength=pr.context_pooling,
        )
        # The false-detection rates: detections where the item is not, from the taught views
        # (summed once a binding) and the patrol views' soft counts.
        cached = getattr(self, "_taught_false", None)
        if cached is None or cached[0] is not self._taught:
            other = 1.0 - there
            cached = (self._taught, (other * k_det).sum(axis=1), (other * n_views).sum(axis=1))
            self._taught_false = cached
        k_off = cached[1] + self._online_false[0]
        n_off = cached[2] + self._online_false[1]
        f_all = _shrunk(np.sum(k_off), np.sum(n_off), *pr.false_detection_prior)
        p_false = _shrunk_to(k_off, n_off, f_all, strength=pr.false_pooling)
        if pr.false_detection_rate is not None:
            p_false = np.full_like(p_false, pr.false_detection_rate)
        p_false = np.clip(p_false, 1e-4, 0.5)
        if pr.detection_rate is not None:
            p_home = np.full_like(p_home, pr.detection_rate)
            p_item = np.full_like(p_item, pr.detection_rate)
        low = np.minimum(p_false + 1e-3, 0.999)
        p_ctx = np.empty_like(there)
        p_ctx[:] = np.clip(p_item, low, 0.999)[:, None]
        p_ctx[lives_in] = np.clip(p_home, low[lives_in[0]], 0.999)
        p_item = np.clip(p_item, p_false + 1e-3, 0.999)
        return p_ctx, p_false, p_item

    def reset(self) -> None:
        """Back to the prior: every item present (P = prior_missing) where it is expected.

        What the views taught about perception (``learn_rates``) is kept.
        """
        if self._ltcm is None:
            return
        if self.params.learn_rates and getattr(self, "_day_views", None):
            self._learn_from_day()  # the last day before shopping teaches too
        pr = self.params
        if self._period_open and pr.learn_run_out:
            self._run_out_counts += (self._period_run_outs(), self._exposure[0])
        self._exposure = np.zeros(2)
        self._period_open = True
        self._day_start = None
        self._home = _factor_home(np.log(self.home_))
        # Looked up by every view: an item's home contexts hold it at least half as much
        # as its most likely one.
        self._home_half_top: FloatArray = 0.5 * self.home_.max(axis=1)
        self._least_home = np.argmin(self.home_, axis=1)  # where its rate is the common one
        self._context_index = {c: i for i, c in enumerate(self.contexts_)}
        self._beliefs = _Beliefs(  # the locations are updated in place by observe
            np.full(len(self.labels_), np.log(pr.prior_missing)),
            np.log1p(-pr.prior_missing) + self._home.log_mass,
            self._home.log_where.copy(),
            self._home.where.copy(),
        )
        self.day_: int | None = None
        self._day_views = []
        self.spare_log_odds_: FloatArray = np.log(self.spare_prior_) - np.log1p(-self.spare_prior_)
        self._spare_day: int | None = None  # the day the spare beliefs stand at
        self._last_seen = {}
        self._informative: np.ndarray = np.zeros(len(self.labels_), dtype=np.int64)

    @property
    def log_belief_(self) -> FloatArray:
        """Log-beliefs (n_items, 1 + C): column 0 "gone", column 1 + c "in context c".

        A new array at each reading, joined from the factors the reasoner keeps;
        assigning one replaces the beliefs.
        """
        return _joint(self._beliefs)

    @log_belief_.setter
    def log_belief_(self, value: FloatArray) -> None:
        self._beliefs = _factor(np.array(value, dtype=np.float64))

    # -- evidence -------------------------------------------------------------------------
    def _require_bound(self, caller: str) -> None:
        if self._ltcm is None:
            raise NotFittedError(f"{caller} needs bind(ltcm) after learning first.")

    def _period_run_outs(self) -> float:
        """Expected number of run-outs among the tracked items since the last reset.

        P(gone) grew from ``prior_missing`` by the run-outs less the items restocked,
        and ``restock`` × the item-days gone is the expected number restocked.
        """
        p0 = self.params.prior_missing
        gone = np.exp(self._beliefs.log_gone[self.tracked_])
        restocked = self._dynamics.restock * self._exposure[1]
        return max(float(np.sum(gone - p0)) + restocked, 0.0)

    def _count_exposure(self) -> FloatArray:
        """Count the next day's item-days present and gone, at the beliefs before it.

        Returns P(present) of every item, as it was counted.
        """
        tracked = self.tracked_
        present: FloatArray = np.exp(self._beliefs.log_present)
        self._exposure += (
            float(np.sum(present[tracked])),
            float(np.sum(np.exp(self._beliefs.log_gone[tracked]))),
        )
        return present

    def _learn_run_out(self) -> None:
        """Re-estimate ``run_out`` from the expected run-outs (``BeliefParams.learn_run_out``).

        Called after each day's transition, whose item-days :meth:`_count_exposure`
        counted. An item without evidence follows the prior's dynamics, which add
        ``run_out`` × its item-days present to the run-outs: it leaves the estimate
        where it is.
        """
        pr = self.params
        events = self._run_out_counts[0] + self._period_run_outs()
        exposure = self._run_out_counts[1] + self._exposure[0]
        rate = _shrunk_to(events, exposure, pr.run_out, strength=pr.run_out_pooling)
        self._dynamics = replace(self._dynamics, run_out=float(np.clip(rate, 0.0, 0.999)))

    def _count_moves(self) -> None:
        """The expected moves of the night before the day that just ended, given its views.

        With P the item's P(present) before the night, b the predicted P(in c) at the
        day's start and b' the posterior at its end, the day's views weigh each state by
        L ∝ b' / b, and P(moved | all so far) = (1 − run_out) move P Σ_c dest_c b'_c / b_c.
        An item not viewed keeps b' = b: it adds exactly ``move`` × its item-days present.
        """
        if self._day_start is None:
            return
        before, predicted = self._day_start
        tracked = self.tracked_
        posterior = np.exp(self._beliefs.log_present[:, None] + self._beliefs.log_where)
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = np.where(predicted > 0, posterior / predicted, 0.0)
        kept = (1.0 - self._dynamics.run_out) * before
        moves = self._dynamics.move * kept * (weight @ self._destination())
        self._move_counts += (float(np.sum(moves[tracked])), float(np.sum(kept[tracked])))
        pr = self.params
        rate = _shrunk_to(
            self._move_counts[0], self._move_counts[1], pr.move, strength=pr.move_pooling
        )
        self._dynamics = replace(self._dynamics, move=float(np.clip(rate, 0.0, 0.999)))

    def _advance(self, day: int) -> None:
        if self.day_ is not None and day > self.day_:
            if self.params.learn_rates and self._day_views:
                self._learn_from_day()
            pr = self.params
            if pr.learn_run_out or pr.learn_move_rate:  # a day at a time: each day counted
                for step in range(day - self.day_):
                    if pr.learn_move_rate and step == 0:
                        self._count_moves()  # the day that ended held the views
                    before = self._count_exposure()
                    self._beliefs = _transition(
                        self._beliefs, 1, self._dynamics, self._home, self._destination()
                    )
                    if pr.learn_run_out:
                        self._learn_run_out()
                if pr.learn_move_rate:
                    start = np.exp(self._beliefs.log_present[:, None] + self._beliefs.log_where)
                    self._day_start = (before, start)
            else:
                self._beliefs = _transition(
                    self._beliefs, day - self.day_, self._dynamics, self._home, self._destination()
                )
        if self.day_ is None or day > self.day_:
            if self.day_ is None:  # the first day after a reset: the spare prior's day
                self._spare_day = day
            self.day_ = day

    def _destination(self) -> FloatArray:
        """Where moved items go, shape (C,): uniform at first, then where items turned up
        away from home."""
        if not self.params.learn_moves:
            return np.full(len(self.contexts_), 1.0 / len(self.contexts_))
        out: FloatArray = self._moved_to / self._moved_to.sum()
        return out

    def _log_dest(self) -> FloatArray:
        """The log of :meth:`_destination`."""
        out: FloatArray = np.log(self._destination())
        return out

    def _learn_from_day(self) -> None:
        """What the day's views taught about perception (the M-step of an online EM).

        Each view counts toward the detection rate of an item in the viewed context
        with the weight P(the item was there | everything seen up to the end of the
        day). The end-of-day belief, not the belief before each view: an item that
        ran out is then no longer taken for present, and its misses do not drag the
        detection rate down. Being computed once per day, it does not depend on the
        order of the day's views.
        """
        _, log_present, log_where, _ = self._beliefs
        here_in: dict[int, FloatArray] = {}  # P(in context c) of the viewed contexts, (n,)
        for c, detected in self._day_views:
            if c not in here_in:
                here_in[c] = np.exp(log_present + log_where[:, c])
            here = here_in[c]
            self._online[0, :, c] += here * detected
            self._online[1, :, c] += here
            if self.params.learn_false_rates:
                # where it is not: what a detection there says about false detections
                self._online_false[0] += (1.0 - here) * detected
                self._online_false[1] += 1.0 - here
            # where moved items turn up: detections away from home, weighed by belief
            away = self.home_[:, c] < self._home_half_top  # not a home context
            self._moved_to[c] += float(np.sum((here * detected * away)[self.tracked_]))
        self._day_views = []
        self.p_detect_, self.p_false_, self.p_item_ = self._rates()

    def observe(self, observation: Observation) -> None:
        """Bayes' rule for one patrol view. Views of unknown contexts (storage) are skipped."""
        self._require_bound("ProbabilisticReasoner.observe")
        if observation.context not in self.contexts_:
            return
        if self.day_ is not None and observation.day < self.day_:
            raise ValidationError(
                must(
                    "observation",
                    "ProbabilisticReasoner.observe",
                    f"from day {self.day_} or later",
                    observation.day,
                )
            )
        n = len(self.labels_)
        lv = observation.lv[:n]
        detected = np.zeros(n, dtype=bool)
        detected[: lv.shape[0]] = lv > 0
        self._advance(observation.day)
        c = self._context_index[observation.context]
        log_gone, log_present, log_where, where = self._beliefs
        # Informative: the LTCM expects the item here, or the detections say it may be here.
        here = where[:, c].copy()  # P(in c | present)
        expected_here = (self.home_[:, c] >= self._home_half_top) | (here >= 0.2)
        if self.params.learn_rates:
            self._day_views.append((c, detected))
        # Bayes' rule with observation_log_likelihood: every state but "in c" gives the view
        # the same likelihood, which cancels; "in c" gives it `ratio` times that. Detected,
        # ratio = q / f with q = 1 − (1 − p_d)(1 − f), that is 1 + p_d (1 − f) / f; missed,
        # ratio = (1 − q) / (1 − f) = 1 − p_d. The locations given presence are weighted
        # and divided by their sum, grow = others + here ratio, with `others` the other
        # contexts' share summed as it is (1 − here would lose it where here is near 1);
        # P(present) is multiplied by grow against P(gone).
        p_d, f = self.p_detect_[:, c], self.p_false_
        ratio_less_one = np.where(detected, p_d * (1.0 - f) / f, -p_d)
        ratio = 1.0 + ratio_less_one
        others = where[:, :c].sum(axis=1) + where[:, c + 1 :].sum(axis=1)
        grow = others + here * ratio
        log_grow = np.log(grow)
        log_where -= log_grow[:, None]
        log_where[:, c] += np.log1p(ratio_less_one)
        where *= (1.0 / grow)[:, None]
        where[:, c] = here * ratio / grow
        log_present = log_present + log_grow - np.log(others + here)
        total = np.logaddexp(log_gone, log_present)
        self._beliefs = _Beliefs(log_gone - total, log_present - total, log_where, where)
        self._informative = np.where(detected, 0, self._informative + expected_here)
        for j in np.flatnonzero(detected):
            self._last_seen[int(j)] = (observation.day, observation.context)

    def end_day(self, day: int) -> None:
        """Mark the day; the transition to the next day is applied when it starts."""
        self._require_bound("ProbabilisticReasoner.end_day")
        self._advance(check_int(day, "day", "ProbabilisticReasoner.end_day", low=0))

    # -- beliefs --------------------------------------------------------------------------
    def missing_probabilities(self) -> dict[str, float]:
        """P(gone from the patrolled contexts) of every tracked item."""
        self._require_bound("ProbabilisticReasoner.missing_probabilities")
        p = np.exp(self._beliefs.log_gone)
        return {self.labels_[j]: float(p[j]) for j in np.flatnonzero(self.tracked_)}

    def location_probabilities(self) -> FloatArray:
        """P(in context c | present), shape (n_items, C), columns in ``contexts_`` order."""
        self._require_bound("ProbabilisticReasoner.location_probabilities")
        loc: FloatArray = np.exp(self._beliefs.log_where)
        return loc

    def beliefs_on(self, day: int) -> FloatArray:
        """The log-beliefs (n, 1 + C) as they stand at the start of ``day`` (no state change)."""
        self._require_bound("ProbabilisticReasoner.beliefs_on")
        check_int(day, "day", "ProbabilisticReasoner.beliefs_on", low=0)
        if self.day_ is not None and day > self.day_:
            beliefs = _transition(
                self._beliefs, day - self.day_, self._dynamics, self._home, self._destination()
            )
            return _joint(beliefs)
        return self.log_belief_

    def _probabilities_on(self, day: int) -> FloatArray:
        """The beliefs of :meth:`beliefs_on` as probabilities, exp'ed factor by factor."""
        self._require_bound("ProbabilisticReasoner.beliefs_on")
        check_int(day, "day", "ProbabilisticReasoner.beliefs_on", low=0)
        beliefs = self._beliefs
        if self.day_ is not None and day > self.day_:
            beliefs = _transition(
                beliefs,
                day - self.day_,
                self._dynamics,
                self._home,
                self._destination(),
                with_logs=False,
            )
        log_gone, log_present, _, where = beliefs
        out = np.empty((len(log_gone), 1 + where.shape[1]))
        out[:, 0] = np.exp(log_gone)
        np.multiply(where, np.exp(log_present)[:, None], out=out[:, 1:])
        return out

    def visit_values(
        self, day: int, *, decision: bool = False, visits: int = 1
    ) -> dict[str, float]:
        """What ``visits`` more views of each patrolled context on ``day`` are expected to tell.

        Parameters
        ----------
        day : int
        decision : bool, default False
            ``False``: expected information about "gone or not", summed over items
            (bits). ``True``: expected reduction of the risk of the report's decision
            at :meth:`decision_threshold`, ``min((1 − t) P, t (1 − P))`` per item — it counts
            only views that can flip a decision, so it favours the items closest to the
            threshold, as the last visits before a report should.
        visits : int, default 1
            Look ahead over this many views of the same context (the number of
            detections among them is binomial in every state). One view rarely flips
            a decision; the day's remaining visits together may.

        Returns
        -------
        dict
            Context -> value, in ``contexts_`` order.
        """
        check_int(visits, "visits", "ProbabilisticReasoner.visit_values", low=1)
        b, loss = self._visit_setup(day, decision)
        values = self._visit_values_all(b, loss, visits, decision)
        return {ctx: float(values[c]) for c, ctx in enumerate(self.contexts_)}

    def best_visit(self, day: int, *, decision: bool = False, visits: int = 1) -> str:
        """The patrolled context of the highest :meth:`visit_values` (the earliest on a tie).

        Same arguments as :meth:`visit_values`. Values within rounding of the highest
        are ties: where no visit is worth anything, or two contexts are worth the same,
        rounding alone would otherwise order them, and a change of an ulp in the beliefs
        would change the choice.
        """
        check_int(visits, "visits", "ProbabilisticReasoner.best_visit", low=1)
        b, loss = self._visit_setup(day, decision)
        values = self._visit_values_all(b, loss, visits, decision)
        # The values err by a few ulp per term: (1 + C) states, visits + 1 counts, n items,
        # losses at most 1 (bits or risk). Within twice that of the highest, it is a tie.
        n, n_states = b.shape
        tolerance = 8.0 * (n_states + 20) * (visits + 1) * max(n, 1) * np.finfo(float).eps
        best = np.flatnonzero(values >= values.max() - 2.0 * tolerance)[0]
        return self.contexts_[int(best)]

    def _visit_setup(
        self, day: int, decision: bool
    ) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
        """The tracked items' beliefs at the start of ``day`` (n, 1 + C) and the loss."""
        b = self._probabilities_on(day)[self.tracked_]  # (n, S)
        t = self.decision_threshold()

        def loss(p: FloatArray) -> FloatArray:
            if decision:
                out: FloatArray = np.minimum((1 - t) * p, t * (1 - p))
                return out
            return _entropy(p)

        return b, loss

    def _visit_values_all(
        self,
        b: FloatArray,
        loss: Callable[[FloatArray], FloatArray],
        visits: int,
        decision: bool,
    ) -> FloatArray:
        """The value of ``visits`` views of each context, shape (C,), all at once.

        A view of context c detects an item with q_c where it is (state 1 + c) and with
        f in every other state (gone or elsewhere), so P(k detections | state) takes two
        values per context and P(k) = (1 − b_c) F_k + b_c Q_ck: O(n C K) for all C
        contexts, not O(n C² K) as one (n, 1 + C, K) block per context.

        An item's detection rate is the same in every context but the few it lives in
        (see ``_rates``): every context is first valued with that common rate, the
        chances of k detections computed per item rather than per item and context, and
        the pairs of a rate of their own are then valued again, the difference added.
        """
        t = self.decision_threshold()
        pf = self.p_false_[self.tracked_]
        pd = self.p_detect_[self.tracked_]
        n, n_ctx = pd.shape
        common = pd[np.arange(n), self._least_home[self.tracked_]]
        differs = pd != common[:, None]
        # As _rates sets them, the rates of their own are among the contexts items live in.
        own_rows, own_cols = self._lives_in_tracked
        at_home = differs[own_rows, own_cols]
        if np.count_nonzero(differs) == np.count_nonzero(at_home):
            own_rows, own_cols = own_rows[at_home], own_cols[at_home]
        else:
            own_rows, own_cols = np.nonzero(differs)
        if len(own_rows) > pd.size // 4:  # rates set otherwise: no common rate to use
            common, own_rows = pd, own_rows[:0]
        else:
            common = common[:, None]
        present = b[:, 1:].sum(axis=1)
        # Blocks of items, so that the temporaries stay within a few MB.
        step = max(1, 131_072 // max(1, n_ctx))
        values: FloatArray = np.zeros(n_ctx)
        for i in range(0, n, step):
            rows = slice(i, i + step)
            gains = _visit_gains(
                b[rows, :1],
                b[rows, 1:],
                present[rows, None],
                pf[rows, None],
                common[rows],
                loss,
                visits,
                decision,
                t,
            )
            values += gains.sum(axis=0)
        if len(own_rows):
            pair = (b[own_rows, 0], b[own_rows, 1 + own_cols], present[own_rows], pf[own_rows])
            own = _visit_gains(*pair, pd[own_rows, own_cols], loss, visits, decision, t)
            shared = _visit_gains(*pair, common[own_rows, 0], loss, visits, decision, t)
            values += np.bincount(own_cols, weights=own - shared, minlength=n_ctx)
        return values

    def spares(self, views: Mapping[str, FloatArray], items: Sequence[str]) -> dict[str, str]:
        """Which of ``items`` have a spare in storage, from one view of each storage context.

        Each view updates, by Bayes' rule, the belief that a spare is there (prior
        ``params.spare_prior`` for items taught there); the beliefs accumulate over the
        reports until :meth:`reset`, and between looks a spare is used up with
        ``params.spare_run_out`` a day. One missed detection of a taught spare therefore
        does not send the user shopping for what is in the cupboard; a few do, and
        fewer the longer ago the spare was last seen.
        """
        self._require_bound("ProbabilisticReasoner.spares")
        n = len(self.labels_)
        p, f = self.p_item_, self.p_false_
        if self.day_ is not None and self._spare_day is not None and self.day_ > self._spare_day:
            # P(spare) p decays to p (1 − spare_run_out)^days, in log-odds.
            lo = self.spare_log_odds_
            with np.errstate(divide="ignore"):
                log_p = -np.logaddexp(0.0, -lo) + (self.day_ - self._spare_day) * np.log1p(
                    -self.params.spare_run_out
                )
                self.spare_log_odds_ = log_p - np.log(-np.expm1(log_p))
        if self.day_ is not None:
            self._spare_day = self.day_
        for k, ctx in enumerate(self.storage_contexts_):
            if ctx not in views:
                continue
            lv = np.asarray(views[ctx], dtype=np.float64)[:n]
            seen = np.zeros(n, dtype=bool)
            seen[: lv.shape[0]] = lv > 0
            self.spare_log_odds_[:, k] += np.where(
                seen, np.log(p) - np.log(f), np.log1p(-p) - np.log1p(-f)
            )
        found: dict[str, str] = {}
        index = {name: j for j, name in enumerate(self.labels_)}
        for name in items:
            j = index.get(name)
            if j is None or not self.storage_contexts_:
                continue
            k = int(np.argmax(self.spare_log_odds_[j]))
            if self.spare_log_odds_[j, k] >= 0.0:
                found[name] = self.storage_contexts_[k]
        return found

    def _chosen(self, p_gone: FloatArray) -> Any:
        """The tracked items a report names, by ``params.decision``."""
        pr = self.params
        tracked = np.flatnonzero(self.tracked_)
        p = p_gone[tracked]
        if pr.decision == "expected-f1":
            keep = best_f1_set(p)
        elif pr.decision == "pooled-f1":
            keep = best_f1_set(p, past_tp=self._f1_record[0], past_total=self._f1_record[1])
        elif pr.decision == "cost":
            keep = cost_set(p, pr.false_alarm_cost, pr.miss_cost)
        else:
            keep = p >= pr.threshold
        return tracked[keep]

    def decision_threshold(self) -> float:
        """The P(gone) at which ``params.decision`` reports an item, as the patrol aims at it.

        ``threshold`` for the threshold rule, ``false_alarm_cost / (false_alarm_cost +
        miss_cost)`` for the cost rule, and for the F1 rules half the expected F1 of
        the reports since :meth:`bind` (``threshold`` before the first report).
        """
        pr = self.params
        if pr.decision == "cost":
            return pr.false_alarm_cost / (pr.false_alarm_cost + pr.miss_cost)
        if pr.decision in ("expected-f1", "pooled-f1") and self._f1_record[1] > 0:
            tp, total = self._f1_record
            return float(np.clip(tp / total, 0.01, 0.99))  # (2 tp / total) / 2
        return pr.threshold

    def report(self, stcm: ShortTermMemory, day: int) -> MissingReport:
        """Items chosen by ``params.decision`` from their P(gone), with their explanations.

        The short-term memory is not read: the beliefs already hold every view.
        """
        self._require_bound("ProbabilisticReasoner.report")
        check_int(day, "day", "ProbabilisticReasoner.report", low=0)
        self._advance(day)
        log_gone, _, log_where, _ = self._beliefs
        p_gone = np.exp(log_gone)
        rows = self._chosen(p_gone)
        # The record of the F1 rules: expected true positives and 2 tp + fp + fn so far.
        tp, total = self._f1_record
        expected_gone = float(p_gone[self.tracked_].sum())
        self._f1_record = (tp + float(p_gone[rows].sum()), total + len(rows) + expected_gone)
        # Strongest first; probabilities equal to 12 decimals, as rounding leaves items
        # that are alike, in name order.
        rows = rows[np.lexsort((self._label_array[rows], -np.round(p_gone[rows], 12)))]
        # Only the reported rows, each reduction once for all of them.
        believed = np.argmax(log_where[rows], axis=1) if len(rows) else np.zeros(0, np.int64)
        believed_p = np.exp(log_where[rows, believed])
        p_detect = self.p_detect_[rows].max(axis=1) if len(rows) else np.zeros(0)
        # The expected contexts of every reported item, in one pass: row r's are
        # names[ends[r - 1]:ends[r]].
        at, ctx = np.nonzero(self.home_[rows] >= self._home_half_top[rows, None])
        names = [self.contexts_[i] for i in ctx.tolist()]
        ends = np.cumsum(np.bincount(at, minlength=len(rows))).tolist()
        items = []
        start = 0
        for j, end, p, where, where_p, p_d, p_f, since in zip(
            rows.tolist(),
            ends,
            p_gone[rows].tolist(),
            believed.tolist(),
            believed_p.tolist(),
            p_detect.tolist(),
            self.p_false_[rows].tolist(),
            self._informative[rows].tolist(),
            strict=True,
        ):
            seen = self._last_seen.get(j)
            items.append(
                MissingItem(
                    self.labels_[j],
                    p,
                    probability=p,
                    explanation={
                        "last_seen": None if seen is None else {"day": seen[0], "context": seen[1]},
                        "expected_in": names[start:end],
                        "believed_in": {"context": self.contexts_[where], "probability": where_p},
                        "informative_visits_since": since,
                        "p_detect": p_d,
                        "p_false": p_f,
                    },
                )
            )
            start = end
        return MissingReport(day, self.name, tuple(items))


def _moved_rows(values: BoolArray, old_i: Any, new_i: Any, n: int) -> BoolArray:
    """``values`` of the old binding's items, at the new binding's rows (``False`` elsewhere)."""
    out = np.zeros(n, dtype=bool)
    out[new_i] = values[old_i]
    return out
