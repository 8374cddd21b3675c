"""Time ``slp_sustain`` on catlearn's ``nosof94sustain`` trials, beside catlearn itself.

Run from the repository root::

    .venv/bin/python benchmarks/bench_catlearn.py
    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_catlearn.py
    .venv/bin/python benchmarks/bench_catlearn.py --r          # catlearn too (R, in the same run)
    CATLEARN_R=/path/to/catlearn/R .venv/bin/python benchmarks/bench_catlearn.py --r

The trial matrix is the one ``nosof94sustain()`` builds (600 subjects x 256 trials,
153,600 rows; ``tests/data/catlearn/G2_nosof94sustain_tr.csv.gz``). It prints the median
wall time of ``--repeats`` runs of ``slp_sustain(st, tr, ties="first")`` and, with ``--r``,
of ``--r-repeats`` runs of catlearn's ``slpSUSTAIN`` on the same matrix
(``library(catlearn)``, or the R sources in ``$CATLEARN_R``), and checks that the two give
the same probabilities.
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

TRIALS = Path(__file__).parents[1] / "tests" / "data" / "catlearn" / "G2_nosof94sustain_tr.csv.gz"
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


def load() -> np.ndarray:
    with gzip.open(TRIALS, "rt", newline="") as fh:
        rows = list(csv.reader(fh))
    return np.array(rows[1:], dtype=np.float64)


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
    ap.add_argument("--r", action="store_true", help="also time catlearn (needs Rscript)")
    ap.add_argument(
        "--r-repeats", type=int, default=1, help="catlearn's runs (minutes each; default 1)"
    )
    args = ap.parse_args()
    print(machine())
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'default')}")
    tr = load()
    py, probs = time_python(tr, args.repeats)
    print(f"slp_sustain: {tr.shape[0]} trials, median {py:.2f} s of {args.repeats}", flush=True)
    if args.r:
        if shutil.which("Rscript") is None:
            raise SystemExit("--r needs Rscript on PATH (Debian: apt-get install r-base-core)")
        r, r_probs = time_r(args.r_repeats)
        diff = float(np.abs(r_probs - probs).max())
        print(f"catlearn slpSUSTAIN: median {r:.2f} s of {args.r_repeats}")
        print(f"speed-up {r / py:.1f}x; largest probability difference {diff:.1e}")


if __name__ == "__main__":
    main()
