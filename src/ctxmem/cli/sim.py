"""``ctxmem simulate``, ``ctxmem sweep``, ``ctxmem compare`` and ``ctxmem calibration``.

Examples
--------
::

    ctxmem simulate --experiment 1 --seed 0          # tables like the paper's Table I
    ctxmem simulate --experiment 1 --seeds 0:100     # mean ± sd over 100 seeds
    ctxmem simulate docs/examples/my-house.json --seed 3 --json   # one JSON document
    ctxmem sweep --experiment 1 --seeds 0:100 --out sweep/   # heat map + CSV
    ctxmem compare --experiment 2 --seeds 0:100 --reasoners product,probabilistic
    ctxmem calibration --experiment 1 --seeds 0:100 --patrol active --plot rel.png

Every flag is checked when the command line is read (the limits are this module's
``MAX_*`` constants and the scenario's), and every command estimates its work
(:func:`~ctxmem.sim.scenario.estimate_work`) and checks its outputs before any run
starts, so a mistake costs a line on stderr, not an hour of computing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ctxmem.cli.options import (
    MAX_SEED,
    MAX_SEEDS,
    BadValue,
    add_choice,
    add_command,
    add_int,
    add_seeds,
    int_option,
    int_part,
    parse_seeds,
)
from ctxmem.exceptions import (
    ValidationError,
)
from ctxmem.sim.scenario import (
    MAX_DAYS_PER_WEEK,
    MAX_VISITS_PER_DAY,
    NOISE_PRESETS,
    Scenario,
    estimate_work,
)
from ctxmem.sim.sweep import MAX_GRID_VALUES

__all__ = [
    "MAX_GRID_VALUES",
    "MAX_SEED",
    "MAX_SEEDS",
    "MAX_WORK",
    "MAX_WORKERS",
    "MAX_WORK_CEILING",
    "SWEEP_FILES",
    "check_out_folder",
    "check_work",
    "parse_int_list",
    "parse_seeds",
    "register",
]

#: The most worker processes.
MAX_WORKERS = 256
#: The default ceiling on the work of one command, in the units of
#: :func:`~ctxmem.sim.scenario.estimate_work` (views and learning trials, about 0.1 ms
#: each on one core: roughly an hour of one core). ``--max-work`` raises it.
MAX_WORK = 50_000_000
#: The highest ceiling ``--max-work`` may set.
MAX_WORK_CEILING = 10**12


def parse_int_list(text: str, high: int = MAX_VISITS_PER_DAY) -> tuple[int, ...]:
    """``"1,2,4"`` or ``"1-6"`` (inclusive) or a mix: ``"1-3,6"``, each value in ``[1, high]``.

    A range is checked before it is expanded, so ``1-1000000000`` is refused at once.

    Examples
    --------
    >>> parse_int_list("1-3,6")
    (1, 2, 3, 6)
    """
    rule = (
        f"a list like 1,2,4 or a range like 1-6 of integers in [1, {high}], "
        f"at most {MAX_GRID_VALUES} values"
    )
    out: list[int] = []
    for part in text.split(","):
        a, sep, b = part.partition("-")
        lo = int_part(a, rule, text)
        hi = int_part(b, rule, text) if sep else lo
        if lo < 1 or hi < lo or hi > high:
            raise BadValue(rule, text)
        if hi - lo + 1 + len(out) > MAX_GRID_VALUES:
            raise BadValue(rule, text)
        out.extend(range(lo, hi + 1))
    unique = tuple(dict.fromkeys(out))
    return unique


def _int_list(high: int) -> Callable[[str], tuple[int, ...]]:
    def parse(text: str) -> tuple[int, ...]:
        return parse_int_list(text, high)

    parse.__name__ = "list"
    return parse


def _experiment(text: str) -> int:
    if text.strip() not in ("1", "2", "3"):
        raise BadValue("one of 1, 2, 3 (the paper's experiments)", text)
    return int(text)


def _name(text: str) -> str:
    if not text.strip():
        raise BadValue("a non-empty name", text)
    return text.strip()


def _names(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names or len(names) > MAX_GRID_VALUES:
        raise BadValue(f"1 to {MAX_GRID_VALUES} comma-separated names", text)
    return names


def _path(text: str) -> Path:
    if not text.strip():
        raise BadValue("a file path", text)
    return Path(text)


def _address(text: str) -> str:
    if not text.strip():
        raise BadValue("a scheduler address like tcp://host:8786", text)
    return text.strip()


_SEED = int_option(0, MAX_SEED)
_WORKERS = int_option(1, MAX_WORKERS)
_MAX_WORK = int_option(1, MAX_WORK_CEILING)


def check_work(work: int, ceiling: int, what: str) -> None:
    """Refuse a command whose estimated ``work`` exceeds ``ceiling``, before it starts.

    ``work`` is in the units of :func:`~ctxmem.sim.scenario.estimate_work`.

    Raises
    ------
    ValidationError
        Naming the estimate, the ceiling and how to raise it.

    Examples
    --------
    >>> check_work(10, 5, "This run")
    Traceback (most recent call last):
    ...
    ctxmem.exceptions.ValidationError: This run needs an estimated 10 units of work ...
    """
    if work > ceiling:
        raise ValidationError(
            f"{what} needs an estimated {work:,} units of work (views and learning trials, "
            f"about 0.1 ms each on one core), above the ceiling of {ceiling:,}. Use fewer "
            "seeds, cells or arms, or raise the ceiling with --max-work."
        )


def _scenario_arguments(
    p: argparse.ArgumentParser, scenario_help: str, experiment_help: str
) -> None:
    """The positional SCENARIO.json (or a household's name) and ``--experiment``."""
    p.add_argument("scenario", nargs="?", type=_path, metavar="SCENARIO.json", help=scenario_help)
    p.add_argument("--experiment", "-e", type=_experiment, metavar="{1,2,3}", help=experiment_help)


def _noise_argument(p: argparse.ArgumentParser, help_text: str) -> None:
    add_choice(
        p,
        "--noise",
        tuple(NOISE_PRESETS),
        metavar="{" + ",".join(NOISE_PRESETS) + "}",
        help=help_text,
    )


def _check_within_argument(p: argparse.ArgumentParser) -> None:
    """``--check-within N``: the runtime's ``check_within`` (0: the paper's list)."""
    add_int(
        p,
        "--check-within",
        0,
        MAX_DAYS_PER_WEEK,
        help="days within which an item must have been checked to be on the list to buy, "
        "else it is 'not checked recently' (default: the STCM size; 0: the paper's list, "
        "every reported item on it)",
    )


def _common(p: argparse.ArgumentParser) -> None:
    _scenario_arguments(
        p,
        "a scenario file (see docs/simulator.md) or the name of a shipped household "
        "(docs/households.md); or use --experiment",
        "one of the paper's experiments, shipped with ctxmem",
    )
    p.add_argument(
        "--reasoner",
        type=_name,
        metavar="NAME",
        help="missing-item reasoner (default: the scenario's, 'product')",
    )
    p.add_argument(
        "--patrol",
        type=_name,
        metavar="NAME",
        help="patrol policy (default: the scenario's, 'random')",
    )
    _noise_argument(p, "perception noise preset (default: the scenario's rates)")
    _check_within_argument(p)
    _workers_and_ceiling(p)


def _grid_axis(p: argparse.ArgumentParser, flag: str, high: int, help_text: str) -> None:
    """One axis of the sweep's grid: a list of values in ``[1, high]``, 1 to 6 by default."""
    p.add_argument(
        flag,
        type=_int_list(high),
        default=(1, 2, 3, 4, 5, 6),
        metavar="LIST",
        help=f"{help_text} (default 1-6)",
    )


def _workers_and_ceiling(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=_WORKERS,
        metavar="N",
        help=f"worker processes for many seeds, 1 to {MAX_WORKERS} (default: all cores)",
    )
    p.add_argument(
        "--max-work",
        type=_MAX_WORK,
        default=MAX_WORK,
        metavar="N",
        help=f"refuse to start above N units of estimated work (default {MAX_WORK:,}, "
        "about an hour of one core)",
    )


def register(subparsers: Any) -> None:
    """Add ``simulate``, ``sweep``, ``compare`` and ``calibration`` to the ``ctxmem`` command."""
    sim = add_command(subparsers, "simulate", simulate_command)
    _common(sim)
    g = sim.add_mutually_exclusive_group()
    g.add_argument("--seed", type=_SEED, metavar="N", help="one seed (default 0)")
    g.add_argument(
        "--seeds",
        type=parse_seeds,
        metavar="A:B",
        help=f"seeds A..B-1 (at most {MAX_SEEDS:,})",
    )
    add_int(sim, "--stcm-days", 1, MAX_DAYS_PER_WEEK, help="STCM size in days")
    add_int(sim, "--visits-per-day", 1, MAX_VISITS_PER_DAY, help="patrol visits per day")
    sim.add_argument("--json", action="store_true", help="print one JSON document")
    add_choice(
        sim,
        "--color",
        ("auto", "always", "never"),
        default="auto",
        help="colour the tables (default: on a terminal)",
    )

    sw = add_command(subparsers, "sweep", sweep_command)
    _common(sw)
    add_seeds(sw, f"seeds A..B-1 (default 0:100, at most {MAX_SEEDS:,})")
    _grid_axis(sw, "--stcm-days", MAX_DAYS_PER_WEEK, "STCM sizes, e.g. 1-6 or 1,2,3,6")
    _grid_axis(sw, "--visits-per-day", MAX_VISITS_PER_DAY, "visits per day, e.g. 1-6")
    sw.add_argument(
        "--dask",
        type=_address,
        metavar="ADDRESS",
        help="run on a Dask cluster (scheduler address)",
    )
    sw.add_argument(
        "--out",
        type=_path,
        default=Path("sweep-out"),
        metavar="DIR",
        help="where sweep.csv, sweep.png and sweep.json go: a folder, or a new folder in an "
        "existing one (default ./sweep-out)",
    )
    sw.add_argument("--no-plot", action="store_true", help="write the CSV and JSON only")
    sw.add_argument("--json", action="store_true", help="print the JSON document too")

    cmp = add_command(subparsers, "compare", compare_command)
    _scenario_arguments(
        cmp, "a scenario file or the name of a shipped household", "a paper experiment"
    )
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
    add_seeds(cmp, f"default 0:100, at most {MAX_SEEDS:,}")
    _noise_argument(cmp, "perception noise preset")
    add_int(cmp, "--stcm-days", 1, MAX_DAYS_PER_WEEK, help="STCM size in days")
    add_int(cmp, "--visits-per-day", 1, MAX_VISITS_PER_DAY, help="visits per day")
    _check_within_argument(cmp)
    _workers_and_ceiling(cmp)
    cmp.add_argument("--json", action="store_true", help="print one JSON document")

    _register_calibration(subparsers)


def _register_calibration(subparsers: Any) -> None:
    from ctxmem.sim.calibration import CALIBRATION_SOURCES, MAX_BINS

    cal = add_command(subparsers, "calibration", calibration_command)
    _scenario_arguments(
        cal,
        "a scenario file or the name of a shipped household; or use --experiment",
        "a paper experiment",
    )
    cal.add_argument(
        "--reasoner",
        type=_name,
        default="probabilistic",
        metavar="NAME",
        help="a reasoner that keeps P(gone) (default probabilistic)",
    )
    cal.add_argument(
        "--patrol",
        type=_name,
        metavar="NAME",
        help="patrol policy (default: the scenario's, 'random')",
    )
    _noise_argument(cal, "perception noise preset (default: the scenario's rates)")
    _check_within_argument(cal)
    add_seeds(cal, f"seeds A..B-1 (default 0:100, at most {MAX_SEEDS:,})")
    add_int(
        cal,
        "--bins",
        1,
        MAX_BINS,
        default=10,
        help=f"equal-width bins of [0, 1], 1 to {MAX_BINS} (default 10)",
    )
    add_choice(
        cal,
        "--which",
        CALIBRATION_SOURCES,
        default="weekly",
        help="score each week's handed-over report (default) or every report",
    )
    cal.add_argument(
        "--plot",
        type=_path,
        metavar="PATH.png",
        help="also write the reliability diagram there",
    )
    _workers_and_ceiling(cal)
    cal.add_argument("--json", action="store_true", help="print one JSON document")


def _scenario_arg(args: argparse.Namespace) -> int | str | Path:
    """The experiment number, a shipped household's name or the scenario file's path.

    A file of that name in the working directory wins over a shipped household.
    """
    from ctxmem.sim.scenario import HOUSEHOLD_SCENARIOS

    if (args.scenario is None) == (args.experiment is None):
        got = (
            "neither"
            if args.scenario is None
            else f"both '--experiment {args.experiment}' and {str(args.scenario)!r}"
        )
        raise ValidationError(
            "Give exactly one of '--experiment {1,2,3}' and SCENARIO.json (a scenario file or "
            f"a shipped household's name). Got {got} instead."
        )
    if args.experiment is not None:
        return int(args.experiment)
    path = Path(args.scenario)
    if str(args.scenario) in HOUSEHOLD_SCENARIOS and not path.exists():
        return str(args.scenario)
    return path


def _load(args: argparse.Namespace, **overrides: Any) -> Scenario:
    """The scenario of the command line, with its overrides applied and checked."""
    from ctxmem.sim.runner import apply_overrides
    from ctxmem.sim.scenario import resolve_scenario

    overrides.setdefault("check_within", getattr(args, "check_within", None))
    return apply_overrides(resolve_scenario(_scenario_arg(args)), **overrides)


def _color(args: argparse.Namespace) -> bool:
    from ctxmem.sim.report import use_color

    mode = getattr(args, "color", "auto")
    return mode == "always" or (mode == "auto" and use_color(sys.stdout))


def simulate_command(args: argparse.Namespace) -> int:
    """Run the paper's experiments (or a scenario file) in the simulated household.

    Run a scenario in the simulated household: one seed gives the paper's tables, many seeds the
    mean and spread of the figures.
    """
    from ctxmem.sim.report import ProgressBar, format_run, format_summary
    from ctxmem.sim.runner import run_scenario, run_seeds, summarise

    scenario = _load(
        args,
        reasoner=args.reasoner,
        patrol=args.patrol,
        noise=args.noise,
        stcm_days=args.stcm_days,
        visits_per_day=args.visits_per_day,
    )
    n_seeds = 1 if args.seeds is None else len(args.seeds)
    check_work(estimate_work(scenario, n_seeds), args.max_work, "This simulation")
    color = _color(args)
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
        print(format_summary(summary, color=color, scenario=scenario))
    return 0


#: The files ``ctxmem sweep`` writes into ``--out``.
SWEEP_FILES: tuple[str, ...] = ("sweep.csv", "sweep.json", "sweep.png")


def _bad_out(out: Path, why: str) -> ValidationError:
    return ValidationError(
        "The '--out' option must be a folder, or a new folder inside an "
        f"existing one, that can be written to. Got {str(out)!r} instead ({why})."
    )


def _can_write_in(folder: Path) -> bool:
    """Whether a file can be created in ``folder``: tried, not guessed from permission bits.

    ``os.access`` says yes to root everywhere, also on a read-only file system or ``/proc``.
    """
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".ctxmem-probe-")
    except OSError:
        return False
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return True


