"""``slp_sustain`` reproduces catlearn 1.1's ``slpSUSTAIN`` on catlearn's outputs.

The fixtures in ``tests/data/catlearn`` were computed by catlearn itself (R 4.2.2,
``make_fixtures.R`` there): catlearn's own unit tests (F1-F3), frozen test trials of
Shepard Types I-III (F5), the first subjects and Type VI's subjects of ``nosof94sustain``
(G1, G2; ``benchmarks/bench_catlearn.py`` checks the whole of it), three categories, a
given initial state with a reset, unsupervised learning with and without ``maxcat``,
one-unit dimensions, and ``ties = "random"`` after ``set.seed`` (G3-G10).
"""

from __future__ import annotations

import csv
import gzip
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st_

from ctxmem.exceptions import ShapeError, ValidationError
from ctxmem.sustain import RRandom, slp_sustain

DATA = Path(__file__).parents[1] / "data" / "catlearn"
FIXTURES = sorted(p.name[: -len("_meta.csv")] for p in DATA.glob("*_meta.csv"))
LOVE = {"r": 9.01245, "beta": 1.252233, "d": 16.924073, "eta": 0.092327, "tau": 0.0}
TOL = {"rtol": 1e-12, "atol": 1e-13}


def _read(path: Path) -> tuple[list[str], list[list[str]]]:
    opener: Any = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _matrix(path: Path) -> np.ndarray:
    _, rows = _read(path)
    return np.array([[float(v) for v in row] for row in rows])


def _fixture(name: str) -> tuple[dict[str, Any], np.ndarray, dict[str, Any]]:
    """(st, tr, call options) of a fixture, as catlearn was given them."""
    head, rows = _read(DATA / f"{name}_meta.csv")
    meta = dict(zip(head, rows[0], strict=True))
    dims = _matrix(DATA / f"{name}_dims.csv")[0].astype(int).tolist()
    st: dict[str, Any] = {key: float(meta[key]) for key in ("r", "beta", "d", "eta", "tau")}
    st.update(colskip=int(meta["colskip"]), maxcat=int(meta["maxcat"]), dims=dims)
    init = {key: DATA / f"{name}_init_{key}.csv" for key in ("lambda", "cluster", "w")}
    st["lambda"] = _matrix(init["lambda"])[0] if init["lambda"].exists() else [1.0] * len(dims)
    st["cluster"] = _matrix(init["cluster"]) if init["cluster"].exists() else None
    st["w"] = _matrix(init["w"]) if init["w"].exists() else None
    ties = meta.get("ties", "first") or "first"
    seed = meta.get("seed", "NA")
    options = {"ties": ties, "seed": None if seed in ("NA", "") else int(seed)}
    return st, _matrix(DATA / f"{name}_tr.csv"), options


def test_the_fixtures_are_all_there() -> None:
    assert len(FIXTURES) == 15
    assert {"F1_test_typeI", "F2_test_medin87", "G1_nosof94_first"} <= set(FIXTURES)


@pytest.mark.parametrize("name", FIXTURES)
def test_reproduces_catlearn(name: str) -> None:
    st, tr, options = _fixture(name)
    out = slp_sustain(st, tr, xtdo=True, **options)
    want = _matrix(DATA / f"{name}_xtdo.csv")
    k = want.shape[1] - 4
    x = out["xtdo"]
    np.testing.assert_allclose(out["probs"], want[:, :k], **TOL)
    np.testing.assert_array_equal(x["probabilities"], out["probs"])
    np.testing.assert_array_equal(x["winning"], want[:, k])
    np.testing.assert_allclose(x["activation"], want[:, k + 1], **TOL)
    np.testing.assert_allclose(x["recognition_score"], want[:, k + 2], **TOL)
    np.testing.assert_array_equal(x["endorsement"], want[:, k + 3])
    np.testing.assert_allclose(out["lambda"], _matrix(DATA / f"{name}_lambda.csv")[0], **TOL)
    np.testing.assert_allclose(out["cluster"], _matrix(DATA / f"{name}_cluster.csv"), **TOL)
    np.testing.assert_allclose(out["w"], _matrix(DATA / f"{name}_w.csv"), **TOL)


def test_the_random_fixture_is_decided_by_r_draws() -> None:
    """On G10 random tie-breaking changes 20 winners: the match above is R's stream."""
    st, tr, options = _fixture("G10_ties_random_frozen")
    first = slp_sustain(st, tr, xtdo=True, ties="first")["xtdo"]["winning"]
    random = slp_sustain(st, tr, xtdo=True, **options)["xtdo"]["winning"]
    assert (first != random).sum() == 20
    other = slp_sustain(st, tr, xtdo=True, ties="random", seed=4)["xtdo"]["winning"]
    assert (other != random).any()


