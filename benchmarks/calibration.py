"""Calibration of the probabilistic reasoner's P(gone) on the paper's Exp. 1 and the households.

Run from the repository root::

    .venv/bin/python benchmarks/calibration.py                    # seeds 0:100, all cores
    .venv/bin/python benchmarks/calibration.py --update-doc       # and rewrite docs/calibration.md
    .venv/bin/python benchmarks/calibration.py --seeds 0:5 --plot /tmp/rel.png   # a quick look

Runs Exp. 1 and every household of ``ctxmem.sim.scenario.HOUSEHOLD_SCENARIOS`` with the
probabilistic reasoner and the active patrol over ``--seeds``, and prints, per scenario and
for the households pooled, the ECE, the largest bin's gap (MCE) and the Brier score of each
week's handed-over report and of every report (``ctxmem.sim.calibration``, 10 bins), as a
Markdown table. Writes the reliability diagram of Exp. 1 (weekly reports) to ``--plot``
(default ``docs/img/reliability-exp1.png``). With ``--update-doc`` the table, the command,
the commit and the machine replace what stands between the ``calibration-results`` markers
of ``docs/calibration.md``, so re-measuring after a change to the reasoner is this one command.

These are measurements of the estimate, not of speed: the runs are seeded, so the same code
gives the same figures on any machine; the time is printed for scale only.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

from _machine import machine

from ctxmem.cli.options import parse_seeds
from ctxmem.sim.calibration import Calibration, calibration, plot_reliability
from ctxmem.sim.runner import RunResult, run_seeds
from ctxmem.sim.scenario import HOUSEHOLD_SCENARIOS

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "calibration.md"
START = "<!-- calibration-results:start -->"
END = "<!-- calibration-results:end -->"
REASONER, PATROL, BINS = "probabilistic", "active", 10


def _pooled(per: dict[str, list[RunResult]], which: str) -> Calibration:
    runs = [r for name, rs in per.items() if name in HOUSEHOLD_SCENARIOS for r in rs]
    return calibration(runs, bins=BINS, which=which)


def _row(name: str, weekly: Calibration, every: Calibration) -> str:
    return (
        f"| {name} | {weekly.n:,} | {weekly.base_rate:.3f} | {weekly.mean_predicted:.3f} | "
        f"{weekly.ece:.3f} | "
        f"{weekly.max_calibration_error:.3f} | {weekly.brier:.3f} | {every.n:,} | "
        f"{every.ece:.3f} | {every.max_calibration_error:.3f} | {every.brier:.3f} |"
    )


def _commit() -> str:
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "diff", "--name-only", "HEAD", "--", "src"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout.split()
    except OSError:
        return "unknown"
    if dirty:
        return f"{sha or 'unknown'} with uncommitted changes to {', '.join(dirty)}"
    return sha or "unknown"


def measure(seeds: range, workers: int | None) -> tuple[dict[str, list[RunResult]], float]:
    """Every scenario's runs over ``seeds``, and the seconds they took."""
    start = time.perf_counter()
    per: dict[str, list[RunResult]] = {}
    for name in ("1", *HOUSEHOLD_SCENARIOS):
        key = int(name) if name.isdigit() else name
        runs = run_seeds(key, seeds, reasoner=REASONER, patrol=PATROL, workers=workers)
        per["paper-exp1" if key == 1 else name] = runs
    return per, time.perf_counter() - start


def table(per: dict[str, list[RunResult]]) -> str:
    """The Markdown table of the figures, one row per scenario and the households pooled."""
    lines = [
        "| scenario | weekly pairs | gone | mean P(gone) | ECE | MCE | Brier "
        "| report pairs | ECE | MCE | Brier |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, runs in per.items():
        weekly = calibration(runs, bins=BINS, which="weekly")
        every = calibration(runs, bins=BINS, which="reports")
        lines.append(_row(name, weekly, every))
    lines.append(_row("all six households", _pooled(per, "weekly"), _pooled(per, "reports")))
    return "\n".join(lines)


def update_doc(block: str) -> None:
    """Put ``block`` between the markers of docs/calibration.md."""
    text = DOC.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(START) + r".*?" + re.escape(END), re.DOTALL)
    if not pattern.search(text):
        sys.exit(f"{DOC}: no {START} ... {END} block to replace")
    DOC.write_text(pattern.sub(lambda _: f"{START}\n{block}\n{END}", text), encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=parse_seeds, default=range(100), metavar="A:B")
    ap.add_argument("--workers", type=int, default=None, help="default: all cores")
    ap.add_argument("--plot", type=Path, default=ROOT / "docs" / "img" / "reliability-exp1.png")
    ap.add_argument("--update-doc", action="store_true", help=f"rewrite the block in {DOC.name}")
    args = ap.parse_args()
    seeds: range = args.seeds
    per, seconds = measure(seeds, args.workers)
    exp1 = calibration(per["paper-exp1"], bins=BINS, which="weekly")
    ax = plot_reliability(exp1)
    ax.figure.suptitle(
        f"paper-exp1, seeds {seeds.start}..{seeds.stop - 1}, {REASONER} reasoner, "
        f"{PATROL} patrol\n(each week's handed-over report)",
        fontsize=9,
    )
    ax.figure.savefig(args.plot, dpi=110)
    command = "python benchmarks/calibration.py"
    if seeds != range(100):
        command += f" --seeds {seeds.start}:{seeds.stop}"
    block = "\n".join(
        [
            f"Seeds {seeds.start}..{seeds.stop - 1}, {REASONER} reasoner, {PATROL} patrol, "
            f"{BINS} bins; measured with `{command}` at commit {_commit()} on "
            f"{machine()} ({seconds:.0f} s for all runs).",
            "",
            table(per),
        ]
    )
    print(block)
    print()
    print(exp1.table())
    print(f"\nwrote {args.plot}")
    if args.update_doc:
        update_doc(block)
        print(f"updated {DOC}")


if __name__ == "__main__":
    main()