def check_out_folder(out: Path) -> None:
    """Refuse an ``--out`` that the sweep's files could not be written to, before it runs.

    Raises
    ------
    ValidationError
        ``out`` is a file, its parent folder is missing, or it cannot be written to.
    """
    if out.exists():
        if not out.is_dir():
            raise _bad_out(out, "an existing file")
        if not _can_write_in(out):
            raise _bad_out(out, "a folder this user cannot write to")
        for name in SWEEP_FILES:
            target = out / name
            if target.exists() and not target.is_file():
                raise _bad_out(out, f"{name} in it is not a file")
        return
    parent = out.parent
    if not parent.is_dir():
        raise _bad_out(out, f"the folder {str(parent)!r} does not exist")
    if not _can_write_in(parent):
        raise _bad_out(out, f"the folder {str(parent)!r} cannot be written to")


def sweep_command(args: argparse.Namespace) -> int:
    """STCM size x visits per day over many seeds: heat maps (PNG) and CSV.

    Run a grid of STCM sizes and visits per day over many seeds and write heat maps of F1 and false
    alarms per week (PNG) and the numbers (CSV).
    """
    from ctxmem._optional import require
    from ctxmem.sim.report import ProgressBar
    from ctxmem.sim.sweep import connect_dask, plot_sweep, sweep

    scenario = _load(args, reasoner=args.reasoner, patrol=args.patrol, noise=args.noise)
    cells = len(args.stcm_days) * len(args.visits_per_day)
    work = sum(  # building each cell's scenario also refuses a cell that cannot run
        estimate_work(scenario.replace(stcm_days=s, visits_per_day=v), len(args.seeds))
        for s in args.stcm_days
        for v in args.visits_per_day
    )
    check_work(work, args.max_work, f"This sweep ({cells} cells x {len(args.seeds)} seeds)")
    out: Path = args.out
    check_out_folder(out)
    if not args.no_plot:
        require("matplotlib", "sim")
    client = connect_dask(args.dask) if args.dask is not None else None
    try:
        bar = ProgressBar(f"sweep {scenario.name} ({cells} cells x {len(args.seeds)} seeds)")
        result = sweep(
            scenario,
            stcm_days=args.stcm_days,
            visits_per_day=args.visits_per_day,
            seeds=args.seeds,
            workers=args.workers,
            dask=client,
            progress=bar,
        )
    finally:
        if client is not None:
            client.close()
    out.mkdir(exist_ok=True)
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
    """Reasoners and patrol policies side by side on the same seeds.

    Run every reasoner x patrol combination on the same seeds (same noise; same visits where the
    policy ignores beliefs) and print them side by side with paired differences from the first.
    """
    from ctxmem.sim.compare import compare, format_comparison
    from ctxmem.sim.report import ProgressBar
    from ctxmem.sim.runner import apply_overrides

    overrides = {
        "noise": args.noise,
        "stcm_days": args.stcm_days,
        "visits_per_day": args.visits_per_day,
    }
    base = _load(args)
    arms = [(r, p) for p in args.patrols for r in args.reasoners]
    for r, p in arms:
        apply_overrides(base, reasoner=r, patrol=p, **overrides)  # fails before any run
    per_arm = estimate_work(apply_overrides(base, **overrides), len(args.seeds))
    check_work(
        per_arm * len(arms),
        args.max_work,
        f"This comparison ({len(arms)} arms x {len(args.seeds)} seeds)",
    )
    result = compare(
        base,
        args.seeds,
        arms,
        workers=args.workers,
        progress=ProgressBar("compare"),
        **overrides,
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=1))
    else:
        print(format_comparison(result, color=_color(args)))
    return 0