def test_a_losing_first_cluster_gives_no_output() -> None:
    """catlearn reads the outputs from the first most active cluster, zeroed if it lost."""
    st, tr, options = _fixture("G10_ties_random_frozen")
    out = slp_sustain(st, tr, xtdo=True, **options)
    lost = out["xtdo"]["winning"][:10] == 2
    assert lost.any()
    np.testing.assert_array_equal(out["probs"][:10][lost], 1 / 8)


def test_reproduces_nosof94sustain_on_type_vi() -> None:
    """catlearn's nosof94sustain(), Type VI's 100 subjects x 256 trials: its 16 cells of the
    error table to 1e-12. Each subject starts with a reset (ctrl 1), so these rows are the
    same sub-run as in the whole matrix; ``benchmarks/bench_catlearn.py`` checks all 96
    cells of the six problems (600 subjects, 153,600 trials) the same way."""
    _, lines = _read(DATA / "G2_nosof94sustain_tr.csv.gz")
    tr = np.array([line for line in lines if line[1] == "6"], dtype=np.float64)  # cond 6
    assert tr.shape == (100 * 256, 12) and (tr[:, 0] == 1).sum() == 100  # one reset each
    st = {**LOVE, "lambda": [1, 1, 1], "dims": [2, 2, 2], "cluster": None, "w": None}
    out = slp_sustain({**st, "colskip": 4}, tr, ties="first")
    p_correct = np.where(tr[:, 10] == 1, out["probs"][:, 0], out["probs"][:, 1])
    table = _matrix(DATA / "G2_nosof94sustain_table.csv")
    cells = table[table[:, 0] == 6]
    assert cells.shape[0] == 16
    for problem, block, error in cells:
        rows = (tr[:, 1] == problem) & (tr[:, 2] == block)
        assert rows.sum() == 1600  # 100 subjects x 16 trials
        assert abs((1 - p_correct[rows]).mean() - error) < 1e-12


# --------------------------------------------------------------------------- R's generator


def test_r_random_reproduces_r() -> None:
    # values printed by R 4.2.2
    rr = RRandom(123)
    np.testing.assert_array_equal(
        [rr.uniform() for _ in range(3)],
        [0.28757752012461424, 0.78830513544380665, 0.40897692181169987],
    )
    rr = RRandom(1)
    got = [rr.index(n) + 1 for n in (3, 1, 2, 7, 100000, 2**31 - 1)]
    assert got == [1, 1, 1, 1, 43307, 554504146]
    assert RRandom(-5).sample(6, 6) == [1, 6, 4, 2, 5, 3]
    assert RRandom(2**31 - 1).sample(1000, 2) == [143, 230]


def test_r_random_checks_its_arguments() -> None:
    with pytest.raises(ValidationError, match="'seed' parameter of RRandom"):
        RRandom(1.5)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'n' parameter of RRandom.index"):
        RRandom(1).index(0)
    with pytest.raises(ValidationError, match="'size' parameter of RRandom.sample"):
        RRandom(1).sample(3, 4)


# --------------------------------------------------------------------------- the interface


def _type_i() -> tuple[dict[str, Any], np.ndarray]:
    st, tr, _ = _fixture("F1_test_typeI")
    return st, tr


def test_without_xtdo_there_is_no_xtdo() -> None:
    st, tr = _type_i()
    out = slp_sustain(st, tr, ties="first")
    assert set(out) == {"probs", "lambda", "w", "cluster"}
    np.testing.assert_allclose(out["probs"].sum(axis=1), 1.0, rtol=1e-15)


def test_a_data_frame_is_read_by_column_name() -> None:
    st, tr = _type_i()
    names = ["ctrl", "cond", "blk", "stim", "x1", "x2", "y1", "y2", "z1", "z2", "t1", "t2"]
    frame = pd.DataFrame(tr, columns=names)
    moved = frame[["cond", "ctrl", "blk", "stim", *names[4:]]]  # ctrl in the second column
    want = slp_sustain(st, tr, ties="first")["probs"]
    np.testing.assert_array_equal(slp_sustain(st, moved, ties="first")["probs"], want)
    with pytest.raises(ValidationError, match="'ctrl' column"):
        slp_sustain(st, frame.rename(columns={"ctrl": "control"}), ties="first")


def test_ties_come_from_st_or_the_argument() -> None:
    st, tr = _type_i()
    a = slp_sustain({**st, "ties": "first"}, tr)
    b = slp_sustain(st, tr, ties="first")
    np.testing.assert_array_equal(a["probs"], b["probs"])


