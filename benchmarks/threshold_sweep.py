"""How the probabilistic reasoner's decision threshold trades recall against false alarms.

The default threshold (0.5) is not tuned: an item is reported when it is more likely gone
than not. Run it on *tuning* seeds (1000 up), disjoint from the seeds 0..99 the docs report
results on. This script prints, for each of the paper's experiments and each threshold, the
mean over seeds of recall, precision, F1 and false alarms per week (random patrol, default
noise), so a user can pick their own trade-off:

    python benchmarks/threshold_sweep.py [--seeds A:B] [--patrol random|active]

A threshold is set with ``ProbabilisticReasoner(BeliefParams(threshold=t))``.
"""

from __future__ import annotations

import argparse
import statistics

from ctxmem.reasoning import REASONERS, BeliefParams, ProbabilisticReasoner
from ctxmem.sim.runner import run_seeds

THRESHOLDS = (0.2, 0.3, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8)


def make(threshold: float) -> ProbabilisticReasoner:
    return ProbabilisticReasoner(BeliefParams(threshold=threshold))


#: The figures :func:`mean_figures` averages, in the order :func:`row` prints them.
FIGURES: tuple[str, ...] = ("recall", "precision", "f1", "false_alarms_per_week")


def mean_figures(
    experiment: int | str, seeds: range, reasoner: str, patrol: str, *, workers: int | None = None
) -> dict[str, float]:
    """Recall, precision, F1 and false alarms per week of ``reasoner``, means over ``seeds``.

    ``experiment`` is a paper experiment (1, 2, 3) or the name of a shipped household.
    """
    res = run_seeds(experiment, seeds, reasoner=reasoner, patrol=patrol, workers=workers)
    return {k: statistics.fmean(getattr(r.totals, k) for r in res) for k in FIGURES}


def row(experiment: int | str, setting: str, fig: dict[str, float]) -> str:
    return (
        f"{experiment!s:<15} | {setting} | {fig['recall']:.3f}  | {fig['precision']:.3f}     | "
        f"{fig['f1']:.3f} | {fig['false_alarms_per_week']:.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000:1100")
    ap.add_argument("--patrol", default="random")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (all cores)")
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    print(f"seeds {lo}..{hi - 1}, patrol {args.patrol}; means over seeds")
    print("exp             | threshold | recall | precision | F1    | false alarms/week")
    for exp in (1, 2, 3):
        for t in THRESHOLDS:
            name = f"probabilistic@{t}"
            REASONERS[name] = lambda t=t: make(t)  # type: ignore[misc]
            fig = mean_figures(exp, range(lo, hi), name, args.patrol, workers=args.workers)
            print(row(exp, f"{t:<9}", fig))


if __name__ == "__main__":
    main()
