"""The sparse trainer of a SUSTAIN whose dimensions are all continuous.

This module owns :class:`ContinuousTrainer`, the working copy of a continuous-dimension
model's state while it learns one trial or many: buffers that grow by doubling, and
eq. 5 computed from the non-zero units of the stimulus and the clusters alone. It knows
the model only through :class:`TrainableModel`, the state it reads and writes back
(:class:`ctxmem.sustain.Sustain` is one).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final, Protocol

import numpy as np

from ctxmem._sustain_equations import (
    LearnResult,
    SustainParams,
    cluster_activations,
    competition_outputs,
    humble_targets,
    lambda_step,
    position_step,
    winning_cluster,
)
from ctxmem._typing import BoolArray, FloatArray, IntArray, Label

__all__ = ["ContinuousTrainer", "TrainableModel"]


class TrainableModel(Protocol):
    """The state of a SUSTAIN model that :class:`ContinuousTrainer` reads and writes back.

    Attributes
    ----------
    params : SustainParams
    _positions : FloatArray, shape (k, n_units)
        Cluster positions.
    _weights : FloatArray, shape (k, n_labels)
        Cluster-to-output weights.
    _lambdas : FloatArray, shape (n_dims,)
        The tunings.
    _labels : list
        Known labels, in output-unit order.
    _label_index : dict
        Label -> its output unit.
    _cluster_labels : list
        The label each cluster was recruited for (None: unsupervised).
    """

    params: SustainParams
    _positions: FloatArray
    _weights: FloatArray
    _lambdas: FloatArray
    _labels: list[Label]
    _label_index: dict[Label, int]
    _cluster_labels: list[Label | None]

    def _proba(self, outputs: FloatArray, labels: Sequence[Label]) -> dict[Label, float]:
        """Label -> probability of responding with it, for the winner's ``outputs``."""
        ...


#: Two activations closer than this may be ordered differently by the sparse sums than by
#: the dense ones (their difference is a few ulp, far below it): the winner among them is
#: then decided on activations recomputed exactly as the dense engine computes them.
_TIE_MARGIN: Final = 1e-9