def _check_plot_path(path: Path) -> None:
    """Refuse a ``--plot`` path the diagram could not be written to, before anything runs."""
    if path.is_dir():
        why = "an existing folder"
    elif not path.parent.is_dir():
        why = f"the folder {str(path.parent)!r} does not exist"
    elif not _can_write_in(path.parent):
        why = f"the folder {str(path.parent)!r} cannot be written to"
    else:
        return
    raise ValidationError(
        "The '--plot' option must be a file path in an existing folder that can be "
        f"written to. Got {str(path)!r} instead ({why})."
    )


def calibration_command(args: argparse.Namespace) -> int:
    """How well P(gone) matches how often items are gone: reliability table and ECE.

    Run a scenario over many seeds with a reasoner that keeps P(gone) and compare, bin by bin, the
    predicted probability with the fraction of items truly gone (95% Wilson intervals); print the
    expected calibration error (ECE), the largest bin's gap (MCE) and the Brier score.
    """
    # the scenario, the reasoner, --plot and the work are checked before the first run
    from ctxmem._optional import require
    from ctxmem.reasoning import make_reasoner
    from ctxmem.sim.calibration import calibration, plot_reliability
    from ctxmem.sim.report import ProgressBar
    from ctxmem.sim.runner import run_seeds

    scenario = _load(args, reasoner=args.reasoner, patrol=args.patrol, noise=args.noise)
    if not callable(getattr(make_reasoner(scenario.reasoner), "missing_probabilities", None)):
        raise ValidationError(
            "The '--reasoner' option must name a reasoner that keeps P(gone) "
            "(missing_probabilities), such as 'probabilistic'. "
            f"Got {scenario.reasoner!r} instead."
        )
    check_work(
        estimate_work(scenario, len(args.seeds)),
        args.max_work,
        f"This calibration ({len(args.seeds)} seeds)",
    )
    if args.plot is not None:
        _check_plot_path(args.plot)
        require("matplotlib", "sim")
    bar = ProgressBar(f"calibration {scenario.name}")
    results = run_seeds(scenario, args.seeds, workers=args.workers, progress=bar)
    cal = calibration(results, bins=args.bins, which=args.which)
    if args.plot is not None:
        plot_reliability(cal, path=args.plot)
    if args.json:
        doc = {
            "scenario": scenario.name,
            "seeds": [args.seeds.start, args.seeds.stop],
            "settings": results[0].settings(),
            "calibration": cal.to_dict(),
        }
        if args.plot is not None:
            doc["plot"] = str(args.plot)
        print(json.dumps(doc, indent=1))
        return 0
    settings = f"{scenario.reasoner} reasoner, {scenario.patrol} patrol"
    print(f"{scenario.name}: seeds {args.seeds.start}..{args.seeds.stop - 1}, {settings}")
    print(cal.table())
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
