"""The Shepard, Hovland & Jenkins (1961) benchmark of SUSTAIN: ``ctxmem bench shj``.

Six problems split the eight stimuli of three binary dimensions into two
categories of four. People learn them in the order I < II < {III, IV, V} < VI;
SUSTAIN reproduces that order with one set of parameters (Love, Medin &
Gureckis 2004). The procedure is Nosofsky et al.'s (1994) replication:

- a block presents the 8 stimuli once each, in a new random order;
- up to 32 blocks; a subject who responds correctly throughout 4 consecutive
  blocks has learned, and scores no error in the blocks left;
- the subject's response on each trial is sampled from SUSTAIN's response
  probabilities (computed before that trial's learning), and errors are counted
  from those sampled responses;
- the 32 block error proportions are averaged in pairs into 16 blocks of 16
  trials and compared with the human proportions (RMSE over the 6 × 16 cells).

Simulated subjects are independent, so :func:`simulate_shj_batch` runs them all
at once, one vectorised trial at a time, with the pure functions of
:mod:`ctxmem.sustain`; :func:`simulate_shj_loop` runs the same plan through the
per-trial :class:`~ctxmem.sustain.Sustain` learner and gives the same responses.

References
----------
.. [1] R. N. Shepard, C. I. Hovland, H. M. Jenkins, "Learning and memorization of
   classifications", Psychological Monographs 75(13), 1961.
.. [2] R. M. Nosofsky, M. A. Gluck, T. J. Palmeri, S. C. McKinley, P. Glauthier,
   "Comparing models of rule-based classification learning: A replication and
   extension of Shepard, Hovland, and Jenkins (1961)", Memory & Cognition 22(3), 1994.
.. [3] B. C. Love, D. L. Medin, T. M. Gureckis, "SUSTAIN: A Network Model of
   Category Learning", Psychological Review 111(2), 2004.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Final, Literal

import numpy as np

from ctxmem._typing import BoolArray, FloatArray, IntArray
from ctxmem._validation import check_in, check_int, must
from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.sustain import (
    DimensionLayout,
    Sustain,
    SustainParams,
    cluster_activations,
    competition_outputs,
    dimension_distances,
    humble_targets,
    lambda_step,
    position_step,
    response_probabilities,
    winning_cluster,
)

__all__ = [
    "SHJ_CATEGORIES",
    "SHJ_STIMULI",
    "SHJ_TYPES",
    "ShjPlan",
    "ShjReport",
    "ShjRun",
    "load_nosofsky1994",
    "make_shj_plan",
    "run_shj",
    "simulate_shj_batch",
    "simulate_shj_loop",
]

#: Problem names, in the order of :data:`SHJ_CATEGORIES` rows.
SHJ_TYPES: Final = ("I", "II", "III", "IV", "V", "VI")

#: Blocks at most, blocks of 8 trials, and error-free blocks in a row that end learning.
N_BLOCKS: Final = 32
BLOCK_SIZE: Final = 8
CRITERION_BLOCKS: Final = 4


def _stimuli() -> FloatArray:
    bits = np.array([[(s >> 2) & 1, (s >> 1) & 1, s & 1] for s in range(8)], dtype=np.int64)
    units = np.zeros((8, 6), dtype=np.float64)
    for j in range(3):  # value 0 -> units (1, 0), value 1 -> units (0, 1)
        units[np.arange(8), 2 * j + bits[:, j]] = 1.0
    return units


#: The 8 stimuli (binary dimensions d1 d2 d3 = 000, 001, …, 111), one-hot: shape (8, 6).
SHJ_STIMULI: Final[FloatArray] = _stimuli()

#: Category (0 or 1) of each stimulus in each problem, shape (6, 8); rows I … VI.
#: I: d1. II: d1 XOR d2. III, IV, V: rule-plus-exception structures (IV: the
#: prototype structure, within one feature of 000 or of 111). VI: parity.
SHJ_CATEGORIES: Final[IntArray] = np.array(
    [
        [0, 0, 0, 0, 1, 1, 1, 1],
        [0, 0, 1, 1, 1, 1, 0, 0],
        [0, 0, 0, 1, 1, 0, 1, 1],
        [0, 0, 0, 1, 0, 1, 1, 1],
        [0, 0, 0, 1, 1, 1, 1, 0],
        [0, 1, 1, 0, 1, 0, 0, 1],
    ],
    dtype=np.int64,
)

_LAYOUT: Final = DimensionLayout.parse([2, 2, 2])


def load_nosofsky1994() -> FloatArray:
    """The human error proportions of Nosofsky et al. (1994), shape (6, 16), rows I … VI.

    Mean proportion of errors in each of the first 16 blocks of 16 trials: the
    table Love et al. (2004) fit; shipped as
    ``ctxmem/data/nosofsky1994.csv``.
    """
    text = resources.files("ctxmem").joinpath("data/nosofsky1994.csv").read_text("utf-8")
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    table = {r.split(",")[0]: [float(v) for v in r.split(",")[1:]] for r in rows[1:]}
    out = np.array([table[t] for t in SHJ_TYPES], dtype=np.float64)
    if out.shape != (6, 16):  # pragma: no cover - guards a damaged installation
        raise ShapeError(f"ctxmem/data/nosofsky1994.csv holds a table of shape {out.shape}")
    return out


# --------------------------------------------------------------------------- plans


@dataclass(frozen=True)
class ShjPlan:
    """What chance decides for each simulated subject, drawn before the run.

    Attributes
    ----------
    types : IntArray, shape (S,)
        Problem of each subject, 0 … 5 for I … VI.
    orders : IntArray, shape (S, 32, 8)
        Stimulus index (row of :data:`SHJ_STIMULI`) of each trial of each block.
    uniforms : FloatArray, shape (S, 32, 8)
        The uniform draw of each trial's response: category 0 when below P(0).
    """

    types: IntArray
    orders: IntArray
    uniforms: FloatArray

    @property
    def n_subjects(self) -> int:
        """Number of subjects S."""
        return int(self.types.shape[0])

    def subset(self, rows: Any) -> ShjPlan:
        """The plan of some subjects only."""
        idx = np.asarray(rows, dtype=np.int64)
        return ShjPlan(self.types[idx], self.orders[idx], self.uniforms[idx])


def make_shj_plan(
    n_per_type: int, seed: int | np.random.Generator | None = 0, types: Any = None
) -> ShjPlan:
    """Draw block orders and response draws for ``n_per_type`` subjects of each type.

    Parameters
    ----------
    n_per_type : int
        Subjects per problem (≥ 1).
    seed : int or Generator
        One generator draws the whole plan, so the same seed gives the same run.
    types : sequence of int, optional
        The problems to include (0 … 5); default all six.

    Raises
    ------
    ValidationError
        ``n_per_type`` < 1, or a type outside 0 … 5.
    """
    owner = "make_shj_plan"
    n = check_int(n_per_type, "n_per_type", owner, low=1)
    chosen = list(range(6)) if types is None else list(types)
    for t in chosen:
        check_in(t, "types", owner, list(range(6)))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    kinds = np.repeat(np.asarray(chosen, dtype=np.int64), n)
    s = kinds.shape[0]
    orders = np.argsort(rng.random((s, N_BLOCKS, BLOCK_SIZE)), axis=-1).astype(np.int64)
    uniforms = rng.random((s, N_BLOCKS, BLOCK_SIZE))
    return ShjPlan(kinds, orders, uniforms)


# --------------------------------------------------------------------------- engines


@dataclass(frozen=True)
class ShjRun:
    """The outcome for each subject of a plan.

    Attributes
    ----------
    errors : IntArray, shape (S, 32)
        Sampled errors in each block (0 after the learning criterion).
    expected_errors : FloatArray, shape (S, 32)
        Sum over the block of 1 − P(correct) (0 after the criterion).
    n_clusters : IntArray, shape (S,)
        Clusters at the end.
    blocks_run : IntArray, shape (S,)
        Blocks actually presented.
    lambdas : FloatArray, shape (S, 3)
        Final tunings.
    """

    errors: IntArray
    expected_errors: FloatArray
    n_clusters: IntArray
    blocks_run: IntArray
    lambdas: FloatArray


def _check_plan(plan: Any, owner: str) -> ShjPlan:
    if not isinstance(plan, ShjPlan):
        raise ValidationError(must("plan", owner, "a ShjPlan", plan))
    return plan


def _check_params(params: Any, owner: str) -> SustainParams:
    if params is None:
        return SustainParams()
    if not isinstance(params, SustainParams):
        raise ValidationError(must("params", owner, "a SustainParams or None", params))
    return params


def simulate_shj_loop(plan: ShjPlan, params: SustainParams | None = None) -> ShjRun:
    """Run a plan subject by subject through :class:`~ctxmem.sustain.Sustain` (the reference)."""
    plan = _check_plan(plan, "simulate_shj_loop")
    params = _check_params(params, "simulate_shj_loop")
    s = plan.n_subjects
    errors = np.zeros((s, N_BLOCKS), dtype=np.int64)
    expected = np.zeros((s, N_BLOCKS), dtype=np.float64)
    n_clusters = np.zeros(s, dtype=np.int64)
    blocks_run = np.zeros(s, dtype=np.int64)
    lambdas = np.zeros((s, 3), dtype=np.float64)
    for i in range(s):
        model = Sustain(params, dims=[2, 2, 2], labels=[0, 1])
        cats = SHJ_CATEGORIES[plan.types[i]]
        streak = 0
        for b in range(N_BLOCKS):
            if streak >= CRITERION_BLOCKS:
                break
            blocks_run[i] = b + 1
            for j in range(BLOCK_SIZE):
                stim = int(plan.orders[i, b, j])
                y = int(cats[stim])
                proba = model.learn_one(SHJ_STIMULI[stim], y).proba
                response = 0 if plan.uniforms[i, b, j] < proba[0] else 1
                errors[i, b] += int(response != y)
                expected[i, b] += 1.0 - proba[y]
            streak = streak + 1 if errors[i, b] == 0 else 0
        n_clusters[i] = model.n_clusters_
        lambdas[i] = model.lambdas_
    return ShjRun(errors, expected, n_clusters, blocks_run, lambdas)


@dataclass
class _Batch:
    """The network state of S subjects; clusters padded to a common capacity."""

    positions: FloatArray  # (S, cap, 6)
    weights: FloatArray  # (S, cap, 2)
    labels: IntArray  # (S, cap), -1 for padding
    n: IntArray  # (S,) clusters in use
    lambdas: FloatArray  # (S, 3)

    def grow(self, need: int) -> None:
        cap = self.positions.shape[1]
        if need <= cap:
            return
        extra = max(need, 2 * cap) - cap
        s = self.n.shape[0]
        self.positions = np.concatenate([self.positions, np.zeros((s, extra, 6))], axis=1)
        self.weights = np.concatenate([self.weights, np.zeros((s, extra, 2))], axis=1)
        pad = np.full((s, extra), -1, dtype=np.int64)
        self.labels = np.concatenate([self.labels, pad], axis=1)


def _forward_batch(
    x: FloatArray, positions: FloatArray, n: IntArray, lambdas: FloatArray, p: SustainParams
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """μ (S, K, 3), A (S, K) and H_out (S, K); padding clusters get A = 0 and never win."""
    mu = dimension_distances(x, positions, _LAYOUT.membership)
    act = cluster_activations(mu, lambdas, p.r)
    valid = np.arange(positions.shape[1])[None, :] < n[:, None]
    act = np.where(valid, act, 0.0)
    return mu, act, competition_outputs(act, p.beta)


def simulate_shj_batch(plan: ShjPlan, params: SustainParams | None = None) -> ShjRun:
    """Run every subject of a plan at once, one vectorised trial at a time.

    The same algebra as :class:`~ctxmem.sustain.Sustain` (the shared pure
    functions), with the same conventions: ties (within ``TIE_RTOL``) to the earliest cluster, the
    recruit wins after recruitment, winner-only updates.
    """
    plan = _check_plan(plan, "simulate_shj_batch")
    p = _check_params(params, "simulate_shj_batch")
    s = plan.n_subjects
    rows = np.arange(s)
    cap = 8
    st = _Batch(
        positions=np.zeros((s, cap, 6)),
        weights=np.zeros((s, cap, 2)),
        labels=np.full((s, cap), -1, dtype=np.int64),
        n=np.zeros(s, dtype=np.int64),
        lambdas=np.ones((s, 3)),
    )
    errors = np.zeros((s, N_BLOCKS), dtype=np.int64)
    expected = np.zeros((s, N_BLOCKS), dtype=np.float64)
    blocks_run = np.zeros(s, dtype=np.int64)
    streak = np.zeros(s, dtype=np.int64)
    cats = SHJ_CATEGORIES[plan.types]  # (S, 8)
    for b in range(N_BLOCKS):
        live_rows = np.flatnonzero(streak < CRITERION_BLOCKS)
        if live_rows.size == 0:
            break
        blocks_run[live_rows] = b + 1
        for j in range(BLOCK_SIZE):
            _batch_trial(st, plan, cats, b, j, live_rows, p, errors, expected)
        done_block = errors[rows, b] == 0
        streak[live_rows] = np.where(done_block[live_rows], streak[live_rows] + 1, 0)
    return ShjRun(errors, expected, st.n.copy(), blocks_run, st.lambdas.copy())


def _batch_trial(
    st: _Batch,
    plan: ShjPlan,
    cats: IntArray,
    b: int,
    j: int,
    live: IntArray,
    p: SustainParams,
    errors: IntArray,
    expected: FloatArray,
) -> None:
    """One trial for the subjects in ``live`` (row indices), updating ``st`` in place."""
    m = live.shape[0]
    loc = np.arange(m)
    stim = plan.orders[live, b, j]
    x = SHJ_STIMULI[stim]  # (m, 6)
    y = cats[live, stim]  # (m,)
    n = st.n[live]
    k = max(int(n.max()), 1)
    pos = st.positions[live, :k]
    lam = st.lambdas[live]
    w_all = st.weights[live, :k]
    mu, act, hout = _forward_batch(x, pos, n, lam, p)
    win = winning_cluster(act)  # ties go to the earliest cluster
    outputs = hout[loc, win, None] * w_all[loc, win]
    proba = response_probabilities(outputs, p.d)  # (m, 2)
    response = np.where(plan.uniforms[live, b, j] < proba[:, 0], 0, 1)
    errors[live, b] += (response != y).astype(np.int64)
    expected[live, b] += 1.0 - proba[loc, y]

    recruit = (n == 0) | (st.labels[live, win] != y) | (act[loc, win] < p.tau)
    mu_win = mu[loc, win]
    hout_win = hout[loc, win]
    if recruit.any():
        rl = np.flatnonzero(recruit)  # local rows
        rg = live[rl]  # global rows
        slot = st.n[rg]
        st.grow(int(slot.max()) + 1)
        st.positions[rg, slot] = x[rl]
        st.weights[rg, slot] = 0.0
        st.labels[rg, slot] = y[rl]
        st.n[rg] = slot + 1
        k2 = int(slot.max()) + 1
        mu_r, _, hout_r = _forward_batch(x[rl], st.positions[rg, :k2], st.n[rg], st.lambdas[rg], p)
        win = win.copy()
        win[rl] = slot  # the recruit is the winner
        mu_win[rl] = mu_r[np.arange(rl.shape[0]), slot]
        hout_win[rl] = hout_r[np.arange(rl.shape[0]), slot]
        outputs[rl] = hout_win[rl, None] * st.weights[rg, slot]
    correct: BoolArray = np.arange(2)[None, :] == y[:, None]
    targets = humble_targets(outputs, correct)
    st.positions[live, win] = position_step(st.positions[live, win], x, p.eta)
    st.lambdas[live] = lambda_step(lam, mu_win, p.eta)
    st.weights[live, win] = st.weights[live, win] + p.eta * (targets - outputs) * hout_win[:, None]


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class ShjReport:
    """Learning curves, fit and cluster counts of one benchmark run.

    Attributes
    ----------
    curves : FloatArray, shape (6, 16)
        Error proportion (sampled responses) per block of 16 trials, rows I … VI.
    expected_curves : FloatArray, shape (6, 16)
        The same from 1 − P(correct) instead of sampled responses.
    human : FloatArray, shape (6, 16)
        Nosofsky et al. (1994).
    rmse : float
        Root mean squared difference between ``curves`` and ``human`` over the 96 cells.
    rmse_expected : float
        The same for ``expected_curves``.
    cluster_mode, cluster_mean : tuple of 6
        Modal (smallest among ties) and mean final number of clusters per type.
    seconds : float
        Wall time of the simulation.
    """

    n_per_type: int
    seed: int
    engine: str
    params: SustainParams
    curves: FloatArray
    expected_curves: FloatArray
    human: FloatArray
    rmse: float
    rmse_expected: float
    cluster_mode: tuple[int, ...]
    cluster_mean: tuple[float, ...]
    seconds: float
    order: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict[str, Any]:
        """The report as plain JSON-serialisable data."""
        return {
            "benchmark": "shj",
            "subjects_per_type": self.n_per_type,
            "seed": self.seed,
            "engine": self.engine,
            "params": self.params.as_dict(),
            "types": list(SHJ_TYPES),
            "error_curves": np.round(self.curves, 6).tolist(),
            "expected_error_curves": np.round(self.expected_curves, 6).tolist(),
            "human_nosofsky1994": self.human.tolist(),
            "rmse": round(self.rmse, 6),
            "rmse_expected": round(self.rmse_expected, 6),
            "order_by_total_errors": list(self.order),
            "clusters_mode": list(self.cluster_mode),
            "clusters_mean": [round(v, 3) for v in self.cluster_mean],
            "seconds": round(self.seconds, 3),
        }

    def format_text(self) -> str:
        """A printable table."""
        lines = [
            f"SUSTAIN on Shepard, Hovland & Jenkins (1961): {self.n_per_type} simulated "
            f"subjects per type, seed {self.seed}, engine {self.engine}",
            "r={r:g} beta={beta:g} d={d:g} eta={eta:g} tau={tau:g}".format(**self.params.as_dict()),
            "error proportion per block of 16 trials (model row, then Nosofsky et al. 1994)",
            "type  " + " ".join(f"{i:>5d}" for i in range(1, 17)),
        ]
        for t, name in enumerate(SHJ_TYPES):
            lines.append(f"{name:<5} " + " ".join(f"{v:5.3f}" for v in self.curves[t]))
            lines.append("human " + " ".join(f"{v:5.3f}" for v in self.human[t]))
        lines.append(f"RMSE vs Nosofsky et al. (1994), 96 cells: {self.rmse:.4f}")
        lines.append(f"RMSE of expected errors (1 - P(correct)): {self.rmse_expected:.4f}")
        lines.append("order by total errors: " + " < ".join(self.order))
        lines.append(
            "clusters (mode): "
            + ", ".join(f"{n}={c}" for n, c in zip(SHJ_TYPES, self.cluster_mode, strict=True))
        )
        lines.append(
            "clusters (mean): "
            + ", ".join(f"{n}={c:.2f}" for n, c in zip(SHJ_TYPES, self.cluster_mean, strict=True))
        )
        lines.append(f"seconds: {self.seconds:.3f}")
        return "\n".join(lines)


def _paired_curves(per_block: FloatArray, types: IntArray) -> FloatArray:
    """Mean over subjects of each type, then pairs of 8-trial blocks -> 16 blocks of 16."""
    out = np.zeros((6, N_BLOCKS // 2))
    for t in range(6):
        mean = per_block[types == t].mean(axis=0) / BLOCK_SIZE
        out[t] = mean.reshape(-1, 2).mean(axis=1)
    return out


def run_shj(
    n_per_type: int,
    seed: int = 0,
    params: SustainParams | None = None,
    engine: Literal["batch", "loop"] = "batch",
) -> ShjReport:
    """Simulate ``n_per_type`` subjects on each of the six problems and score the fit.

    Raises
    ------
    ValidationError
        ``n_per_type`` < 1, a negative ``seed``, or an unknown ``engine``.
    """
    owner = "run_shj"
    n = check_int(n_per_type, "n_per_type", owner, low=1)
    sd = check_int(seed, "seed", owner, low=0)
    eng = check_in(engine, "engine", owner, ["batch", "loop"])
    p = _check_params(params, owner)
    plan = make_shj_plan(n, sd)
    start = time.perf_counter()
    run = simulate_shj_batch(plan, p) if eng == "batch" else simulate_shj_loop(plan, p)
    seconds = time.perf_counter() - start
    human = load_nosofsky1994()
    curves = _paired_curves(run.errors.astype(np.float64), plan.types)
    expected = _paired_curves(run.expected_errors, plan.types)
    totals = curves.sum(axis=1)
    order = tuple(SHJ_TYPES[t] for t in np.argsort(totals, kind="stable"))
    modes = tuple(int(np.argmax(np.bincount(run.n_clusters[plan.types == t]))) for t in range(6))
    means = tuple(float(run.n_clusters[plan.types == t].mean()) for t in range(6))
    return ShjReport(
        n_per_type=n,
        seed=sd,
        engine=str(eng),
        params=p,
        curves=curves,
        expected_curves=expected,
        human=human,
        rmse=float(np.sqrt(np.mean((curves - human) ** 2))),
        rmse_expected=float(np.sqrt(np.mean((expected - human) ** 2))),
        cluster_mode=modes,
        cluster_mean=means,
        seconds=seconds,
        order=order,
    )


#: The most subjects per type ``ctxmem bench shj`` simulates (about 3 s per 1000 on a laptop).
MAX_SUBJECTS = 100_000