class ContinuousTrainer:
    """Working copy of a continuous-dimension SUSTAIN's state while it learns.

    Positions and weights live in buffers that grow by doubling and are updated in
    place, so a trial costs what its stimulus and the clusters hold, not k × n_units.
    With ``sparse`` the activations (eq. 5) are computed from the non-zero units alone:
    where both the stimulus and cluster i are 0, μ_ij = 0 and dimension j adds exactly
    its attention to the numerator, so A_i = (T + Σ_{j∈S_i} α_j (e^{−λ_j μ_ij} − 1)) / T
    with T = Σ_j α_j and S_i the union of the two supports. ``sparse=False`` computes
    eq. 5 densely, as :func:`cluster_activations` does.
    """

    def __init__(self, model: TrainableModel, sparse: bool) -> None:
        self.model = model
        self.sparse = sparse
        pos = model._positions
        k, n = pos.shape
        self.k, self.n = k, n
        cap = max(8, 2 * k)
        self.pos = np.zeros((cap, n), dtype=np.float64)
        self.pos[:k] = pos
        self.n_lab = len(model._labels)
        self.w = np.zeros((cap, max(4, 2 * self.n_lab)), dtype=np.float64)
        self.w[:k, : self.n_lab] = model._weights
        self.lam = model._lambdas.copy()
        self.labels = list(model._labels)
        self.label_index = dict(model._label_index)
        self.cluster_labels = list(model._cluster_labels)
        # every (cluster, unit) whose position may be non-zero, each once
        self.held = np.zeros((cap, n), dtype=np.bool_)
        self.held[:k] = pos != 0.0
        rows, cols = np.nonzero(self.held[:k])
        self.nz_dim = cols.astype(np.int64)
        # held units in (cluster, unit) order, the order their sums run in: the same
        # sums whether the trainer was made once for learn_many or for each learn_one
        self.nz_flat = rows.astype(np.int64) * n + self.nz_dim  # cluster × n + unit, increasing
        self.nz_val = pos[self.held[:k]]  # the positions there

    # -- buffers ------------------------------------------------------------------------
    def _grow_rows(self) -> None:
        cap = 2 * self.pos.shape[0]
        for name in ("pos", "w", "held"):
            old = getattr(self, name)
            new = np.zeros((cap, old.shape[1]), dtype=old.dtype)
            new[: self.k] = old[: self.k]
            setattr(self, name, new)

    def _add_label(self, y: Label) -> None:
        if self.n_lab == self.w.shape[1]:
            new = np.zeros((self.w.shape[0], 2 * self.n_lab), dtype=np.float64)
            new[:, : self.n_lab] = self.w[:, : self.n_lab]
            self.w = new
        self.label_index[y] = self.n_lab
        self.labels.append(y)
        self.n_lab += 1

    def _hold(self, i: int, units: IntArray) -> None:
        """Add the units of cluster ``i`` not held yet, keeping the (cluster, unit) order."""
        fresh = units[~self.held[i, units]]
        if fresh.shape[0] == 0:
            return
        self.held[i, fresh] = True
        flat = i * self.n + fresh
        at = np.searchsorted(self.nz_flat, flat)
        self.nz_flat = np.insert(self.nz_flat, at, flat)
        self.nz_dim = np.insert(self.nz_dim, at, fresh)
        self.nz_val = np.insert(self.nz_val, at, self.pos[i, fresh])

    def _segments(self, k: int) -> IntArray:
        """Where each cluster's held units start in the (cluster, unit) order."""
        starts: IntArray = np.searchsorted(self.nz_flat, np.arange(k + 1) * self.n)
        return starts

    def _refresh(self, i: int) -> None:
        """Copy cluster ``i``'s moved position into its held values."""
        lo, hi = np.searchsorted(self.nz_flat, [i * self.n, (i + 1) * self.n])
        self.nz_val[lo:hi] = self.pos[i, self.nz_dim[lo:hi]]

    # -- eq. 5 --------------------------------------------------------------------------
    def _dense_rows(self, rows: Any, xf: FloatArray, known: BoolArray) -> FloatArray:
        """Eq. 5 for clusters ``rows`` exactly as the dense engine computes it."""
        mu = np.abs(xf - self.pos[rows])
        return cluster_activations(mu, self.lam, self.model.params.r, known)

    def _activations(self, xf: FloatArray, known: BoolArray, sx: IntArray) -> FloatArray:
        k = self.k
        if not self.sparse:
            return self._dense_rows(slice(0, k), xf, known)
        lam = self.lam
        lam_max = np.max(np.where(known, lam, 0.0))
        lam_max = lam_max if lam_max > 0.0 else 1.0
        att = np.where(known, (lam / lam_max) ** self.model.params.r, 0.0)
        total = att.sum()
        # α_j (e^{−λ_j x_j} − 1) on the stimulus's units: every cluster that is 0 there
        # adds it; a cluster that is not replaces it by its own term below
        e0 = np.zeros(self.n, dtype=np.float64)
        e0[sx] = att[sx] * np.expm1(-lam[sx] * xf[sx])
        base = e0[sx].sum()
        dm = self.nz_dim
        vals = np.empty(dm.shape[0] + 1, dtype=np.float64)
        vals[:-1] = att[dm] * np.expm1(-lam[dm] * np.abs(xf[dm] - self.nz_val))
        vals[:-1] -= e0[dm]
        vals[-1] = 0.0  # so that every start indexes vals, an empty last cluster included
        starts = self._segments(k)
        part = np.add.reduceat(vals, starts[:-1])
        part[starts[:-1] == starts[1:]] = 0.0  # clusters that hold no unit
        act: FloatArray = (total + (base + part)) / total
        # Near 0 the sums above cancel (T minus nearly T): a far cluster's activation can
        # come out a few ulp below 0, where A^β is NaN. There, as for near ties, the dense
        # sum decides.
        low = np.flatnonzero(act < _TIE_MARGIN)
        if low.shape[0]:
            act[low] = self._dense_rows(low, xf, known)
        return act

    def _winner(self, act: FloatArray, xf: FloatArray, known: BoolArray) -> int:
        win = int(winning_cluster(act))  # ties go to the earliest cluster
        if not self.sparse:
            return win
        near = np.flatnonzero(act >= act.max() - _TIE_MARGIN)
        if near.shape[0] > 1:
            act[near] = self._dense_rows(near, xf, known)
            win = int(winning_cluster(act))
        return win

    # -- one trial ------------------------------------------------------------------------
    @staticmethod
    def prepare(xa: FloatArray) -> tuple[FloatArray, IntArray]:
        """A stimulus with 0 for its NaN units, and its non-zero units."""
        xf = np.nan_to_num(xa, nan=0.0)
        return xf, np.flatnonzero(xf)

    def learn(
        self,
        xa: FloatArray,
        known: BoolArray,
        y: Label | None,
        proba: bool = True,
        prepared: tuple[FloatArray, IntArray] | None = None,
    ) -> LearnResult:
        """One trial, as :meth:`~ctxmem.sustain.Sustain._learn` on a continuous layout.

        ``proba=False`` leaves the result's probabilities out (empty), to save their dict;
        ``prepared`` is :meth:`prepare` of ``xa``, when the caller has it.
        """
        model = self.model
        p = model.params
        xf, sx = self.prepare(xa) if prepared is None else prepared
        if y is not None and y not in self.label_index:
            self._add_label(y)
        n_lab = self.n_lab
        k = self.k
        if k > 0:
            act = self._activations(xf, known, sx)
            win = self._winner(act, xf, known)
            if p.tau > 0.0 and abs(act[win] - p.tau) < _TIE_MARGIN:
                act[win] = self._dense_rows([win], xf, known)[0]
            hout = competition_outputs(act, p.beta)
            outputs = hout[win] * self.w[win, :n_lab]
        else:
            outputs = np.zeros(n_lab)
        probs = model._proba(outputs, self.labels) if proba else {}

        # recruitment (eqs. 10-11)
        if k == 0:
            recruit = True
        else:
            recruit = bool(act[win] < p.tau) or (y is not None and self.cluster_labels[win] != y)
        if recruit:
            if k == self.pos.shape[0]:
                self._grow_rows()
            self.pos[k] = xf  # continuous fill is 0, where xf has 0 for unknown units
            self.w[k, :] = 0.0
            self.cluster_labels.append(y)
            self.k = k + 1
            self._hold(k, sx)
            act_new = self._dense_rows([k], xf, known)
            act = act_new if k == 0 else np.append(act, act_new)
            hout = competition_outputs(act, p.beta)
            win = k
            outputs = hout[win] * self.w[win, :n_lab]

        # learning, winner only (eqs. 12-14)
        row = self.pos[win]
        mu_win = np.abs(xf - row)
        self.pos[win] = position_step(row, xf, p.eta, known)
        self._hold(win, sx)
        self._refresh(win)
        self.lam = lambda_step(self.lam, mu_win, p.eta, known)
        if y is not None:
            idx = self.label_index[y]
            if self.labels[idx] == y:
                correct = np.zeros(n_lab, dtype=np.bool_)
                correct[idx] = True
            else:
                correct = np.array([lab == y for lab in self.labels], dtype=np.bool_)
            targets = humble_targets(outputs, correct)
            self.w[win, :n_lab] = self.w[win, :n_lab] + p.eta * (targets - outputs) * hout[win]
        return LearnResult(probs, win, recruit, float(act[win]))

    def commit(self) -> None:
        """Write the learned state back into the model."""
        model = self.model
        model._positions = self.pos[: self.k].copy()
        model._weights = self.w[: self.k, : self.n_lab].copy()
        model._lambdas = self.lam
        model._cluster_labels = self.cluster_labels
        if self.n_lab != len(model._labels):
            model._labels = self.labels
            model._label_index = self.label_index