def test_a_numpy_generator_breaks_ties_reproducibly() -> None:
    st, tr, _ = _fixture("G10_ties_random_frozen")
    runs = [
        slp_sustain(st, tr, xtdo=True, ties="random", seed=np.random.default_rng(5))["xtdo"]
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0]["winning"], runs[1]["winning"])
    assert set(runs[0]["winning"][:10]) == {1, 2}


def test_endorsement_a11() -> None:
    st, tr = _type_i()
    x = slp_sustain({**st, "k": 0.3}, tr, xtdo=True, ties="first", endorsement="A11")["xtdo"]
    rec = x["recognition_score"]
    np.testing.assert_allclose(x["endorsement"], rec / (rec + 0.3), rtol=1e-15)
    assert np.all(slp_sustain(st, tr, xtdo=True, ties="first")["xtdo"]["endorsement"] == 1)


def test_the_inputs_are_not_changed() -> None:
    st, tr, _ = _fixture("G4_init_state")
    before = {key: np.array(st[key], copy=True) for key in ("lambda", "cluster", "w")}
    tr_before = tr.copy()
    slp_sustain(st, tr, ties="first")
    for key, value in before.items():
        np.testing.assert_array_equal(st[key], value)
    np.testing.assert_array_equal(tr, tr_before)


_BAD_ST: list[tuple[dict[str, Any], str]] = [
    ({"r": 0.0}, """'st["r"]' parameter of slp_sustain must be a number in (0"""),
    ({"eta": "fast"}, """'st["eta"]' parameter of slp_sustain must be a real number"""),
    ({"tau": -0.1}, """'st["tau"]' parameter"""),
    ({"dims": [2, 0, 2]}, """'st["dims"]' parameter of slp_sustain must be a non-empty vector"""),
    ({"dims": []}, """'st["dims"]' parameter"""),
    ({"lambda": [1, 1]}, """'st["lambda"]' parameter of slp_sustain must be of length 3"""),
    ({"lambda": [1, -1, 1]}, """'st["lambda"]' parameter of slp_sustain must be positive"""),
    ({"maxcat": -1}, """'st["maxcat"]' parameter"""),
    ({"colskip": 0}, """'st["colskip"]' parameter"""),
    ({"k": 0}, """'st["k"]' parameter"""),
    ({"ties": "last"}, "'ties' parameter of slp_sustain must be one of"),
    ({"w": np.zeros((1, 8))}, """'st["w"]' parameter of slp_sustain must be NA while"""),
    ({"cluster": np.zeros((2, 8)), "w": np.zeros((1, 8))}, """must be of the shape of st["""),
    (
        {"cluster": np.zeros((2, 5))},
        """'st["cluster"]' parameter of slp_sustain must be at least 6""",
    ),
    (
        {"cluster": np.zeros((2, 7))},
        """'st["cluster"]' parameter of slp_sustain must be 8 columns""",
    ),
]


@pytest.mark.parametrize(("change", "message"), _BAD_ST)
def test_bad_st_is_refused(change: dict[str, Any], message: str) -> None:
    st, tr = _type_i()
    ties = None if "ties" in change else "first"
    with pytest.raises(ValidationError, match=re.escape(message)):
        slp_sustain({**st, **change}, tr, ties=ties)


def test_a_missing_key_is_named() -> None:
    st, tr = _type_i()
    for key in ("r", "beta", "d", "eta", "tau", "lambda", "colskip"):
        partial = {k: v for k, v in st.items() if k != key}
        with pytest.raises(ValidationError, match=f"with the key '{key}'"):
            slp_sustain(partial, tr, ties="first")
    with pytest.raises(ValidationError, match="'st' parameter of slp_sustain must be a mapping"):
        slp_sustain([1, 2], tr)  # type: ignore[arg-type]


def test_bad_trials_are_refused() -> None:
    st, tr = _type_i()
    bad = tr.copy()
    bad[3, 0] = 7
    with pytest.raises(ValidationError, match=re.escape("""'tr[3, "ctrl"]' parameter""")):
        slp_sustain(st, bad, ties="first")
    no_reset = tr.copy()
    no_reset[0, 0] = 0
    with pytest.raises(
        ValidationError, match=re.escape("""must be 1 or 4 (a reset) while st["cluster"] is NA""")
    ):
        slp_sustain(st, no_reset, ties="first")
    with pytest.raises(ShapeError, match="at least 2 category units"):
        slp_sustain(st, tr[:, :11], ties="first")
    with pytest.raises(ShapeError, match="colskip \\+ sum\\(dims\\) = 10"):
        slp_sustain(st, tr[:, :9], ties="first")
    with pytest.raises(ShapeError, match="at least one trial"):
        slp_sustain(st, tr[:0], ties="first")
    nan = tr.copy()
    nan[2, 5] = np.nan
    with pytest.raises(ValidationError, match="'tr'.*free of NaN"):
        slp_sustain(st, nan, ties="first")
    with pytest.raises(ValidationError, match="'xtdo' parameter"):
        slp_sustain(st, tr, xtdo="yes")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'seed' parameter"):
        slp_sustain(st, tr, ties="random", seed="s")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="'endorsement' parameter"):
        slp_sustain(st, tr, endorsement="A6")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- properties


