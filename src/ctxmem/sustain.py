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
:mod:`ctxmem.bench` run the very same algebra.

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
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np

from ctxmem._catlearn import RRandom, slp_sustain
from ctxmem._typing import BoolArray, FloatArray, IntArray, Label
from ctxmem._validation import (
    as_float_array,
    check_bool,
    check_in,
    check_int,
    check_number,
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

#: The ``dims`` entry that declares a continuous (one real-valued unit) dimension.
CONTINUOUS: Final = "continuous"

#: One entry of ``dims``: n ≥ 2 one-hot units of a nominal dimension, ``"continuous"``, or 1
#: (one unit, its distance halved as catlearn halves it).
DimSpec = int | Literal["continuous"]

#: Smallest tuning a dimension may reach. Eq. 13 can only push λ below zero when
#: λμ > 1 and μ > 13/η (continuous dimensions with a wide range); λ ≤ 0 has no
#: meaning in eq. 5, so λ is held at this floor instead (attention ~ λ^r ≈ 0).
LAMBDA_FLOOR: Final = 1e-6

#: Activations within this relative distance of the largest are tied: eq. 5 sums the same
#: terms in another order for two clusters equally far from a stimulus on different
#: dimensions, and floating-point sums in another order may differ by a few ulp. The
#: earliest tied cluster wins (:func:`winning_cluster`).
TIE_RTOL: Final = 1e-12

_STATE_FORMAT: Final = "ctxmem.sustain"
_STATE_VERSION: Final = 1


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class SustainParams:
    """SUSTAIN's five parameters; the defaults are Love et al.'s (2004) fit to SHJ (1961).

    Parameters
    ----------
    r : float, default 9.01245
        Attentional focus (> 0): the attention a dimension receives is λ^r.
    beta : float, default 1.252233
        Cluster competition (> 0): the winner's output is A^β / Σ A^β · A.
    d : float, default 16.924073
        Decision consistency (> 0): the softmax gain over the output units.
    eta : float, default 0.092327
        Learning rate in (0, 1] shared by positions, tunings and weights.
    tau : float, default 0.0
        Recruitment threshold in [0, 1]: a cluster is recruited when the best
        activation falls below τ (0 switches unsupervised recruitment off).

    Raises
    ------
    ValidationError
        A parameter that is not a finite number inside its range.
    """

    r: float = 9.01245
    beta: float = 1.252233
    d: float = 16.924073
    eta: float = 0.092327
    tau: float = 0.0

    def __post_init__(self) -> None:
        owner = "SustainParams"
        for name in ("r", "beta", "d"):
            value = check_number(getattr(self, name), name, owner, low=0.0, low_inclusive=False)
            object.__setattr__(self, name, value)
        eta = check_number(self.eta, "eta", owner, low=0.0, high=1.0, low_inclusive=False)
        object.__setattr__(self, "eta", eta)
        object.__setattr__(self, "tau", check_number(self.tau, "tau", owner, low=0.0, high=1.0))

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain dict (JSON-serialisable)."""
        return {"r": self.r, "beta": self.beta, "d": self.d, "eta": self.eta, "tau": self.tau}


# --------------------------------------------------------------------------- dimension layout


@dataclass(frozen=True)
class DimensionLayout:
    """How the stimulus units group into dimensions.

    Attributes
    ----------
    dims : tuple of DimSpec
        The declaration, normalised (ints and ``"continuous"``).
    sizes : IntArray, shape (n_dims,)
        Units per dimension (1 for a continuous one).
    unit_dim : IntArray, shape (n_units,)
        The dimension of each unit.
    membership : FloatArray, shape (n_units, n_dims)
        ``membership[u, j]`` is 1/2 when unit u codes nominal (or one-unit, ``1``)
        dimension j, 1 when it is continuous dimension j, else 0; so
        μ = |x − h| @ membership (eq. 4).
    fill : FloatArray, shape (n_units,)
        The position a new cluster takes on a unit whose dimension is unknown
        (NaN) in the recruiting stimulus: 1/n for a unit of an n-unit nominal
        dimension (the centre of the simplex), 0 for a one-unit or continuous one
        (the conceptual space's "absent").
    """

    dims: tuple[DimSpec, ...]
    sizes: IntArray
    unit_dim: IntArray
    membership: FloatArray
    fill: FloatArray

    @property
    def n_dims(self) -> int:
        """Number of stimulus dimensions."""
        return len(self.dims)

    @property
    def n_units(self) -> int:
        """Number of stimulus units."""
        return int(self.unit_dim.shape[0])

    @classmethod
    def parse(cls, dims: Any, owner: str = "Sustain") -> DimensionLayout:
        """Check and normalise a ``dims`` declaration.

        Raises
        ------
        ValidationError
            ``dims`` is not a non-empty sequence of ints ≥ 2 and ``"continuous"``.
        """
        if isinstance(dims, (str, bytes)) or not isinstance(dims, Sequence) or len(dims) == 0:
            raise ValidationError(
                must("dims", owner, "a non-empty sequence of ints >= 1 and 'continuous'", dims)
            )
        norm: list[DimSpec] = []
        for i, spec in enumerate(dims):
            if isinstance(spec, str) and spec == CONTINUOUS:
                norm.append(CONTINUOUS)
            elif isinstance(spec, (int, np.integer)) and not isinstance(spec, bool) and spec >= 1:
                norm.append(int(spec))
            else:
                raise ValidationError(
                    must(f"dims[{i}]", owner, "an int >= 1 (units) or 'continuous'", spec)
                )
        sizes = np.array([1 if s == CONTINUOUS else s for s in norm], dtype=np.int64)
        unit_dim = np.repeat(np.arange(len(norm), dtype=np.int64), sizes)
        membership = np.zeros((unit_dim.shape[0], len(norm)), dtype=np.float64)
        fill = np.zeros(unit_dim.shape[0], dtype=np.float64)
        for u, j in enumerate(unit_dim):
            nominal = norm[j] != CONTINUOUS
            membership[u, j] = 0.5 if nominal else 1.0
            fill[u] = 1.0 / float(sizes[j]) if sizes[j] >= 2 else 0.0
        return cls(tuple(norm), sizes, unit_dim, membership, fill)

    def known_dims(self, x: FloatArray, name: str = "x", owner: str = "Sustain") -> BoolArray:
        """Which dimensions of stimulus ``x`` (shape (..., n_units)) are known.

        A dimension is unknown when its units are NaN; a nominal dimension must
        then be NaN on all of its units.

        Raises
        ------
        ValidationError
            A nominal dimension with some but not all units NaN.
        """
        nan = np.isnan(x).astype(np.float64)
        # number of NaN units in each dimension (one unit per dimension: the NaN flags)
        if self.n_units == self.n_dims:
            count = nan
        else:
            count = nan @ (self.membership > 0).astype(np.float64)
        partial = (count > 0) & (count < self.sizes)
        if partial.any():
            j = int(np.argwhere(partial)[0][-1])
            raise ValidationError(
                must(
                    name,
                    owner,
                    f"NaN on all {int(self.sizes[j])} units of nominal dimension {j} or on none",
                    x,
                )
            )
        known: BoolArray = count == 0
        return known


# --------------------------------------------------------------------------- pure algebra


def dimension_distances(x: FloatArray, positions: FloatArray, membership: FloatArray) -> FloatArray:
    """Eq. 4: the distance μ_ij of stimulus x to cluster i on each dimension j.

    μ_ij = ½ Σ_{u∈j} |x_u − h_iu| for a nominal dimension (half the L1 distance of
    the one-hot codes: 1 between two different values) and |x_u − h_iu| for a
    continuous one.

    Parameters
    ----------
    x : FloatArray, shape (..., n_units)
        The stimulus, without NaN (fill unknown units with any finite value and
        leave their dimensions out through ``known`` in the next steps).
    positions : FloatArray, shape (..., k, n_units)
        Cluster positions.
    membership : FloatArray, shape (n_units, n_dims)
        :attr:`DimensionLayout.membership`.

    Returns
    -------
    FloatArray, shape (..., k, n_dims)
    """
    diff = np.abs(x[..., None, :] - positions)
    mu: FloatArray = diff @ membership
    return mu


def cluster_activations(
    mu: FloatArray, lambdas: FloatArray, r: float, known: BoolArray | None = None
) -> FloatArray:
    """Eq. 5: activation A_i = Σ_j λ_j^r e^{−λ_j μ_ij} / Σ_j λ_j^r over the known dimensions.

    The attention weights λ_j^r are divided by (max_j λ_j)^r first: the ratio is
    unchanged and λ^r cannot overflow.

    Parameters
    ----------
    mu : FloatArray, shape (..., k, n_dims)
    lambdas : FloatArray, shape (..., n_dims)
        Positive tunings.
    r : float
        Attentional focus.
    known : BoolArray, shape (..., n_dims), optional
        The dimensions that take part (default: all).

    Returns
    -------
    FloatArray, shape (..., k), values in [0, 1].
    """
    if known is None:
        known = np.ones(lambdas.shape, dtype=np.bool_)
    lam_max = np.max(np.where(known, lambdas, 0.0), axis=-1, keepdims=True)
    lam_max = np.where(lam_max > 0.0, lam_max, 1.0)
    attention = np.where(known, (lambdas / lam_max) ** r, 0.0)
    total = attention.sum(axis=-1, keepdims=True)
    num = (attention[..., None, :] * np.exp(-lambdas[..., None, :] * mu)).sum(axis=-1)
    act: FloatArray = num / total
    return act


def winning_cluster(act: FloatArray) -> IntArray:
    """The winner of eq. 6's competition: the earliest cluster tied for the largest activation.

    Two activations are tied when they differ by at most :data:`TIE_RTOL` of the largest,
    so that an exact tie left a few ulp apart by the order of a sum still goes to the
    earliest cluster.

    Parameters
    ----------
    act : FloatArray, shape (..., k)
        Activations (eq. 5), non-negative; k ≥ 1.

    Returns
    -------
    IntArray, shape (...)

    Examples
    --------
    >>> a = 0.1 + 0.2 + 0.3  # 0.6000000000000001
    >>> b = 0.3 + 0.2 + 0.1  # 0.6: the same terms, summed in another order
    >>> int(np.argmax([b, a])), int(winning_cluster(np.array([b, a])))
    (1, 0)
    """
    out: IntArray = np.argmax(_tied(act), axis=-1)
    return out


def _tied(act: FloatArray) -> BoolArray:
    """Which clusters are tied for the largest activation (within :data:`TIE_RTOL`)."""
    tied: BoolArray = act >= act.max(axis=-1, keepdims=True) * (1.0 - TIE_RTOL)
    return tied


def competition_outputs(act: FloatArray, beta: float) -> FloatArray:
    """Eq. 6: each cluster's output if it wins, H_i^out = A_i^β / Σ_k A_k^β · A_i.

    Only the winner's entry is used (the others' output is 0 by eq. 6). Where all
    activations are 0 the outputs are 0. Give padding clusters activation 0.

    Parameters
    ----------
    act : FloatArray, shape (..., k)
        Activations (eq. 5).
    beta : float
        Cluster competition.

    Returns
    -------
    FloatArray, shape (..., k)
    """
    powered = act**beta
    total = powered.sum(axis=-1, keepdims=True)
    out: FloatArray = np.divide(
        powered * act, total, out=np.zeros_like(act), where=np.broadcast_to(total > 0, act.shape)
    )
    return out


def response_probabilities(outputs: FloatArray, d: float) -> FloatArray:
    """Eq. 8: softmax with gain d over the output units C of the queried dimension.

    Parameters
    ----------
    outputs : FloatArray, shape (..., n_labels)
        C_z = H_winner^out · w_winner,z (eq. 7).
    d : float
        Decision consistency.

    Returns
    -------
    FloatArray, shape (..., n_labels), rows summing to 1.
    """
    z = d * outputs
    z = z - z.max(axis=-1, keepdims=True)
    e = np.exp(z)
    p: FloatArray = e / e.sum(axis=-1, keepdims=True)
    return p


def humble_targets(outputs: FloatArray, correct: BoolArray) -> FloatArray:
    """Eq. 9, Kruschke's humble teacher: max(C, 1) for the correct unit, min(C, 0) for others.

    An output already beyond its target is not pulled back.
    """
    t: FloatArray = np.where(correct, np.maximum(outputs, 1.0), np.minimum(outputs, 0.0))
    return t


def lambda_step(
    lambdas: FloatArray, mu_winner: FloatArray, eta: float, known: BoolArray | None = None
) -> FloatArray:
    """Eq. 13: Δλ_j = η e^{−λ_j μ_j} (1 − λ_j μ_j), μ the winner's distance before it moves.

    Unknown dimensions keep their λ; the result is held at :data:`LAMBDA_FLOOR` or above.
    """
    lm = lambdas * mu_winner
    new = np.maximum(lambdas + eta * np.exp(-lm) * (1.0 - lm), LAMBDA_FLOOR)
    out: FloatArray = new if known is None else np.where(known, new, lambdas)
    return out


def position_step(
    position: FloatArray, x: FloatArray, eta: float, known_units: BoolArray | None = None
) -> FloatArray:
    """Eq. 12: the winner moves toward the stimulus, Δh = η (x − h); unknown units stay."""
    new = position + eta * (x - position)
    out: FloatArray = new if known_units is None else np.where(known_units, new, position)
    return out


# --------------------------------------------------------------------------- the learner


@dataclass(frozen=True)
class LearnResult:
    """What one :meth:`Sustain.learn_one` trial did.

    Attributes
    ----------
    proba : dict
        Label → probability of responding with it, computed *before* the
        trial's learning (the response the model would have given). Empty for
        an unsupervised trial of a model that knows no label.
    winner : int
        Index of the winning cluster, after recruitment.
    recruited : bool
        Whether a new cluster was recruited on this trial (it is then the winner).
    activation : float
        The winner's activation A (eq. 5) after recruitment.
    output : float
        The winner's output after competition, H_out (eq. 6), after recruitment.
    recognition : float
        The recognition score R = Σ_i H_out,i over all clusters (Love & Gureckis
        2007, eq. A6), after recruitment.
    """

    proba: dict[Label, float]
    winner: int
    recruited: bool
    activation: float
    output: float = 0.0
    recognition: float = 0.0

    def endorsement(self, k: float = 0.19) -> float:
        """Probability of calling the stimulus old, R / (R + k) (eq. A11; k > 0)."""
        k = check_number(k, "k", "LearnResult.endorsement", low=0.0, low_inclusive=False)
        return self.recognition / (self.recognition + k)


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
        # every dimension continuous: learn through _ContinuousTrainer (sparse eq. 5);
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

    def _trainer(self) -> _ContinuousTrainer | None:
        """The sparse trainer for a continuous layout (None: learn with :meth:`_learn`)."""
        default = self.rule == "ctxmem" and self.ties == "first" and self.maxcat == 0
        if self._continuous and not self._dense_reference and default:
            return _ContinuousTrainer(self, sparse=True)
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
        tied = np.flatnonzero(_tied(act))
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


# --------------------------------------------------------------------------- continuous trainer

#: Two activations closer than this may be ordered differently by the sparse sums than by
#: the dense ones (their difference is a few ulp, far below it): the winner among them is
#: then decided on activations recomputed exactly as the dense engine computes them.
_TIE_MARGIN: Final = 1e-9


class _ContinuousTrainer:
    """Working copy of a continuous-dimension SUSTAIN's state while it learns.

    Positions and weights live in buffers that grow by doubling and are updated in
    place, so a trial costs what its stimulus and the clusters hold, not k × n_units.
    With ``sparse`` the activations (eq. 5) are computed from the non-zero units alone:
    where both the stimulus and cluster i are 0, μ_ij = 0 and dimension j adds exactly
    its attention to the numerator, so A_i = (T + Σ_{j∈S_i} α_j (e^{−λ_j μ_ij} − 1)) / T
    with T = Σ_j α_j and S_i the union of the two supports. ``sparse=False`` computes
    eq. 5 densely, as :func:`cluster_activations` does.
    """

    def __init__(self, model: Sustain, sparse: bool) -> None:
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
        """One trial, as :meth:`Sustain._learn` on a continuous layout.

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
