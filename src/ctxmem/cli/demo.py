"""``ctxmem demo``: the paper's three experiments, and what ctxmem adds, in a few seconds.

It runs each experiment once with a fixed seed through the paper's system (SUSTAIN
long-term memory, a two-day short-term memory, the product rule, three random visits
a day) and prints the tables the paper prints; then a summary beside the paper's own
figures, with the mean over many seeds of the paper's system and of ctxmem's
probabilistic reasoner with the active patrol, on the same seeds.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ctxmem.cli.options import (
    add_command,
    add_int,
)

__all__ = ["demo_command", "register"]

#: The summary's arms: (label, reasoner, patrol, check_within). The paper's system lists every
#: item its rule reports (check_within 0); ctxmem's keeps the items not checked recently apart.
ARMS: tuple[tuple[str, str, str, int | None], ...] = (
    ("paper's rule, random patrol", "product", "random", 0),
    ("ctxmem: probabilistic, active", "probabilistic", "active", None),
)


def register(subparsers: Any) -> None:
    """Add ``demo`` to the ``ctxmem`` command."""
    from ctxmem.cli.sim import MAX_SEED, MAX_SEEDS, MAX_WORKERS

    p = add_command(subparsers, "demo", demo_command)
    add_int(p, "--seed", 0, MAX_SEED, default=0, help="the seed of the tables (default 0)")
    add_int(
        p,
        "--seeds",
        0,
        MAX_SEEDS,
        default=50,
        help=f"seeds 0..N-1 for the summary's means (default 50, at most {MAX_SEEDS:,}; "
        "0 skips them)",
    )
    add_int(
        p,
        "--workers",
        1,
        MAX_WORKERS,
        default=None,
        help=f"worker processes, 1 to {MAX_WORKERS} (default: all cores)",
    )


def demo_command(args: argparse.Namespace) -> int:
    """Run the paper's three experiments and compare with the paper's figures.

    Teach the simulated household, patrol it for the paper's three experiments, print the paper's
    tables for one seed and a summary over many seeds.
    """
    from ctxmem.sim import run_experiment
    from ctxmem.sim.compare import compare
    from ctxmem.sim.report import PAPER_RESULTS, ProgressBar, format_run, use_color

    color = use_color(sys.stdout)
    runs = {}
    for exp in (1, 2, 3):
        result = run_experiment(exp, seed=args.seed, check_within=0)  # the paper's system
        runs[exp] = result
        print(format_run(result, color=color))
        print()
    comparisons = {}
    if args.seeds:
        for exp in (1, 2, 3):
            comparisons[exp] = [
                compare(
                    exp,
                    range(args.seeds),
                    [(r, p)],
                    workers=args.workers,
                    progress=ProgressBar(f"experiment {exp}, {args.seeds} seeds"),
                    check_within=within,
                ).arms[0]
                for _, r, p, within in ARMS
            ]

    print("Summary: F1 and false alarms per week (the list handed over after day 6 of each week)")
    head = ["experiment", "paper (one run)", f"paper's rule, seed {args.seed}"]
    if comparisons:
        head += [f"{label}, mean of {args.seeds} seeds" for label, *_ in ARMS]
    rows = []
    for exp, result in runs.items():
        paper = PAPER_RESULTS[result.scenario.name]
        tp, fp, fn = paper["tp"], paper["fp"], paper["fn"]
        f1 = 2 * tp / (2 * tp + fp + fn)
        row = [
            f"Exp. {exp}",
            f"F1 {f1:.2f}, {fp / paper['weeks']:.2f}/week",
            f"F1 {result.totals.f1:.2f}, {result.totals.false_alarms_per_week:.2f}/week",
        ]
        if comparisons:
            for arm in comparisons[exp]:
                t = arm.summary.total
                row.append(f"F1 {t['f1'].mean:.2f}, {t['false_alarms_per_week'].mean:.2f}/week")
        rows.append(row)
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
    for r in [head, ["-" * w for w in widths], *rows]:
        print(" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    print()
    print(
        "More: ctxmem simulate --experiment 1 --seeds 0:100 --check-within 0; "
        "ctxmem compare --experiment 2 --patrols random,active; docs/ in the repository."
    )
    return 0