@st_.composite
def _shj_trials(draw: st_.DrawFn) -> np.ndarray:
    """A Shepard-style trial matrix: colskip 1, three binary dimensions, two categories."""
    n = draw(st_.integers(2, 40))
    stims = draw(st_.lists(st_.integers(0, 7), min_size=n, max_size=n))
    cats = draw(st_.lists(st_.integers(0, 1), min_size=8, max_size=8))
    rows = []
    for i, s in enumerate(stims):
        bits = [(s >> 2) & 1, (s >> 1) & 1, s & 1]
        x = [v for b in bits for v in (1 - b, b)]
        t = [1 - cats[s], cats[s]]
        rows.append([1 if i == 0 else 0, *x, *t])
    return np.array(rows, dtype=float)


_PARAMS = st_.fixed_dictionaries(
    {
        "r": st_.floats(0.5, 12),
        "beta": st_.floats(0.5, 8),
        "d": st_.floats(0.5, 20),
        "eta": st_.floats(0.01, 0.3),
    }
)


def _st(params: dict[str, float]) -> dict[str, Any]:
    return {**params, "tau": 0.0, "lambda": [1, 1, 1], "dims": [2, 2, 2], "colskip": 1}


@settings(max_examples=40)
@given(tr=_shj_trials(), params=_PARAMS)
def test_frozen_trials_change_nothing(tr: np.ndarray, params: dict[str, float]) -> None:
    st = _st(params)
    learned = slp_sustain(st, tr, ties="first")
    test = tr.copy()
    test[:, 0] = 2
    both = slp_sustain(st, np.vstack([tr, test]), ties="first")
    for key in ("lambda", "w", "cluster"):
        np.testing.assert_array_equal(both[key], learned[key])
    np.testing.assert_array_equal(both["probs"][: tr.shape[0]], learned["probs"])
    np.testing.assert_allclose(both["probs"].sum(axis=1), 1.0, rtol=1e-12)


@settings(max_examples=40)
@given(tr=_shj_trials(), tail=_shj_trials(), params=_PARAMS)
def test_a_reset_starts_afresh(tr: np.ndarray, tail: np.ndarray, params: dict[str, float]) -> None:
    st = _st(params)
    joined = slp_sustain(st, np.vstack([tr, tail]), ties="first")
    alone = slp_sustain(st, tail, ties="first")
    for key in ("lambda", "w", "cluster"):
        np.testing.assert_array_equal(joined[key], alone[key])
    np.testing.assert_array_equal(joined["probs"][tr.shape[0] :], alone["probs"])


@settings(max_examples=40)
@given(tr=_shj_trials(), params=_PARAMS)
def test_clusters_are_never_duplicated(tr: np.ndarray, params: dict[str, float]) -> None:
    out = slp_sustain(_st(params), tr, ties="first")
    cluster = out["cluster"]
    assert cluster.shape[0] == np.unique(cluster, axis=0).shape[0]
    assert out["w"].shape == cluster.shape


def test_supervised_and_unsupervised_trials_in_one_matrix() -> None:
    """Rows of different widths (2 category units, 8 units in all) are padded with NaN."""
    st, tr = _type_i()
    mixed = tr[:6].copy()
    mixed[3:, 0] = 3  # unsupervised: the response runs over all 8 units
    out = slp_sustain(st, mixed, ties="first")
    assert out["probs"].shape == (6, 8)
    assert np.isnan(out["probs"][:3, 2:]).all()
    np.testing.assert_allclose(out["probs"][3:].sum(axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.nansum(out["probs"][:3], axis=1), 1.0, rtol=1e-12)


def test_ctrl_must_lie_before_the_stimulus() -> None:
    st, tr = _type_i()
    names = ["cond", "blk", "stim", "x1", "ctrl", "x2", "y1", "y2", "z1", "z2", "t1", "t2"]
    frame = pd.DataFrame(tr, columns=names)
    with pytest.raises(ValidationError, match=re.escape("""'st["colskip"]' parameter""")):
        slp_sustain(st, frame, ties="first")
