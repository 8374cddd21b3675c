"""``ctxmem simulate``, ``ctxmem sweep`` and ``ctxmem compare``.

Examples
--------
::

    ctxmem simulate --experiment 1 --seed 0          # tables like the paper's Table I
    ctxmem simulate --experiment 1 --seeds 0:100     # mean ± sd over 100 seeds
    ctxmem simulate my-house.json --seed 3 --json    # one JSON document
    ctxmem sweep --experiment 1 --seeds 0:100 --out sweep/   # heat map + CSV
    ctxmem compare --experiment 2 --seeds 0:100 --reasoners product,probabilistic
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ctxmem.exceptions import ValidationError
from ctxmem.sim.scenario import NOISE_PRESETS

__all__ = ["parse_int_list", "parse_seeds", "register"]


def parse_seeds(text: str) -> range:
    """``"A:B"`` -> seeds A, A+1, …, B-1 (half-open, like Python's ``range``)."""
    a, sep, b = text.partition(":")
    try:
        lo, hi = int(a), int(b)
    except ValueError:
        lo, hi = -1, -1
    if not sep or lo < 0 or hi <= lo:
        raise argparse.ArgumentTypeError(
            f"--seeds must be A:B with 0 <= A < B (seeds A..B-1), got {text!r}"
        )
    return range(lo, hi)


def parse_int_list(text: str) -> tuple[int, ...]:
    """``"1,2,4"`` or ``"1-6"`` (inclusive) or a mix: ``"1-3,6"``."""
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                out.extend(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
    except ValueError:
        out = []
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(
            f"expected integers >= 1 as a list like 1,2,4 or a range like 1-6, got {text!r}"
        )
    return tuple(dict.fromkeys(out))


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return v


def _nonnegative(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return v


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO.json",
        help="a scenario file (see docs/simulator.md); or use --experiment",
    )
    p.add_argument(
        "--experiment",
        "-e",
        type=int,
        choices=(1, 2, 3),
        help="one of the paper's experiments, shipped with ctxmem",
    )
    p.add_argument(
        "--reasoner",
        metavar="NAME",
        help="missing-item reasoner (default: the scenario's, 'product')",
    )
    p.add_argument(
        "--patrol", metavar="NAME", help="patrol policy (default: the scenario's, 'random')"
    )
    p.add_argument(
        "--noise",
        choices=tuple(NOISE_PRESETS),
        help="perception noise preset (default: the scenario's rates)",
    )
    p.add_argument(
        "--workers",
        type=_positive,
        metavar="N",
        help="worker processes for many seeds (default: all cores)",
    )


def register(subparsers: Any) -> None:
    """Add ``simulate`` and ``sweep`` to the ``ctxmem`` command."""
    sim = subparsers.add_parser(
        "simulate",
        help="run the paper's experiments (or a scenario file) in the simulated household",
        description="Run a scenario in the simulated household: one seed gives the paper's "
        "tables, many seeds the mean and spread of the figures.",
    )
    _common(sim)
    g = sim.add_mutually_exclusive_group()
    g.add_argument("--seed", type=_nonnegative, metavar="N", help="one seed (default 0)")
    g.add_argument("--seeds", type=parse_seeds, metavar="A:B", help="seeds A..B-1")
    sim.add_argument("--stcm-days", type=_positive, metavar="N", help="STCM size in days")
    sim.add_argument("--visits-per-day", type=_positive, metavar="N", help="patrol visits per day")
    sim.add_argument("--json", action="store_true", help="print one JSON document")
    sim.add_argument(
        "--color",
        choices=("auto", "always", "never"),
        default="auto",
        help="colour the tables (default: on a terminal)",
    )
    sim.set_defaults(func=simulate_command)

    sw = subparsers.add_parser(
        "sweep",
        help="STCM size x visits per day over many seeds: heat maps (PNG) and CSV",
        description="Run a grid of STCM sizes and visits per day over many seeds and write "
        "heat maps of F1 and false alarms per week (PNG) and the numbers (CSV).",
    )
    _common(sw)
    sw.add_argument(
        "--seeds",
        type=parse_seeds,
        default=range(100),
        metavar="A:B",
        help="seeds A..B-1 (default 0:100)",
    )
    sw.add_argument(
        "--stcm-days",
        type=parse_int_list,
        default=(1, 2, 3, 4, 5, 6),
        metavar="LIST",
        help="STCM sizes, e.g. 1-6 or 1,2,3,6 (default 1-6)",
    )
    sw.add_argument(
        "--visits-per-day",
        type=parse_int_list,
        default=(1, 2, 3, 4, 5, 6),
        metavar="LIST",
        help="visits per day, e.g. 1-6 (default 1-6)",
    )
    sw.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster (scheduler address)")
    sw.add_argument(
        "--out",
        type=Path,
        default=Path("sweep-out"),
        metavar="DIR",
        help="where sweep.csv, sweep.png and sweep.json go (default ./sweep-out)",
    )
    sw.add_argument("--no-plot", action="store_true", help="write the CSV and JSON only")
    sw.add_argument("--json", action="store_true", help="print the JSON document too")
    sw.set_defaults(func=sweep_command)

    cmp = subparsers.add_parser(
        "compare",
        help="reasoners and patrol policies side by side on the same seeds",
        description="Run every reasoner x patrol combination on the same seeds (same noise; "
        "same visits where the policy ignores beliefs) and print them side by side with "
        "paired differences from the first.",
    )
    cmp.add_argument("scenario", nargs="?", metavar="SCENARIO.json", help="a scenario file")
    cmp.add_argument("--experiment", "-e", type=int, choices=(1, 2, 3), help="a paper experiment")
    cmp.add_argument(
        "--reasoners",
        type=_names,
        default=("product", "probabilistic"),
        metavar="LIST",
        help="comma-separated reasoners (default product,probabilistic)",
    )
    cmp.add_argument(
        "--patrols",
        type=_names,
        default=("random",),
        metavar="LIST",
        help="comma-separated patrol policies (default random)",
    )
    cmp.add_argument(
        "--seeds", type=parse_seeds, default=range(100), metavar="A:B", help="default 0:100"
    )
    cmp.add_argument("--noise", choices=tuple(NOISE_PRESETS), help="perception noise preset")
    cmp.add_argument("--stcm-days", type=_positive, metavar="N", help="STCM size in days")
    cmp.add_argument("--visits-per-day", type=_positive, metavar="N", help="visits per day")
    cmp.add_argument("--workers", type=_positive, metavar="N", help="worker processes")
    cmp.add_argument("--json", action="store_true", help="print one JSON document")
    cmp.set_defaults(func=compare_command)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def _scenario_arg(args: argparse.Namespace) -> int | Path:
    if (args.scenario is None) == (args.experiment is None):
        raise ValidationError(
            "Give exactly one of --experiment {1,2,3} and SCENARIO.json. "
            f"Got experiment={args.experiment!r} and scenario={args.scenario!r}."
        )
    return int(args.experiment) if args.experiment is not None else Path(args.scenario)


def simulate_command(args: argparse.Namespace) -> int:
    """``ctxmem simulate``."""
    from ctxmem.sim.report import ProgressBar, format_run, format_summary, use_color
    from ctxmem.sim.runner import apply_overrides, run_scenario, run_seeds, summarise
    from ctxmem.sim.scenario import resolve_scenario

    scenario = apply_overrides(
        resolve_scenario(_scenario_arg(args)),
        reasoner=args.reasoner,
        patrol=args.patrol,
        noise=args.noise,
        stcm_days=args.stcm_days,
        visits_per_day=args.visits_per_day,
    )
    color = args.color == "always" or (args.color == "auto" and use_color(sys.stdout))
    if args.seeds is None:
        result = run_scenario(scenario, 0 if args.seed is None else args.seed)
        if args.json:
            print(json.dumps(result.to_dict(), indent=1))
        else:
            print(format_run(result, color=color))
        return 0
    bar = ProgressBar(f"{scenario.name}")
    results = run_seeds(scenario, args.seeds, workers=args.workers, progress=bar)
    summary = summarise(results)
    if args.json:
        doc = {"summary": summary.to_dict(), "runs": [r.to_dict() for r in results]}
        print(json.dumps(doc, indent=1))
    else:
        print(format_summary(summary, color=color))
    return 0


def sweep_command(args: argparse.Namespace) -> int:
    """``ctxmem sweep``."""
    from ctxmem.sim.report import ProgressBar
    from ctxmem.sim.scenario import resolve_scenario
    from ctxmem.sim.sweep import plot_sweep, sweep

    scenario = resolve_scenario(_scenario_arg(args))
    cells = len(args.stcm_days) * len(args.visits_per_day)
    bar = ProgressBar(f"sweep {scenario.name} ({cells} cells x {len(args.seeds)} seeds)")
    result = sweep(
        scenario,
        stcm_days=args.stcm_days,
        visits_per_day=args.visits_per_day,
        seeds=args.seeds,
        workers=args.workers,
        dask=args.dask,
        progress=bar,
        reasoner=args.reasoner,
        patrol=args.patrol,
        noise=args.noise,
    )
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.csv").write_text(result.to_csv(), encoding="utf-8")
    doc = result.to_dict()
    (out / "sweep.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")
    written = [out / "sweep.csv", out / "sweep.json"]
    if not args.no_plot:
        written.append(plot_sweep(result, out / "sweep.png"))
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        best = max(result.cells, key=lambda c: c.f1.mean)
        print(
            f"{scenario.name}: best mean F1 {best.f1.mean:.3f} at STCM {best.stcm_days} days, "
            f"{best.visits_per_day} visits/day "
            f"({best.false_alarms_per_week.mean:.2f} false alarms/week)"
        )
        for p in written:
            print(f"wrote {p}")
    return 0


def compare_command(args: argparse.Namespace) -> int:
    """``ctxmem compare``."""
    from ctxmem.sim.compare import compare, format_comparison
    from ctxmem.sim.report import ProgressBar, use_color

    arms = [(r, p) for p in args.patrols for r in args.reasoners]
    result = compare(
        _scenario_arg(args),
        args.seeds,
        arms,
        workers=args.workers,
        progress=ProgressBar("compare"),
        noise=args.noise,
        stcm_days=args.stcm_days,
        visits_per_day=args.visits_per_day,
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=1))
    else:
        print(format_comparison(result, color=use_color(sys.stdout)))
    return 0
