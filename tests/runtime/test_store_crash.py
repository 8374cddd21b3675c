"""Killing a writer at random moments loses no returned call and breaks nothing.

A child process (``_workers.py crash``) goes through a deterministic script of teaching,
learning, patrol views, ends of day, user lists and resets on one database, printing each
call's ``seq`` once the call returned. The parent SIGKILLs it after a random delay, 20 times
(``CTXMEM_CRASH_KILLS=500`` runs a longer soak of the same test). After each kill, reopening
the database must find every call the child reported (and at most one more, the call that
was committing when it died), pass SQLite's integrity check, and give the same next report as
an in-memory reminder that never crashed and got the same calls.
"""

from __future__ import annotations

import os
import random
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ctxmem.runtime import GroceryReminder
from runtime._workers import PARAMS, apply, call_at

WORKER = Path(__file__).with_name("_workers.py")
KILLS = int(os.environ.get("CTXMEM_CRASH_KILLS", "20"))


def start_worker(db: Path) -> tuple[subprocess.Popen[str], int]:
    """Start the crash worker; returns it and the seq it starts from, once it is ready."""
    proc = subprocess.Popen(
        [sys.executable, str(WORKER), "crash", str(db)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], 60)
    line = proc.stdout.readline() if ready else ""
    if not line.startswith("ready "):
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"the worker did not start: {line!r} {err}")
    return proc, int(line.split()[1])


def next_report(
    durable: GroceryReminder, memory: GroceryReminder, start: int
) -> tuple[int, object]:
    """Give both reminders the script's calls from ``start`` up to the next report.

    Returns the index after that call and the durable reminder's report (checked equal).
    """
    i = start
    while True:
        call = call_at(i)
        got, want = apply(durable, call), apply(memory, call)
        assert got == want, f"call {i} ({call[0]}) differs"
        i += 1
        if call[0] == "end_day" and got is not None:
            return i, got


@pytest.mark.slow
def test_sigkill_at_random_moments_loses_no_returned_call(tmp_path: Path) -> None:
    db = tmp_path / "robot.db"
    rng = random.Random(20261215)
    memory = GroceryReminder(**PARAMS)  # never crashes: gets the calls the log holds
    applied = 0
    for kill in range(KILLS):
        proc, start = start_worker(db)
        assert start == applied
        try:
            proc.wait(timeout=rng.uniform(0.02, 0.3))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
        out, err = proc.communicate()
        assert proc.returncode == -signal.SIGKILL, f"kill {kill}: the worker failed: {err}"
        reported = [int(x) for x in out.split()]
        assert reported == list(range(start + 1, start + 1 + len(reported)))
        last = reported[-1] if reported else start

        with GroceryReminder.open(db) as durable:
            found = durable.last_seq
            assert last <= found <= last + 1, f"kill {kill}: reported {last}, found {found}"
            assert durable.integrity_check() == ()
            assert [e.seq for e in durable.history()] == list(range(1, found + 1))
            for i in range(applied, found):
                apply(memory, call_at(i))
            applied, report = next_report(durable, memory, found)
            assert report == durable.report.to_dict()  # type: ignore[union-attr]
    # The kills fell at many places of the script: several days of patrol were lived.
    assert applied > 200
