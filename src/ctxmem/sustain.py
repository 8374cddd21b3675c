"""SUSTAIN: a clustering network model of category learning (Love, Medin & Gureckis 2004).

SUSTAIN (Supervised and Unsupervised STratified Adaptive Incremental Network)
keeps a small, growing set of clusters in the space of the stimulus
dimensions. A stimulus activates every cluster through attention-weighted
receptive fields (one tuning λ per dimension); the clusters compete, the most
activated one alone passes its output to the units of the queried dimension
(the category label), and only that winner learns. A new cluster is recruited
on the stimulus when the winner belongs to another category (supervised
learning) or when no cluster is activated at least τ (unsupervised learning).

The maths sits in small pure functions (:func:`dimension_distances`,
:func:`cluster_activations`, :func:`competition_outputs`,
:func:`response_probabilities`, :func:`humble_targets`, :func:`lambda_step`,
:func:`position_step`). They broadcast over leading axes, so the per-trial
:class:`Sustain` learner and the vectorised many-subject engine of
:mod:`ctxmem.bench` run the very same algebra. This module owns the learner;
the parameters, the dimension layout, the equations and :class:`LearnResult`
live in :mod:`ctxmem._sustain_equations`, the sparse trainer of an
all-continuous model in :mod:`ctxmem._sustain_sparse`, and catlearn's
:func:`slp_sustain` in :mod:`ctxmem._catlearn`; all are importable from here.

Dimensions are declared with ``dims``: an ``int`` n ≥ 2 is a nominal
dimension coded by n one-hot units; the string ``"continuous"`` is one
real-valued unit; the ``int`` 1 is one real-valued unit whose distance eq. 4
halves, as catlearn does for every dimension. ``Sustain.continuous(d)``
declares d continuous dimensions (the object dimensions of the conceptual
space of :mod:`ctxmem.encoding`).

Examples
--------
>>> m = Sustain(SustainParams(), dims=[2, 2, 2], labels=["A", "B"])
>>> res = m.learn_one([0, 1, 0, 1, 1, 0], "A")
>>> res.proba, res.winner, res.recruited
({'A': 0.5, 'B': 0.5}, 0, True)
>>> res = m.learn_one([1, 0, 1, 0, 0, 1], "B")
>>> m.n_clusters_, m.cluster_labels_
(2, ('A', 'B'))
>>> m.predict_one([0, 1, 0, 1, 1, 0])
'A'

References
----------
.. [1] B. C. Love, D. L. Medin, T. M. Gureckis, "SUSTAIN: A Network Model of
   Category Learning", Psychological Review 111(2), 309-332, 2004.
.. [2] J. K. Kruschke, "ALCOVE: An exemplar-based connectionist model of
   category learning", Psychological Review 99(1), 1992 (the humble teacher).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final, Literal

import numpy as np

from ctxmem._catlearn import RRandom, slp_sustain
from ctxmem._sustain_equations import (
    CONTINUOUS,
    LAMBDA_FLOOR,
    TIE_RTOL,
    DimensionLayout,
    DimSpec,
    LearnResult,
    SustainParams,
    cluster_activations,
    competition_outputs,
    dimension_distances,
    humble_targets,
    lambda_step,
    position_step,
    response_probabilities,
    tied_clusters,
    winning_cluster,
)
from ctxmem._sustain_sparse import ContinuousTrainer
from ctxmem._typing import BoolArray, FloatArray, Label
from ctxmem._validation import (
    as_float_array,
    check_bool,
    check_in,
    check_int,
    must,
)
from ctxmem.exceptions import NotFittedError, ShapeError, ValidationError

__all__ = [
    "CONTINUOUS",
    "LAMBDA_FLOOR",
    "TIE_RTOL",
    "DimSpec",
    "DimensionLayout",
    "LearnResult",
    "RRandom",
    "Sustain",
    "SustainParams",
    "cluster_activations",
    "competition_outputs",
    "dimension_distances",
    "humble_targets",
    "lambda_step",
    "position_step",
    "response_probabilities",
    "slp_sustain",
    "winning_cluster",
]

_STATE_FORMAT: Final = "ctxmem.sustain"
_STATE_VERSION: Final = 1


# --------------------------------------------------------------------------- the learner


def _readonly(a: FloatArray) -> FloatArray:
    v = a.view()
    v.flags.writeable = False
    return v


class Sustain:
    """The SUSTAIN network, trial by trial (Love, Medin & Gureckis 2004, eqs. 4-14).

    Parameters
    ----------
    params : SustainParams, optional
        The model parameters (default: the SHJ fit, ``SustainParams()``).
    dims : sequence of DimSpec
        The stimulus dimensions in the order of the input units: an int n ≥ 2 is
        a nominal dimension of n one-hot units, ``"continuous"`` one real unit, and
        1 one real unit whose distance is halved (catlearn's one-unit dimension).
        For d continuous dimensions use :meth:`continuous`.
    labels : sequence of hashable, optional
        Category labels known from the start, in output-unit order. The label is
        the queried nominal dimension; its units are fixed here, and labels not
        declared are added (with zero weights) the first time they arrive.
        Declaring them matters only for the probabilities reported before a
        label is first seen (e.g. P = 0.5 on the very first SHJ trial).
    seed : int or numpy.random.Generator, optional
        Seeds the generator :meth:`learn_many` shuffles with (and ``ties="random"``
        draws with).
    rule : {"ctxmem", "catlearn"}, default "ctxmem"
        ``"catlearn"`` learns as catlearn's ``slpSUSTAIN`` does (see Notes): after a
        recruit the weights learn from the outputs computed before it; a supervised
        trial recruits when the most active output unit is not the trial's label or
        the two lowest outputs are equal (τ is not used); and a recruit that would
        duplicate a cluster of the same label at the same point updates that cluster
        instead.
    ties : {"first", "random"}, default "first"
        Which of several tied clusters wins: the earliest, or one drawn at random.
    maxcat : int, default 0
        Unsupervised trials recruit only while there are fewer than ``maxcat``
        clusters (0: no cap).
    centroids, weights, lambdas, cluster_labels : optional
        An initial state: cluster positions (k, n_units), their weights to the
        declared labels (k, n_labels; default 0), the tunings (n_dims,; default 1)
        and the label each cluster stands for (default None for each).

    Attributes
    ----------
    n_clusters_ : int
        Number of clusters k.
    centroids_ : FloatArray, shape (k, n_units)
        Cluster positions over the stimulus units (the label units are not included).
    lambdas_ : FloatArray, shape (n_dims,)
        Receptive-field tuning of each stimulus dimension; starts at 1.
    weights_ : FloatArray, shape (k, n_labels)
        Weights from each cluster to each label's output unit.
    labels_ : tuple
        Known labels, in output-unit order.
    cluster_labels_ : tuple, length k
        The label each cluster was recruited for (``None`` for a cluster recruited
        on an unsupervised trial). Supervised SUSTAIN only ever updates a winner of
        the trial's own category, so this is also the label its position on the
        label units codes, and the only one its weights can grow toward.

    Notes
    -----
    Conventions (together they reproduce the reference Shepard Type I trace to
    4e-8; see ``docs/sustain.md``):

    - The label dimension is queried: it takes no part in the activation, on
      learning trials as well as in prediction, and has no λ of its own.
    - Supervised recruitment: the winner's category differs from the trial's
      label, or its activation is below τ. Unsupervised trials (``y=None``)
      recruit when the best activation is below τ, and learn positions and λ only.
    - After a recruit, activations and outputs are recomputed and the new cluster
      is the winner (even if an older cluster sits at the same point). Otherwise
      ties go to the earliest cluster, activations within :data:`TIE_RTOL` of each
      other counting as tied (:func:`winning_cluster`).
    - Only the winner learns (eqs. 12-14), with one rate η; μ in eq. 13 is the
      winner's distance before its move.
    - A NaN dimension is unknown: it is left out of eq. 5 and neither its
      positions nor its λ learn.

    With ``rule="catlearn"`` (and two or more labels declared) the trial-by-trial
    numbers are those of :func:`slp_sustain` on the same trials with ``ties="first"``
    (to 1e-12). ctxmem's default recomputes the outputs after a recruit because the
    recruit is the cluster that learns: its weights then move toward the target from
    its own output (0), not from the output of the cluster that lost.

    A model whose dimensions are all continuous learns from the non-zero units of
    the stimulus and the clusters (eq. 5 as per-cluster sums over them), so a trial
    costs what they hold, not clusters × units. Its winners, recruits, positions and
    λ are those of the dense computation; activations, weights and probabilities
    differ from it by rounding only (at most 1e-12).

    Examples
    --------
    >>> m = Sustain.continuous(3, labels=["kitchen", "office"])
    >>> _ = m.learn_one([1.0, 0.0, 1.0], "kitchen")
    >>> _ = m.learn_one([0.0, 1.0, 0.0], "office")
    >>> m.centroids_.shape, m.lambdas_.shape, m.cluster_labels_
    ((2, 3), (3,), ('kitchen', 'office'))
    """

    def __init__(
        self,
        params: SustainParams | None = None,
        dims: Sequence[DimSpec] | None = None,
        *,
        labels: Sequence[Label] = (),
        seed: int | np.random.Generator | None = None,
        rule: Literal["ctxmem", "catlearn"] = "ctxmem",
        ties: Literal["first", "random"] = "first",
        maxcat: int = 0,
        centroids: Any = None,
        weights: Any = None,
        lambdas: Any = None,
        cluster_labels: Sequence[Label | None] | None = None,
    ) -> None:
        owner = "Sustain"
        if params is None:
            params = SustainParams()
        if not isinstance(params, SustainParams):
            raise ValidationError(must("params", owner, "a SustainParams", params))
        if dims is None:
            raise ValidationError(must("dims", owner, "given (a sequence of DimSpec)", dims))
        self.params = params
        self.dims = dims
        self.labels = labels
        self.seed = seed
        self.rule = check_in(rule, "rule", owner, ("ctxmem", "catlearn"))
        self.ties = check_in(ties, "ties", owner, ("first", "random"))
        self.maxcat = check_int(maxcat, "maxcat", owner, low=0)
        self._layout = DimensionLayout.parse(dims, owner)
        label_list = self._check_labels(labels, "labels", owner)
        if seed is not None and not isinstance(seed, np.random.Generator):
            check_int(seed, "seed", owner, low=0)
        self._rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        n_units, n_dims = self._layout.n_units, self._layout.n_dims
        self._positions: FloatArray = np.zeros((0, n_units), dtype=np.float64)
        self._weights: FloatArray = np.zeros((0, len(label_list)), dtype=np.float64)
        self._lambdas: FloatArray = np.ones(n_dims, dtype=np.float64)
        self._labels: list[Label] = label_list
        self._label_index: dict[Label, int] = {lab: i for i, lab in enumerate(label_list)}
        self._cluster_labels: list[Label | None] = []
        if centroids is not None or weights is not None or lambdas is not None:
            self._set_state(centroids, weights, lambdas, cluster_labels, owner)
        elif cluster_labels is not None:
            self._set_state(None, None, None, cluster_labels, owner)
        # every dimension continuous: learn through ContinuousTrainer (sparse eq. 5);
        # _dense_reference = True keeps the dense trial of _learn (the reference the tests
        # compare the sparse engine with)
        self._continuous = all(spec == CONTINUOUS for spec in self._layout.dims)
        self._dense_reference = False

    @classmethod
    def continuous(
        cls,
        n_dims: int,
        params: SustainParams | None = None,
        *,
        labels: Sequence[Label] = (),
        seed: int | np.random.Generator | None = None,
    ) -> Sustain:
        """A SUSTAIN over ``n_dims`` continuous dimensions (one unit each).

        Same as ``Sustain(params, dims=["continuous"] * n_dims, ...)``.
        """
        n = check_int(n_dims, "n_dims", "Sustain.continuous", low=1)
        return cls(params, [CONTINUOUS] * n, labels=labels, seed=seed)

    # ------------------------------------------------------------------ checks

    @staticmethod
    def _check_labels(labels: Any, name: str, owner: str) -> list[Label]:
        if isinstance(labels, (str, bytes)) or not isinstance(labels, Sequence):
            raise ValidationError(must(name, owner, "a sequence of hashable labels", labels))
        out: list[Label] = []
        for lab in labels:
            if lab is None or not _is_hashable(lab):
                raise ValidationError(
                    must(name, owner, "a sequence of hashable labels other than None", labels)
                )
            if lab in out:
                raise ValidationError(must(name, owner, "free of repeated labels", labels))
            out.append(lab)
        return out

    def _check_x(self, x: Any, owner: str, name: str = "x") -> tuple[FloatArray, BoolArray]:
        arr = as_float_array(x, name, owner, shape=(self._layout.n_units,), allow_nan=True)
        known = self._layout.known_dims(arr, name, owner)
        if not known.any():
            raise ValidationError(must(name, owner, "known (not NaN) on at least one dimension", x))
        return arr, known

    @staticmethod
    def _check_y(y: Any, owner: str, name: str = "y") -> None:
        if not _is_hashable(y):
            raise ValidationError(must(name, owner, "a hashable label or None", y))

    # ------------------------------------------------------------------ learned state

    @property
    def n_clusters_(self) -> int:
        """Number of clusters."""
        return int(self._positions.shape[0])

    @property
    def centroids_(self) -> FloatArray:
        """Cluster positions over the stimulus units, shape (k, n_units), read-only."""
        return _readonly(self._positions)

    @property
    def lambdas_(self) -> FloatArray:
        """Tuning λ of each stimulus dimension, shape (n_dims,), read-only."""
        return _readonly(self._lambdas)

    @property
    def weights_(self) -> FloatArray:
        """Cluster-to-output weights, shape (k, n_labels), read-only."""
        return _readonly(self._weights)

    @property
    def labels_(self) -> tuple[Label, ...]:
        """Known labels in output-unit order."""
        return tuple(self._labels)

    @property
    def cluster_labels_(self) -> tuple[Label | None, ...]:
        """The label each cluster was recruited for (None: recruited unsupervised)."""
        return tuple(self._cluster_labels)

    @property
    def layout(self) -> DimensionLayout:
        """The parsed dimension layout."""
        return self._layout

    # ------------------------------------------------------------------ forward pass

    def _forward(
        self, xf: FloatArray, known: BoolArray, positions: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """μ (k, D), A (k,), H_out (k,) for a NaN-free stimulus ``xf``."""
        if self._continuous:
            # eq. 4 with one unit per dimension: the product with the identity membership,
            # without its n_units² matrix product (the same numbers, bit for bit)
            mu = np.abs(xf - positions)
        else:
            mu = dimension_distances(xf, positions, self._layout.membership)
        act = cluster_activations(mu, self._lambdas, self.params.r, known)
        return mu, act, competition_outputs(act, self.params.beta)

    def _proba(self, outputs: FloatArray, labels: Sequence[Label]) -> dict[Label, float]:
        if len(labels) == 0:
            return {}
        if len(labels) == 1:
            # The label is a nominal dimension, and a nominal dimension has at least two
            # values: while one label is known, the softmax also runs over a value not seen
            # yet, whose output is 0 (no cluster has learned a weight to it). So the first
            # trial of Shepard's Type I reads P(A) = 0.5 with labels discovered as they
            # arrive, exactly as with labels=["A", "B"] declared; the remaining mass is
            # "another category", and the dict then sums to less than 1.
            p = response_probabilities(np.append(outputs, 0.0), self.params.d)
            return {labels[0]: float(p[0])}
        p = response_probabilities(outputs, self.params.d)
        return {lab: float(pi) for lab, pi in zip(labels, p, strict=True)}

    def cluster_activations_one(self, x: Any) -> FloatArray:
        """Activation A (eq. 5) of every cluster by stimulus ``x``, shape (k,).

        Raises
        ------
        NotFittedError
            No cluster yet.
        ShapeError, ValidationError
            ``x`` of the wrong shape, with infinities, or with a partly NaN nominal dimension.
        """
        xa, known = self._check_x(x, "Sustain.cluster_activations_one")
        if self.n_clusters_ == 0:
            raise NotFittedError("This Sustain has no cluster yet: call learn_one first.")
        _, act, _ = self._forward(np.nan_to_num(xa, nan=0.0), known, self._positions)
        return act

    def predict_proba_one(self, x: Any) -> dict[Label, float]:
        """Probability of each known label for stimulus ``x`` (eqs. 4-8).

        Raises
        ------
        NotFittedError
            No cluster or no label yet.
        ShapeError, ValidationError
            ``x`` of the wrong shape, with infinities, or with a partly NaN nominal dimension.
        """
        xa, known = self._check_x(x, "Sustain.predict_proba_one")
        if self.n_clusters_ == 0 or not self._labels:
            raise NotFittedError(
                "This Sustain has learned no labelled trial yet: call learn_one(x, y) first."
            )
        _, act, hout = self._forward(np.nan_to_num(xa, nan=0.0), known, self._positions)
        win = int(winning_cluster(act))
        return self._proba(hout[win] * self._weights[win], self._labels)

    def predict_one(self, x: Any) -> Label:
        """The most probable label for ``x`` (ties: the earliest label)."""
        proba = self.predict_proba_one(x)
        return max(proba, key=lambda lab: proba[lab])

    # ------------------------------------------------------------------ learning

    def learn_one(self, x: Any, y: Label | None = None) -> LearnResult:
        """Present one trial and learn from it.

        Parameters
        ----------
        x : array-like of float, shape (n_units,)
            The stimulus units; NaN marks an unknown dimension (all of its units).
        y : hashable or None
            The category label (supervised trial), or None (unsupervised trial).

        Returns
        -------
        LearnResult

        Raises
        ------
        ShapeError, ValidationError
            A bad ``x`` or unhashable ``y``. The model is then unchanged.
        """
        owner = "Sustain.learn_one"
        xa, known = self._check_x(x, owner)
        self._check_y(y, owner)
        trainer = self._trainer()
        if trainer is None:
            return self._learn(xa, known, y)
        res = trainer.learn(xa, known, y)
        trainer.commit()
        return res

    def _trainer(self) -> ContinuousTrainer | None:
        """The sparse trainer for a continuous layout (None: learn with :meth:`_learn`)."""
        default = self.rule == "ctxmem" and self.ties == "first" and self.maxcat == 0
        if self._continuous and not self._dense_reference and default:
            return ContinuousTrainer(self, sparse=True)
        return None

    def _learn(self, xa: FloatArray, known: BoolArray, y: Label | None) -> LearnResult:
        """One trial on a checked stimulus (``known``: its known dimensions)."""
        p = self.params
        xf = np.nan_to_num(xa, nan=0.0)
        known_units = known[self._layout.unit_dim]

        labels = list(self._labels)
        weights = self._weights
        if y is not None and y not in self._label_index:
            labels.append(y)
            weights = np.hstack([weights, np.zeros((weights.shape[0], 1))])
        positions = self._positions
        cluster_labels = list(self._cluster_labels)

        catlearn = self.rule == "catlearn"
        correct = np.array([lab == y for lab in labels], dtype=np.bool_)

        # forward pass: the response before learning
        k = positions.shape[0]
        if k > 0:
            mu, act, hout = self._forward(xf, known, positions)
            win = self._winner(act)
            outputs = hout[win] * weights[win]
        else:
            outputs = np.zeros(len(labels))
        proba = self._proba(outputs, labels)

        # recruitment (eqs. 10-11)
        if k == 0:
            recruit = True
        elif y is None:
            recruit = bool(act.max() < p.tau) and (self.maxcat == 0 or k < self.maxcat)
        elif catlearn:
            recruit = _catlearn_recruits(outputs, correct)
        else:
            recruit = bool(act[win] < p.tau) or cluster_labels[win] != y
        new = np.where(known_units, xf, self._layout.fill)
        same = -1
        if recruit and catlearn and k > 0:
            same = _same_cluster(positions, cluster_labels, new, y)
            recruit = same < 0
        if recruit:
            positions = np.vstack([positions, new[None, :]])
            weights = np.vstack([weights, np.zeros((1, len(labels)))])
            cluster_labels.append(y)
            mu, act, hout = self._forward(xf, known, positions)
            if catlearn:  # the first most active cluster wins; the outputs stay
                win = self._winner(act)
            else:  # the recruit wins and learns from its own outputs
                win = positions.shape[0] - 1
                outputs = hout[win] * weights[win]
        h_win = hout[win]
        if same >= 0:  # catlearn: the duplicate is updated, with no output unless it won
            h_win = hout[same] if same == win else 0.0
            win = same

        # learning, winner only (eqs. 12-14)
        positions = positions.copy()
        positions[win] = position_step(positions[win], xf, p.eta, known_units)
        lambdas = lambda_step(self._lambdas, mu[win], p.eta, known)
        if y is not None:
            targets = humble_targets(outputs, correct)
            weights = weights.copy()
            weights[win] = weights[win] + p.eta * (targets - outputs) * h_win

        # commit
        self._positions, self._weights, self._lambdas = positions, weights, lambdas
        self._cluster_labels = cluster_labels
        if len(labels) != len(self._labels):
            self._labels = labels
            self._label_index = {lab: i for i, lab in enumerate(labels)}
        return LearnResult(proba, win, recruit, float(act[win]), float(h_win), float(hout.sum()))

    def _winner(self, act: FloatArray) -> int:
        """The winning cluster, by :func:`winning_cluster` or a draw among the tied."""
        if self.ties == "first":
            return int(winning_cluster(act))
        tied = np.flatnonzero(tied_clusters(act))
        return int(tied[self._rng.integers(tied.shape[0])])

    def learn_many(
        self,
        X: Any,
        y: Sequence[Label | None] | None = None,
        *,
        epochs: int = 1,
        shuffle: bool = True,
        rng: int | np.random.Generator | None = None,
    ) -> list[LearnResult]:
        """Learn the rows of ``X`` for ``epochs`` passes, in a new random order each pass.

        Parameters
        ----------
        X : array-like, shape (n, n_units)
        y : sequence of labels (or None entries), length n, optional
            None (the default) makes every trial unsupervised.
        epochs : int, default 1
        shuffle : bool, default True
            Shuffle the order every epoch; False keeps the row order.
        rng : int or Generator, optional
            The generator that shuffles (default: the model's own).

        Returns
        -------
        list of LearnResult, one per trial in presentation order.

        Raises
        ------
        ShapeError, ValidationError
            Checked for all rows before any learning, so a bad call changes nothing.
        """
        return self._learn_many("Sustain.learn_many", X, y, epochs, shuffle, rng, collect=True)

    def _learn_many(
        self,
        owner: str,
        X: Any,
        y: Sequence[Label | None] | None,
        epochs: int,
        shuffle: bool,
        rng: int | np.random.Generator | None,
        collect: bool,
    ) -> list[LearnResult]:
        """:meth:`learn_many`, keeping the per-trial results only if ``collect``."""
        arr = as_float_array(X, "X", owner, shape=(None, self._layout.n_units), allow_nan=True)
        n = arr.shape[0]
        ys: list[Label | None] = [None] * n if y is None else list(y)
        if len(ys) != n:
            raise ShapeError(must("y", owner, f"of length {n} (the rows of X)", y))
        checked: list[tuple[FloatArray, BoolArray]] = []
        for i in range(n):
            checked.append(self._check_x(arr[i], owner, f"X[{i}]"))
            self._check_y(ys[i], owner, f"y[{i}]")
        epochs = check_int(epochs, "epochs", owner, low=1)
        shuffle = check_bool(shuffle, "shuffle", owner)
        if rng is None:
            gen = self._rng
        elif isinstance(rng, np.random.Generator):
            gen = rng
        else:
            gen = np.random.default_rng(check_int(rng, "rng", owner, low=0))
        return self._learn_rows(checked, ys, epochs, shuffle, gen, collect)

    def _learn_rows(
        self,
        checked: Sequence[tuple[FloatArray, BoolArray]],
        ys: Sequence[Label | None],
        epochs: int,
        shuffle: bool,
        gen: np.random.Generator,
        collect: bool,
    ) -> list[LearnResult]:
        """Learn checked rows for ``epochs`` passes; the results only if ``collect``."""
        n = len(checked)
        results: list[LearnResult] = []
        trainer = self._trainer()
        prepared = [] if trainer is None else [trainer.prepare(xa) for xa, _ in checked]
        for _ in range(epochs):
            order = gen.permutation(n) if shuffle else np.arange(n)
            for i in order:
                xa, known = checked[i]
                if trainer is None:
                    res = self._learn(xa, known, ys[i])
                else:
                    res = trainer.learn(xa, known, ys[i], collect, prepared[i])
                if collect:
                    results.append(res)
        if trainer is not None:
            trainer.commit()
        return results

    # ------------------------------------------------------------------ persistence

    def get_state(self) -> dict[str, Any]:
        """Everything learned, as a plain JSON-serialisable dict (if the labels are).

        Labels should be str, int, float or bool for a JSON round trip.
        """
        return {
            "format": _STATE_FORMAT,
            "version": _STATE_VERSION,
            "params": self.params.as_dict(),
            "dims": list(self._layout.dims),
            "labels": list(self._labels),
            "centroids": self._positions.tolist(),
            "lambdas": self._lambdas.tolist(),
            "weights": self._weights.tolist(),
            "cluster_labels": list(self._cluster_labels),
            "options": {"rule": self.rule, "ties": self.ties, "maxcat": self.maxcat},
            "rng": self._rng.bit_generator.state,
        }

    @classmethod
    def from_state(cls, state: Any) -> Sustain:
        """Rebuild a model saved with :meth:`get_state`.

        Raises
        ------
        ValidationError
            ``state`` is not such a dict, or its arrays do not fit together.
        """
        owner = "Sustain.from_state"
        if not isinstance(state, dict):
            raise ValidationError(must("state", owner, "a dict from Sustain.get_state", state))
        keys = ("params", "dims", "labels", "centroids", "lambdas", "weights", "cluster_labels")
        missing = [key for key in keys if key not in state]
        if state.get("format") != _STATE_FORMAT or missing:
            raise ValidationError(
                must("state", owner, f"a dict from Sustain.get_state (missing {missing})", state)
            )
        if state.get("version") != _STATE_VERSION:
            raise ValidationError(
                must("state['version']", owner, str(_STATE_VERSION), state.get("version"))
            )
        params_d = state["params"]
        if not isinstance(params_d, dict):
            raise ValidationError(must("state['params']", owner, "a dict", params_d))
        try:
            params = SustainParams(**params_d)
        except TypeError as e:
            raise ValidationError(
                must("state['params']", owner, "the fields of SustainParams", params_d)
            ) from e
        options = state.get("options", {})
        if not isinstance(options, dict):
            raise ValidationError(must("state['options']", owner, "a dict", options))
        try:
            model = cls(
                params, state["dims"], labels=[_hashable(v) for v in state["labels"]], **options
            )
        except TypeError as e:
            raise ValidationError(
                must("state['options']", owner, "a dict of rule, ties and maxcat", options)
            ) from e
        if not isinstance(state["cluster_labels"], list):
            raise ValidationError(
                must("state['cluster_labels']", owner, "a list", state["cluster_labels"])
            )
        clabels = [None if v is None else _hashable(v) for v in state["cluster_labels"]]
        model._set_state(
            state["centroids"], state["weights"], state["lambdas"], clabels, owner, "state"
        )
        rng_state = state.get("rng")
        if rng_state is not None:
            try:
                model._rng.bit_generator.state = rng_state
            except (TypeError, ValueError, KeyError) as e:
                raise ValidationError(
                    must("state['rng']", owner, "a numpy PCG64 state", rng_state)
                ) from e
        return model

    def _set_state(
        self,
        centroids: Any,
        weights: Any,
        lambdas: Any,
        cluster_labels: Sequence[Label | None] | None,
        owner: str,
        within: str = "",
    ) -> None:
        """Check and set clusters, weights and tunings (all or nothing)."""

        def name(key: str) -> str:
            return f"{within}[{key!r}]" if within else key

        lay = self._layout
        n_lab = len(self._labels)
        listed = isinstance(cluster_labels, Sequence) and not isinstance(cluster_labels, str)
        rows = len(cluster_labels) if listed and cluster_labels is not None else None
        if centroids is None:
            pos = np.zeros((0, lay.n_units))
        else:
            pos = as_float_array(centroids, name("centroids"), owner)
            pos = pos.reshape(0, lay.n_units) if pos.size == 0 else pos
            pos = as_float_array(pos, name("centroids"), owner, shape=(rows, lay.n_units))
        k = pos.shape[0]
        if weights is None:
            w = np.zeros((k, n_lab))
        else:
            w = as_float_array(weights, name("weights"), owner)
            w = w.reshape(k, n_lab) if w.size == 0 else w
            w = as_float_array(w, name("weights"), owner, shape=(k, n_lab))
        if lambdas is None:
            lam = np.ones(lay.n_dims)
        else:
            lam = as_float_array(lambdas, name("lambdas"), owner, shape=(lay.n_dims,))
            if (lam <= 0).any():
                raise ValidationError(must(name("lambdas"), owner, "positive", lam))
        if cluster_labels is None:
            clabels: list[Label | None] = [None] * k
        else:
            if isinstance(cluster_labels, (str, bytes)) or not isinstance(cluster_labels, Sequence):
                raise ValidationError(
                    must(name("cluster_labels"), owner, "a sequence of labels", cluster_labels)
                )
            clabels = list(cluster_labels)
            if len(clabels) != k:
                raise ShapeError(
                    must(name("cluster_labels"), owner, f"of length {k} (the clusters)", clabels)
                )
            for lab in clabels:
                if lab is not None and (not _is_hashable(lab) or lab not in self._label_index):
                    raise ValidationError(
                        must(name("cluster_labels"), owner, "None or declared labels", lab)
                    )
        self._positions, self._weights, self._lambdas = pos.copy(), w.copy(), lam.copy()
        self._cluster_labels = clabels

    def __repr__(self) -> str:
        options = "".join(
            f", {name}={getattr(self, name)!r}"
            for name, default in (("rule", "ctxmem"), ("ties", "first"), ("maxcat", 0))
            if getattr(self, name) != default
        )
        return (
            f"Sustain({self.params!r}, dims={list(self._layout.dims)!r}{options}, "
            f"n_clusters_={self.n_clusters_}, labels_={self.labels_!r})"
        )


# --------------------------------------------------------------------------- helpers


def _catlearn_recruits(outputs: FloatArray, correct: BoolArray) -> bool:
    """catlearn's supervised rule: the most active output unit is wrong, or the two lowest tie.

    A single known label is compared with the 0 of a value not seen yet (see
    :meth:`Sustain._proba`).
    """
    out = outputs if outputs.shape[0] >= 2 else np.append(outputs, 0.0)
    right = correct if correct.shape[0] >= 2 else np.append(correct, False)
    if not right[int(np.argmax(out))]:
        return True
    low = np.sort(out)
    return bool(low[0] == low[1])


def _same_cluster(
    positions: FloatArray, cluster_labels: Sequence[Label | None], new: FloatArray, y: Label | None
) -> int:
    """The first cluster of label ``y`` exactly at ``new`` (catlearn reuses it), or -1."""
    at = np.flatnonzero((positions == new[None, :]).all(axis=1))
    for i in at:
        if cluster_labels[int(i)] == y:
            return int(i)
    return -1


def _is_hashable(value: Any) -> bool:
    """Whether ``value`` can be hashed (a tuple holding a list is Hashable but cannot)."""
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _hashable(value: Any) -> Label:
    """Labels come back from JSON as lists where they were tuples: make them hashable again."""
    if isinstance(value, list):
        return tuple(_hashable(v) for v in value)
    if not _is_hashable(value):
        raise ValidationError(must("state['labels']", "Sustain.from_state", "hashable", value))
    label: Label = value
    return label
