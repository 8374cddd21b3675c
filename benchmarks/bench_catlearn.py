"""Time ``slp_sustain`` on catlearn's ``nosof94sustain`` trials, beside catlearn itself.

Run from the repository root::

    .venv/bin/python benchmarks/bench_catlearn.py
    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_catlearn.py
    .venv/bin/python benchmarks/bench_catlearn.py --r          # catlearn too (R, in the same run)
    CATLEARN_R=/path/to/catlearn/R .venv/bin/python benchmarks/bench_catlearn.py --r
    .venv/bin/python benchmarks/bench_catlearn.py --problems 6 --repeats 1   # a quick look

The trial matrix is the one ``nosof94sustain()`` builds (600 subjects x 256 trials,
153,600 rows; ``tests/data/catlearn/G2_nosof94sustain_tr.csv.gz``). It prints the median
wall time of ``--repeats`` runs of ``slp_sustain(st, tr, ties="first")`` and, with ``--r``,
of ``--r-repeats`` runs of catlearn's ``slpSUSTAIN`` on the same matrix
(``library(catlearn)``, or the R sources in ``$CATLEARN_R``), and checks that the two give
the same probabilities.

It also checks the result against catlearn's own: the mean error of every cell (problem x
block of 16 trials, 100 subjects) of ``nosof94sustain()``'s 96-cell error table, as
catlearn 1.1 computed it (``G2_nosof94sustain_table.csv``), within 1e-12, and exits with
status 1 where a cell differs. ``--problems`` keeps the subjects of some problems only (each
subject starts with a reset, so their rows are the same sub-run of the full matrix, and
their cells of the table are checked the same way); the test suite checks Type VI's.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import machine

from ctxmem.sustain import slp_sustain

DATA = Path(__file__).parents[1] / "tests" / "data" / "catlearn"
TRIALS = DATA / "G2_nosof94sustain_tr.csv.gz"
TABLE = DATA / "G2_nosof94sustain_table.csv"
ST = {
    "r": 9.01245,
    "beta": 1.252233,
    "d": 16.924073,
    "eta": 0.092327,
    "tau": 0.0,
    "lambda": [1.0, 1.0, 1.0],
    "dims": [2, 2, 2],
    "cluster": None,
    "w": None,
    "colskip": 4,
}

R_SCRIPT = """
src <- Sys.getenv("CATLEARN_R")
if (nzchar(src)) source(file.path(src, "slpSUSTAIN.R")) else library(catlearn)
tr <- as.matrix(read.csv(gzfile("{trials}")))
st <- list(r = 9.01245, beta = 1.252233, d = 16.924073, eta = 0.092327, tau = 0.0,
           lambda = c(1, 1, 1), dims = c(2, 2, 2), cluster = NA, w = NA, colskip = 4)
times <- c()
for (i in 1:{repeats}) {{
  t <- system.time(out <- slpSUSTAIN(st, tr, ties = "first"))
  times <- c(times, t[["elapsed"]])
}}
write.csv(out$probs, "{probs}", row.names = FALSE)
cat(median(times), "\\n")
"""


def load(problems: list[int] | None = None) -> np.ndarray:
    """The trial matrix, or the rows of the subjects of ``problems`` (column ``cond``)."""
    with gzip.open(TRIALS, "rt", newline="") as fh:
        rows = list(csv.reader(fh))
    tr = np.array(rows[1:], dtype=np.float64)
    return tr if problems is None else tr[np.isin(tr[:, 1], problems)]


def check_table(tr: np.ndarray, probs: np.ndarray) -> tuple[int, float]:
    """(cells checked, largest difference) of the mean errors against catlearn's table.

    A cell is one problem's block of 16 trials over its 100 subjects; P(error) of a trial is
    1 - P(the trial's category) (column ``t1``: 1 for category 1).
    """
    with TABLE.open(newline="") as fh:
        table = np.array(list(csv.reader(fh))[1:], dtype=np.float64)
    p_correct = np.where(tr[:, 10] == 1, probs[:, 0], probs[:, 1])
    cells, worst = 0, 0.0
    for problem, block, error in table:
        rows = (tr[:, 1] == problem) & (tr[:, 2] == block)
        if not rows.any():
            continue
        if rows.sum() != 1600:  # 100 subjects x 16 trials
            raise SystemExit(f"problem {problem:.0f}, block {block:.0f}: {rows.sum()} trials")
        worst = max(worst, abs(float((1 - p_correct[rows]).mean()) - error))
        cells += 1
    return cells, worst


def time_python(tr: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    times, probs = [], np.zeros(0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        probs = slp_sustain(ST, tr, ties="first")["probs"]
        times.append(time.perf_counter() - t0)
    return statistics.median(times), probs


def time_r(repeats: int) -> tuple[float, np.ndarray]:
    with tempfile.TemporaryDirectory() as tmp:
        probs_path = Path(tmp) / "probs.csv"
        script = Path(tmp) / "run.R"
        script.write_text(R_SCRIPT.format(trials=TRIALS, repeats=repeats, probs=probs_path))
        done = subprocess.run(
            ["Rscript", str(script)], capture_output=True, text=True, check=True, env=os.environ
        )
        seconds = float(done.stdout.split()[-1])
        with probs_path.open(newline="") as fh:
            probs = np.array(list(csv.reader(fh))[1:], dtype=np.float64)
    return seconds, probs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--problems",
        type=lambda v: sorted({int(x) for x in v.split(",")}),
        default=None,
        help="only these problems' subjects, e.g. 6 or 1,6 (default: all six)",
    )
    ap.add_argument("--r", action="store_true", help="also time catlearn (needs Rscript)")
    ap.add_argument(
        "--r-repeats", type=int, default=1, help="catlearn's runs (minutes each; default 1)"
    )
    args = ap.parse_args()
    if args.problems is not None and not set(args.problems) <= set(range(1, 7)):
        ap.error(f"--problems are 1 to 6, got {args.problems}")
    print(machine())
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'default')}")
    tr = load(args.problems)
    py, probs = time_python(tr, args.repeats)
    print(f"slp_sustain: {tr.shape[0]} trials, median {py:.2f} s of {args.repeats}", flush=True)
    cells, worst = check_table(tr, probs)
    print(f"error table: {cells} cells, largest difference from catlearn's {worst:.1e}")
    if cells == 0 or worst > 1e-12:
        raise SystemExit("the error table differs from catlearn's by more than 1e-12")
    if args.r and args.problems is not None:
        raise SystemExit("--r times catlearn on the whole matrix: leave out --problems")
    if args.r:
        if shutil.which("Rscript") is None:
            raise SystemExit("--r needs Rscript on PATH (Debian: apt-get install r-base-core)")
        r, r_probs = time_r(args.r_repeats)
        diff = float(np.abs(r_probs - probs).max())
        print(f"catlearn slpSUSTAIN: median {r:.2f} s of {args.r_repeats}")
        print(f"speed-up {r / py:.1f}x; largest probability difference {diff:.1e}")


if __name__ == "__main__":
    main()
