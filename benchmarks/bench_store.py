"""Reopening a durable reminder that holds a year of patrol, against the same calls in memory.

    python benchmarks/bench_store.py [--days 365] [--repeats 7]

Builds, for each reasoner, a database of a taught household followed by a year of patrol
(3 visits a day, the end of every day, a report every 2 days with its storage check), then
prints medians over ``--repeats`` of:

* ``reopen``: ``GroceryReminder.open(path)``: checking the file, reading the log and replaying
  every event through the reminder's code (every report compared with the stored one);
* ``full replay``: ``check_database(path)`` (``ctxmem check``): the integrity check and a replay
  of the whole log, as after an upgrade of ctxmem, whose snapshots no longer apply;
* ``in memory``: the same calls on a plain ``GroceryReminder`` (the baseline: what replay
  cannot go below);
* ``one observe``: one recorded patrol view on the open database (a committed transaction).

Each figure is measured twice, in child processes: with the BLAS libraries' default threads,
and with one thread (``OPENBLAS_NUM_THREADS=1`` and the like).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _machine import machine

from ctxmem.encoding import Detection
from ctxmem.runtime import GroceryReminder, check_database

HOUSEHOLD = {
    "kitchen": ["milk", "apple", "cereal", "bread", "butter", "eggs", "coffee"],
    "home_office": ["book", "mouse", "pen", "tape", "stapler"],
    "living_room": ["remote", "candle", "tissues", "magazine"],
    "storage_space": ["cereal", "tissues", "pen", "coffee"],
}
SINGLE_THREAD = {
    name: "1"
    for name in (
        "OPENBLAS_NUM_THREADS",
        "OMP_NUM_THREADS",
        "MKL_NUM_THREADS",
        "BLIS_NUM_THREADS",
        "VECLIB_MAXIMUM_THREADS",
        "NUMEXPR_NUM_THREADS",
    )
}


def patrol_year(reminder: GroceryReminder, days: int, seed: int = 0) -> int:
    """Teach the household, learn, and patrol ``days`` days; returns the calls made."""
    rng = np.random.default_rng(seed)
    calls = 0
    for context, items in HOUSEHOLD.items():
        for _ in range(5):
            shown = [Detection(i) for i in items if rng.random() < 0.9]
            reminder.teach(context, shown, allow_empty=True)
            calls += 1
    reminder.learn_contexts()
    calls += 1
    patrolled = [c for c in HOUSEHOLD if c != "storage_space"]
    gone: set[str] = set()
    for day in range(1, days + 1):
        if rng.random() < 0.1:  # an item runs out now and then; shopping restocks it
            gone.add(str(rng.choice(HOUSEHOLD["kitchen"])))
        for _ in range(3):
            context = patrolled[int(rng.integers(len(patrolled)))]
            seen = [
                Detection(i, float(rng.uniform(0.5, 1.0)))
                for i in HOUSEHOLD[context]
                if i not in gone and rng.random() < 0.8
            ]
            reminder.observe(seen, context, day)
            calls += 1
        report = reminder.end_day(day, look=lambda c: [Detection("cereal"), Detection("pen")])
        calls += 1
        if report is not None and day % 14 == 0:
            reminder.reset()
            gone.clear()
            calls += 1
    return calls


def median_seconds(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def measure(days: int, repeats: int) -> dict[str, Any]:
    """The figures of one process (the BLAS threads are set by its environment)."""
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as folder:
        for reasoner in ("product", "probabilistic"):
            path = Path(folder) / f"{reasoner}.db"
            with GroceryReminder.open(path, reasoner=reasoner) as r:
                calls = patrol_year(r, days)
                events = len(r.history())

            def reopen(path: Path = path) -> None:
                GroceryReminder.open(path).close()

            def in_memory(reasoner: str = reasoner) -> None:
                patrol_year(GroceryReminder(reasoner=reasoner), days)

            with GroceryReminder.open(path) as r:

                def observe(r: GroceryReminder = r) -> None:
                    r.observe([Detection("milk")], "kitchen", days + 1)

                one_observe = median_seconds(observe, repeats * 10)
            out[reasoner] = {
                "calls": calls,
                "events": events,
                "file_bytes": path.stat().st_size + _size(Path(f"{path}-wal")),
                "reopen_s": median_seconds(reopen, repeats),
                "full_replay_s": median_seconds(lambda path=path: check_database(path), repeats),
                "in_memory_s": median_seconds(in_memory, repeats),
                "observe_s": one_observe,
            }
    return out


def _size(path: Path) -> int:
    return path.stat().st_size if path.exists() else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=int, default=365)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(measure(args.days, args.repeats)))
        return
    print(f"{machine()}; {args.days} days, 3 visits a day; medians of {args.repeats} repeats")
    cmd = [sys.executable, __file__, "--child", f"--days={args.days}", f"--repeats={args.repeats}"]
    print(
        f"{'reasoner':<14} {'BLAS threads':<13} {'events':>6} {'file':>8} "
        f"{'reopen':>9} {'full replay':>12} {'in memory':>10} {'one observe':>12}"
    )
    for label, extra in (("default", {}), ("1", SINGLE_THREAD)):
        env = {**os.environ, **extra}
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        for reasoner, f in json.loads(done.stdout).items():
            print(
                f"{reasoner:<14} {label:<13} {f['events']:>6} {f['file_bytes'] / 1e6:>6.2f}MB "
                f"{f['reopen_s'] * 1e3:>7.0f}ms {f['full_replay_s'] * 1e3:>10.0f}ms "
                f"{f['in_memory_s'] * 1e3:>8.0f}ms "
                f"{f['observe_s'] * 1e3:>10.2f}ms"
            )


if __name__ == "__main__":
    main()
