"""The paper's system against ctxmem's on every shipped household and the paper's experiments.

For each scenario, three arms on the same seeds: the paper's system (product rule, random
patrol), ctxmem's reasoner with the random patrol, and ctxmem's defaults (probabilistic
reasoner, active patrol). It prints, in markdown, F1 and false alarms per week (mean ± sd
over seeds) and the paired difference of ctxmem's defaults from the paper's system with its
95 % confidence interval and the seeds better / same / worse. Run from the repository root::

    python benchmarks/households.py [--seeds 0:100] [--workers 2]

Seeds 0-99 are the ones the docs report; every setting the defaults hold was chosen on
seeds from 1000 up, disjoint from them.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence

from _machine import machine

from ctxmem.sim.compare import Comparison, compare
from ctxmem.sim.scenario import BUILTIN_SCENARIOS, HOUSEHOLD_SCENARIOS

ARMS = [("product", "random"), ("probabilistic", "random"), ("probabilistic", "active")]
HEADER = (
    "paper: product + random | probabilistic + random | probabilistic + active "
    "| paired F1 difference, 95 % CI (better/same/worse) | paired false alarms/week"
)


def scenario_args(
    description: str, variants: Sequence[str] = (), seeds: str = "0:100"
) -> tuple[range, int, list[str], list[str]]:
    """``--seeds A:B``, ``--workers``, ``--scenarios`` (default: every shipped one) and, where
    ``variants`` are offered, ``--variants`` (default: all of them), parsed; prints the seeds
    and the machine."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--seeds", default=seeds)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--scenarios", default=",".join([*HOUSEHOLD_SCENARIOS, *BUILTIN_SCENARIOS.values()])
    )
    if variants:
        ap.add_argument("--variants", default=",".join(variants), help=", ".join(variants))
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split(":"))
    chosen = args.variants.split(",") if variants else []
    unknown = [v for v in chosen if v not in variants]
    if unknown:
        ap.error(f"unknown variant {unknown[0]!r}; choose among {', '.join(variants)}")
    print(f"seeds {lo}..{hi - 1}; {machine()}\n")
    return range(lo, hi), args.workers, args.scenarios.split(","), chosen


def main() -> None:
    print_table(__doc__.splitlines()[0], HEADER, ARMS, _row)


def _row(c: Comparison) -> list[str]:
    cells = []
    for arm in c.arms:
        f1 = arm.per_seed("f1")
        fa = arm.per_seed("false_alarms_per_week")
        cells.append(f"F1 {mean_of(f1):.3f} ± {_sd(f1):.2f}, {mean_of(fa):.2f} FA/wk")
    d_f1, d_fa = c.difference(2, "f1"), c.difference(2, "false_alarms_per_week")
    w_f1, w_fa = c.wins(2, "f1"), c.wins(2, "false_alarms_per_week")
    return [
        *cells,
        f"{d_f1.mean:+.3f} ± {ci95(d_f1.sd, d_f1.n):.3f} ({'/'.join(map(str, w_f1))})",
        f"{d_fa.mean:+.2f} ± {ci95(d_fa.sd, d_fa.n):.2f} ({'/'.join(map(str, w_fa))})",
    ]


def print_table(
    description: str,
    header: str,
    arms: Sequence[tuple[str, str]],
    row: Callable[[Comparison], list[str]],
) -> None:
    """The arguments parsed (:func:`scenario_args`), ``arms`` compared on each scenario, and a
    markdown table printed: after the scenario, the columns of ``header`` ("a | b | ..."),
    the cells ``row`` makes of the comparison; last, the seconds it took."""
    seeds, workers, scenarios, _ = scenario_args(description)
    print(f"| scenario | {header} |")
    print("|---" * (header.count("|") + 2) + "|")
    start = time.perf_counter()
    for name in scenarios:
        cells = row(compare(name, seeds, arms, workers=workers))
        print(f"| {name} | {' | '.join(cells)} |", flush=True)
    print(f"\n{time.perf_counter() - start:.0f} s")


def mean_of(v: list[float]) -> float:
    return math.fsum(v) / len(v)


def _sd(v: list[float]) -> float:
    m = mean_of(v)
    return math.sqrt(math.fsum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0


def ci95(sd: float, n: int) -> float:
    return 1.96 * sd / math.sqrt(n) if n > 1 else math.nan


if __name__ == "__main__":
    main()
