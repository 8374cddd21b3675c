"""catlearn's ``slpSUSTAIN`` in Python: :func:`slp_sustain` (re-exported by :mod:`ctxmem.sustain`).

catlearn (Wills et al.; R) is the implementation of SUSTAIN that cognitive
scientists fit and publish with. This module runs the same network with the
same interface — the ``st`` list of parameters and initial state, the trial
matrix ``tr`` with its ``ctrl`` column — and the same arithmetic, so that a
simulation written for catlearn 1.1 gives catlearn's numbers:

- sums accumulate in order in extended precision, as R's ``sum``, ``tapply``
  and ``apply`` do, so activations that tie exactly in R tie here too;
- the output units and the teacher's targets of a trial are those computed
  before any recruit on that trial;
- a supervised trial recruits when the most active output unit of the queried
  dimension is not the correct one, or when its two lowest outputs are equal (the
  rule catlearn's code applies; its comment speaks of the two highest, which is
  the same with two categories); τ plays no part there;
- an unsupervised trial recruits when no cluster reaches τ and, if ``maxcat`` is
  positive, fewer than ``maxcat`` clusters exist;
- a recruit that would duplicate a cluster exactly (stimulus and category units)
  is not made: that cluster is updated instead;
- every dimension is halved in eq. 4, one-unit dimensions included;
- ``ties = "random"`` draws among the tied clusters with R's own generator
  (Mersenne-Twister, rejection sampling), so ``seed=s`` gives what
  ``set.seed(s)`` before the R call gives.

Two outputs are not catlearn's by default: catlearn 1.1 reports an endorsement
of 1 on every trial (it applies eq. 8's softmax to the single recognition score);
``endorsement="A11"`` gives Love & Gureckis's (2007) R / (R + k) instead. And
where trials of one matrix have response vectors of different lengths (supervised
and unsupervised trials mixed), R's ``rbind`` recycles the shorter rows with a
warning; ``probs`` pads them with NaN instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np

from ctxmem._typing import FloatArray, IntArray
from ctxmem._validation import as_float_array, check_in, check_int, check_number, must
from ctxmem.exceptions import ShapeError, ValidationError

__all__ = ["RRandom", "slp_sustain"]

_OWNER: Final = "slp_sustain"

#: catlearn's control codes: learn, reset then learn, frozen test, unsupervised,
#: reset then unsupervised, frozen unsupervised.
CTRL_CODES: Final = (0, 1, 2, 3, 4, 5)

#: catlearn's default response threshold ``k`` of the endorsement (eq. A11).
DEFAULT_K: Final = 0.19

_LD = np.longdouble


# --------------------------------------------------------------------------- R's generator


class RRandom:
    """R's default random numbers: ``set.seed(seed)`` then ``sample(n, 1)``.

    R seeds its Mersenne-Twister by scrambling the seed with the linear
    congruential map s → 69069 s + 1 (50 times, then once per state word), draws
    uniforms as 32-bit outputs × 2⁻³² kept inside (0, 1), and, since R 3.6.0,
    draws an index below n by rejection: ⌈log₂ n⌉ random bits taken from 16-bit
    pieces of uniforms, redrawn while ≥ n. This class reproduces that stream
    bit for bit (numpy's MT19937 is the same generator).

    Parameters
    ----------
    seed : int
        As given to ``set.seed`` (taken modulo 2³²).

    Examples
    --------
    In R, ``set.seed(42); sample(10, 3, replace = TRUE)`` gives ``1 5 1``:

    >>> rr = RRandom(42)
    >>> [rr.index(10) + 1 for _ in range(3)]
    [1, 5, 1]
    """

    def __init__(self, seed: int) -> None:
        s = check_int(seed, "seed", "RRandom") & 0xFFFFFFFF
        for _ in range(50):
            s = (69069 * s + 1) & 0xFFFFFFFF
        words = np.empty(625, dtype=np.uint32)
        for j in range(625):
            s = (69069 * s + 1) & 0xFFFFFFFF
            words[j] = s
        # word 0 is R's position counter, set to 624 ("generate a new block first")
        self._mt = np.random.MT19937()
        self._mt.state = {
            "bit_generator": "MT19937",
            "state": {"key": words[1:], "pos": 624},
        }

    def uniform(self) -> float:
        """One ``unif_rand()``: a uniform in (0, 1)."""
        value = float(self._mt.random_raw()) * 2.3283064365386963e-10
        if value <= 0.0:
            return 0.5 * 2.328306437080797e-10
        if 1.0 - value <= 0.0:
            return 1.0 - 0.5 * 2.328306437080797e-10
        return value

    def _bits(self, bits: int) -> int:
        v = 0
        for _ in range(0, bits + 1, 16):
            v = 65536 * v + math.floor(self.uniform() * 65536)
        return v & ((1 << bits) - 1)

    def index(self, n: int) -> int:
        """One ``R_unif_index(n)``: an index in [0, n), as ``sample(n, 1) - 1``."""
        n = check_int(n, "n", "RRandom.index", low=1)
        bits = math.ceil(math.log2(n))
        while True:
            v = self._bits(bits)
            if v < n:
                return v

    def sample(self, n: int, size: int) -> list[int]:
        """``sample(n, size)`` without replacement, 1-based as R gives it.

        >>> RRandom(-5).sample(6, 6)
        [1, 6, 4, 2, 5, 3]
        """
        n = check_int(n, "n", "RRandom.sample", low=1)
        size = check_int(size, "size", "RRandom.sample", low=0, high=n)
        pool = list(range(n))
        out = []
        for _ in range(size):
            j = self.index(n)
            out.append(pool[j] + 1)
            n -= 1
            pool[j] = pool[n]
        return out


# --------------------------------------------------------------------------- R's arithmetic


def _rsum_rows(a: FloatArray) -> FloatArray:
    """Row sums of a 2-D array, accumulated left to right in extended precision (R's sum)."""
    acc = np.zeros(a.shape[0], dtype=_LD)
    for j in range(a.shape[1]):
        acc += a[:, j]
    out: FloatArray = acc.astype(np.float64)
    return out


def _rsum(a: FloatArray) -> float:
    """The sum of a vector, accumulated in order in extended precision (R's sum)."""
    return float(np.cumsum(a.astype(_LD))[-1]) if a.size else 0.0


def _softmax(c: FloatArray, d: float) -> FloatArray:
    """Eq. 8 as catlearn writes it: exp(d C) / Σ exp(d C) (no shift; the same ratios)."""
    e = np.exp(d * c)
    out: FloatArray = e / _rsum(e)
    return out


@dataclass(frozen=True)
class _Layout:
    n_units: int
    n_dims: int
    unit_dim: IntArray


def _distances(x: FloatArray, positions: FloatArray, lay: _Layout) -> FloatArray:
    """Eq. 4 as catlearn computes it: ½ Σ_{u∈j} |x_u − h_u| on every dimension."""
    diff = np.abs(x[None, :] - positions[:, : lay.n_units])
    acc = np.zeros((positions.shape[0], lay.n_dims), dtype=_LD)
    for u in range(lay.n_units):
        acc[:, lay.unit_dim[u]] += diff[:, u]
    mu: FloatArray = acc.astype(np.float64) * 0.5
    return mu


@dataclass
class _Activation:
    act: FloatArray  # eq. 5, every cluster
    out: FloatArray  # eq. 6, the winner's entry only (the others 0)
    rec: float  # eq. A6: the sum of eq. 6 over all clusters
    mu_lambda: FloatArray  # −λ μ, per cluster and dimension
    winner: int


def _first_max(v: FloatArray) -> int:
    return int(np.argmax(v))


def _activation(
    lam: FloatArray,
    r: float,
    beta: float,
    mu: FloatArray,
    rng: RRandom | np.random.Generator | None,
) -> _Activation:
    mu_lambda = mu * -lam
    attention = lam**r
    nom = np.exp(mu_lambda) * attention
    act = _rsum_rows(nom) / _rsum(attention)
    powered = act**beta
    out = (powered / _rsum(powered)) * act
    rec = _rsum(out)
    if rng is None:
        winner = _first_max(act)
    else:
        tied = np.flatnonzero(act == act.max())
        if isinstance(rng, RRandom):
            winner = int(tied[rng.index(tied.size)])
        else:
            winner = int(tied[rng.integers(tied.size)])
    zeroed = np.zeros_like(out)
    zeroed[winner] = out[winner]
    return _Activation(act, zeroed, rec, mu_lambda, winner)


# --------------------------------------------------------------------------- checks


def _is_na(value: Any) -> bool:
    if value is None:
        return True
    if isinstance(value, float) and math.isnan(value):
        return True
    arr = np.asarray(value) if not isinstance(value, (str, bytes)) else None
    return arr is not None and arr.size == 1 and arr.dtype.kind == "f" and bool(np.isnan(arr))


def _param(st: Mapping[str, Any], key: str, low: float, *, inclusive: bool = False) -> float:
    if key not in st:
        raise ValidationError(must("st", _OWNER, f"a mapping with the key {key!r}", dict(st)))
    return check_number(st[key], f'st["{key}"]', _OWNER, low=low, low_inclusive=inclusive)


@dataclass(frozen=True)
class _Setup:
    r: float
    beta: float
    d: float
    eta: float
    tau: float
    k: float
    maxcat: int
    colskip: int
    lay: _Layout
    lam0: FloatArray
    cluster0: FloatArray | None
    w0: FloatArray | None
    ties: str


def _check_st(st: Any, ties: str | None) -> _Setup:
    if not isinstance(st, Mapping):
        raise ValidationError(must("st", _OWNER, "a mapping of catlearn's st names", st))
    r = _param(st, "r", 0.0)
    beta = _param(st, "beta", 0.0)
    d = _param(st, "d", 0.0)
    eta = _param(st, "eta", 0.0)
    tau = _param(st, "tau", 0.0, inclusive=True)
    k = check_number(st.get("k", DEFAULT_K), 'st["k"]', _OWNER, low=0.0, low_inclusive=False)
    maxcat_raw = st.get("maxcat", 0)
    maxcat = 0 if maxcat_raw is None else check_int(maxcat_raw, 'st["maxcat"]', _OWNER, low=0)
    if "colskip" not in st:
        raise ValidationError(must("st", _OWNER, "a mapping with the key 'colskip'", dict(st)))
    colskip = check_int(st["colskip"], 'st["colskip"]', _OWNER, low=1)
    dims_raw = st.get("dims")
    dims_arr = np.asarray(dims_raw) if dims_raw is not None else np.zeros(0)
    if (
        dims_arr.ndim != 1
        or dims_arr.size == 0
        or dims_arr.dtype.kind not in "iuf"
        or not np.all(np.isfinite(dims_arr))
        or not np.all(dims_arr == np.round(dims_arr))
        or not np.all(dims_arr >= 1)
    ):
        raise ValidationError(
            must('st["dims"]', _OWNER, "a non-empty vector of unit counts >= 1", dims_raw)
        )
    sizes = dims_arr.astype(np.int64)
    lay = _Layout(int(sizes.sum()), int(sizes.size), np.repeat(np.arange(sizes.size), sizes))
    if "lambda" not in st:
        raise ValidationError(must("st", _OWNER, "a mapping with the key 'lambda'", dict(st)))
    lam0 = as_float_array(st["lambda"], 'st["lambda"]', _OWNER).reshape(-1)
    if lam0.shape != (lay.n_dims,):
        raise ShapeError(
            must('st["lambda"]', _OWNER, f"of length {lay.n_dims} (one per dimension)", lam0)
        )
    if (lam0 <= 0).any():
        raise ValidationError(must('st["lambda"]', _OWNER, "positive", lam0))
    cluster0 = None if _is_na(st.get("cluster")) else _matrix(st["cluster"], 'st["cluster"]')
    w0 = None if _is_na(st.get("w")) else _matrix(st["w"], 'st["w"]')
    if w0 is not None and cluster0 is None:
        raise ValidationError(must('st["w"]', _OWNER, 'NA while st["cluster"] is NA', st["w"]))
    if cluster0 is not None:
        if cluster0.shape[1] < lay.n_units:
            raise ShapeError(
                must('st["cluster"]', _OWNER, f"at least {lay.n_units} columns wide", cluster0)
            )
        if w0 is not None and w0.shape != cluster0.shape:
            raise ShapeError(
                must('st["w"]', _OWNER, f'of the shape of st["cluster"] {cluster0.shape}', w0)
            )
    chosen = ties if ties is not None else st.get("ties", "random")
    check_in(chosen, "ties", _OWNER, ("random", "first"))
    return _Setup(r, beta, d, eta, tau, k, maxcat, colskip, lay, lam0, cluster0, w0, chosen)


def _matrix(value: Any, name: str) -> FloatArray:
    arr = as_float_array(value, name, _OWNER)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ShapeError(must(name, _OWNER, "a matrix with one row per cluster, or NA", arr))
    return arr.copy()


def _check_tr(tr: Any, setup: _Setup) -> tuple[FloatArray, IntArray]:
    columns = getattr(tr, "columns", None)
    if columns is not None and hasattr(tr, "to_numpy"):
        names = [str(c) for c in columns]
        if "ctrl" not in names:
            raise ValidationError(must("tr", _OWNER, "a table with a 'ctrl' column", names))
        where = names.index("ctrl")
        if where >= setup.colskip:
            raise ValidationError(
                must(
                    'st["colskip"]',
                    _OWNER,
                    f"more than the position {where} of 'ctrl'",
                    setup.colskip,
                )
            )
        values = as_float_array(tr.to_numpy(dtype=np.float64), "tr", _OWNER, ndim=2)
    else:
        where = 0
        values = as_float_array(tr, "tr", _OWNER, ndim=2)
    n_rows, n_cols = values.shape
    if n_rows == 0:
        raise ShapeError(must("tr", _OWNER, "a matrix of at least one trial", values))
    stim_end = setup.colskip + setup.lay.n_units
    if n_cols < stim_end:
        raise ShapeError(
            must(
                "tr",
                _OWNER,
                f"at least colskip + sum(dims) = {stim_end} columns wide",
                values,
            )
        )
    ctrl_f = values[:, where]
    ctrl = ctrl_f.astype(np.int64)
    bad = ~np.isin(ctrl_f, CTRL_CODES)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValidationError(
            must(f'tr[{i}, "ctrl"]', _OWNER, "one of 0, 1, 2, 3, 4, 5", ctrl_f[i])
        )
    supervised = np.isin(ctrl, (0, 1, 2))
    if supervised.any() and n_cols - stim_end < 2:
        raise ShapeError(
            must(
                "tr",
                _OWNER,
                f"{stim_end} columns plus at least 2 category units (it has supervised trials)",
                values,
            )
        )
    if setup.cluster0 is None and ctrl[0] not in (1, 4):
        raise ValidationError(
            must('tr[0, "ctrl"]', _OWNER, '1 or 4 (a reset) while st["cluster"] is NA', ctrl[0])
        )
    if setup.cluster0 is not None and setup.cluster0.shape[1] != n_cols - setup.colskip:
        raise ShapeError(
            must(
                'st["cluster"]',
                _OWNER,
                f"{n_cols - setup.colskip} columns wide (the units of tr)",
                setup.cluster0,
            )
        )
    return values, ctrl


# --------------------------------------------------------------------------- the model


def slp_sustain(
    st: Mapping[str, Any],
    tr: Any,
    xtdo: bool = False,
    *,
    ties: Literal["random", "first"] | None = None,
    seed: int | np.random.Generator | None = None,
    endorsement: Literal["catlearn", "A11"] = "catlearn",
) -> dict[str, Any]:
    """SUSTAIN as catlearn 1.1's ``slpSUSTAIN(st, tr, xtdo)`` runs it, to the last bit.

    Parameters
    ----------
    st : mapping
        catlearn's ``st`` list: ``r``, ``beta``, ``d``, ``eta``, ``tau`` (the
        parameters); ``lambda`` (one tuning per dimension); ``dims`` (units per
        stimulus dimension, 1 for a one-unit dimension; the category units are
        not counted); ``cluster`` and ``w`` (initial clusters and their weights,
        one row per cluster over all units of ``tr``, or ``None``/NaN to start
        each reset with one cluster on that trial); ``colskip`` (columns of
        ``tr`` before the stimulus, ``ctrl`` included); optional ``maxcat``
        (0: no cap on unsupervised recruits), ``k`` (the endorsement threshold,
        0.19) and ``ties``.
    tr : array-like or DataFrame, shape (n_trials, n_columns)
        The trial matrix. A plain array has ``ctrl`` in its first column; a
        DataFrame is read by column name. ``ctrl``: 0 learn, 1 reset then learn,
        2 frozen test, 3 unsupervised, 4 reset then unsupervised, 5 frozen
        unsupervised. After the ``colskip`` columns come the stimulus units
        (``sum(dims)``), then the category units (the queried dimension).
    xtdo : bool, default False
        Also return the per-trial ``xtdo`` record.
    ties : {"random", "first"}, optional
        How a tie for the winning cluster is broken (default: ``st["ties"]``,
        else catlearn's ``"random"``). The output units are always read from
        the first most active cluster, as in catlearn.
    seed : int or numpy.random.Generator, optional
        The draws of ``ties="random"``: an int gives R's stream after
        ``set.seed(seed)``; a Generator draws with numpy; None seeds R's stream
        from the operating system.
    endorsement : {"catlearn", "A11"}, default "catlearn"
        ``"catlearn"`` reports catlearn 1.1's value (always 1); ``"A11"``
        reports R / (R + k).

    Returns
    -------
    dict
        ``probs`` (n_trials, K): response probabilities over the queried
        dimension (supervised trials) or over all units (unsupervised trials),
        computed before the trial's learning; ``lambda``, ``w``, ``cluster``: the
        final state; with ``xtdo``, ``xtdo``: a dict of per-trial arrays
        ``probabilities`` (as ``probs``), ``winning`` (the 1-based cluster that
        learned, as catlearn numbers them), ``activation`` (its output after
        competition, eq. 6), ``recognition_score`` (eq. A6) and ``endorsement``.

    Raises
    ------
    ValidationError, ShapeError
        A parameter missing or out of range, ``dims``/``lambda``/``cluster``/``w``
        that do not fit together or with ``tr``, a ``ctrl`` code outside 0–5, or a
        first trial that is not a reset while no initial cluster is given.

    Examples
    --------
    >>> import numpy as np
    >>> st = {"r": 9.01245, "beta": 1.252233, "d": 16.924073, "eta": 0.092327, "tau": 0.0,
    ...       "lambda": [1, 1, 1], "dims": [2, 2, 2], "cluster": None, "w": None,
    ...       "colskip": 1}
    >>> tr = np.array([[1, 0, 1, 0, 1, 1, 0, 1, 0],
    ...                [0, 1, 0, 1, 0, 0, 1, 0, 1]])
    >>> out = slp_sustain(st, tr, ties="first")
    >>> out["probs"].round(4)
    array([[0.5   , 0.5   ],
           [0.6281, 0.3719]])
    >>> out["cluster"].shape
    (2, 8)
    """
    setup = _check_st(st, ties)
    values, ctrl = _check_tr(tr, setup)
    if not isinstance(xtdo, (bool, np.bool_)):
        raise ValidationError(must("xtdo", _OWNER, "a bool", xtdo))
    check_in(endorsement, "endorsement", _OWNER, ("catlearn", "A11"))
    rng: RRandom | np.random.Generator | None = None
    if setup.ties == "random":
        if isinstance(seed, np.random.Generator):
            rng = seed
        elif seed is None:
            rng = RRandom(int(np.random.SeedSequence().generate_state(1)[0]))
        else:
            rng = RRandom(check_int(seed, "seed", _OWNER))
    elif seed is not None and not isinstance(seed, np.random.Generator):
        check_int(seed, "seed", _OWNER)
    return _run(setup, values, ctrl, bool(xtdo), rng, endorsement)


def _run(
    s: _Setup,
    values: FloatArray,
    ctrl: IntArray,
    xtdo: bool,
    rng: RRandom | np.random.Generator | None,
    endorsement: str,
) -> dict[str, Any]:
    lay = s.lay
    n_trials, n_cols = values.shape
    n_full = n_cols - s.colskip
    stim = slice(0, lay.n_units)
    queried_sup = np.arange(lay.n_units, n_full)
    queried_unsup = np.arange(lay.n_units)

    lam = s.lam0.copy()
    cluster = None if s.cluster0 is None else s.cluster0.copy()
    w = None if s.cluster0 is None else _initial_w(s)

    probs: list[FloatArray] = []
    winning = np.zeros(n_trials, dtype=np.int64)
    activation = np.zeros(n_trials)
    recognition = np.zeros(n_trials)
    endorse = np.zeros(n_trials)

    for i in range(n_trials):
        c = int(ctrl[i])
        full = values[i, s.colskip :]
        x = full[stim]
        if c in (1, 4):
            lam = s.lam0.copy()
            cluster = full[None, :].copy() if s.cluster0 is None else s.cluster0.copy()
            w = np.zeros_like(cluster) if s.cluster0 is None else _initial_w(s)
        assert cluster is not None and w is not None  # checked: the first trial resets
        supervised = c in (0, 1, 2)
        queried = queried_sup if supervised else queried_unsup

        mu = _distances(x, cluster, lay)
        a = _activation(lam, s.r, s.beta, mu, rng)
        first = _first_max(a.act)
        outputs = w[first] * a.out[first]  # eq. 7, before any recruit
        probs.append(_softmax(outputs[queried] if supervised else outputs, s.d))

        target = full.copy()  # eq. 9, the humble teacher
        ones, zeros = full == 1, full == 0
        target[ones] = np.maximum(outputs[ones], 1.0)
        target[zeros] = np.minimum(outputs[zeros], 0.0)

        recruit = False
        if c == 0:
            q = outputs[queried]
            recruit = bool(target[queried][_first_max(q)] < 1)
            low = np.sort(q)
            recruit = recruit or bool(low[0] == low[1])
        elif c == 3:
            recruit = bool(a.act.max() < s.tau) and (s.maxcat == 0 or s.maxcat > cluster.shape[0])
        existing: int | None = None
        if recruit:
            same = np.flatnonzero(_rsum_rows(np.abs(cluster - full[None, :])) == 0)
            if same.size:
                recruit, existing = False, int(same[0])
        if recruit:
            cluster = np.vstack([cluster, full[None, :]])
            w = np.vstack([w, np.zeros((1, n_full))])
            mu = np.vstack([mu, np.zeros((1, lay.n_dims))])
            a = _activation(lam, s.r, s.beta, mu, rng)
        win = a.winner if existing is None else existing

        if c in (0, 1, 3, 4):  # eqs. 12-14, the winner only
            cluster[win, stim] = cluster[win, stim] + s.eta * (x - cluster[win, stim])
            ml = a.mu_lambda[win]
            lam = lam + (s.eta * np.exp(ml) * (1.0 + ml))
            w[win, queried] = w[win, queried] + (
                s.eta * (target[queried] - outputs[queried]) * a.out[win]
            )

        winning[i] = win + 1
        activation[i] = a.out[win]
        recognition[i] = a.rec
        endorse[i] = 1.0 if endorsement == "catlearn" else a.rec / (a.rec + s.k)

    assert cluster is not None and w is not None
    width = max(p.size for p in probs)
    table = np.full((n_trials, width), np.nan)
    for i, p in enumerate(probs):
        table[i, : p.size] = p
    result: dict[str, Any] = {"probs": table, "lambda": lam, "w": w, "cluster": cluster}
    if xtdo:
        result["xtdo"] = {
            "probabilities": table,
            "winning": winning,
            "activation": activation,
            "recognition_score": recognition,
            "endorsement": endorse,
        }
    return result


def _initial_w(s: _Setup) -> FloatArray:
    assert s.cluster0 is not None
    return np.zeros_like(s.cluster0) if s.w0 is None else s.w0.copy()
