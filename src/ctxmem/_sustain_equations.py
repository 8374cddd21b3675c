"""SUSTAIN's parameters, dimension layout and equations (Love, Medin & Gureckis 2004).

This module owns what :mod:`ctxmem.sustain` learns with but holds no learner: the five
parameters (:class:`SustainParams`), how the stimulus units group into dimensions
(:class:`DimensionLayout`), the pure functions of eqs. 4-13 (:func:`dimension_distances`,
:func:`cluster_activations`, :func:`winning_cluster`, :func:`competition_outputs`,
:func:`response_probabilities`, :func:`humble_targets`, :func:`lambda_step`,
:func:`position_step`) and the record of one trial (:class:`LearnResult`). The functions
broadcast over leading axes, so the per-trial learner of :mod:`ctxmem.sustain` and the
many-subject engine of :mod:`ctxmem.bench` run the very same algebra. Import these names
from :mod:`ctxmem.sustain`, which re-exports them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np

from ctxmem._typing import BoolArray, FloatArray, IntArray, Label
from ctxmem._validation import check_number, must
from ctxmem.exceptions import ValidationError

__all__ = [
    "CONTINUOUS",
    "LAMBDA_FLOOR",
    "TIE_RTOL",
    "DimSpec",
    "DimensionLayout",
    "LearnResult",
    "SustainParams",
    "cluster_activations",
    "competition_outputs",
    "dimension_distances",
    "humble_targets",
    "lambda_step",
    "position_step",
    "response_probabilities",
    "tied_clusters",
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
    out: IntArray = np.argmax(tied_clusters(act), axis=-1)
    return out


def tied_clusters(act: FloatArray) -> BoolArray:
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


# --------------------------------------------------------------------------- one trial


@dataclass(frozen=True)
class LearnResult:
    """What one :meth:`~ctxmem.sustain.Sustain.learn_one` trial did.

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
