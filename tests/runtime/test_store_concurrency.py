"""Two processes appending to one database lose nothing and agree on the final state."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ctxmem.encoding import Detection
from ctxmem.runtime import GroceryReminder
from runtime._workers import APPEND_PARAMS, HOUSEHOLD, fingerprint

WORKER = Path(__file__).with_name("_workers.py")
VIEWS = 1500  # per process


def taught(db: Path) -> int:
    """Teach and learn the household in a new database; returns its events."""
    with GroceryReminder.open(db, **APPEND_PARAMS) as r:
        for _ in range(3):
            for context, items in HOUSEHOLD.items():
                r.teach(context, [Detection(i) for i in items])
        r.learn_contexts()
        return r.last_seq


@pytest.mark.slow
def test_two_processes_appending_lose_nothing_and_agree(tmp_path: Path) -> None:
    db = tmp_path / "shared.db"
    setup = taught(db)
    total = setup + 2 * VIEWS
    procs = [
        subprocess.Popen(
            [sys.executable, str(WORKER), "append", str(db), str(w), str(VIEWS), str(total)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for w in range(2)
    ]
    outs = []
    for proc in procs:
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        outs.append(out.split("\n"))
    seqs = [[int(x) for x in lines[1:-2]] for lines in outs]
    finals = [lines[-2].split() for lines in outs]

    # Every returned call is in the log once, under the seq its process was told.
    assert all(len(s) == VIEWS for s in seqs)
    assert set(seqs[0]).isdisjoint(seqs[1])
    assert sorted(seqs[0] + seqs[1]) == list(range(setup + 1, total + 1))
    # The processes interleaved (each waits half-way for the other's first view).
    assert max(seqs[0]) > min(seqs[1]) and max(seqs[1]) > min(seqs[0])

    with GroceryReminder.open(db) as r:
        observed = r.history(kind="observe")
        assert [e.seq for e in observed] == list(range(setup + 1, total + 1))
        # Both processes ended in the state the whole log gives.
        assert finals[0] == finals[1] == ["final", str(total), fingerprint(r)]
        # ... which is the state of one reminder given the same calls in the log's order.
        memory = GroceryReminder(**APPEND_PARAMS)
        for event in r.history():
            if event.kind == "teach":
                dets = [Detection(d["label"], d["confidence"]) for d in event.payload["detections"]]
                memory.teach(event.payload["context"], dets)
            elif event.kind == "learn":
                memory.learn_contexts()
            else:
                dets = [Detection(d["label"], d["confidence"]) for d in event.payload["detections"]]
                memory.observe(dets, event.payload["context"], event.day)  # type: ignore[arg-type]
        assert fingerprint(memory) == fingerprint(r)
        report = r.end_day(2)
        assert report is not None
        assert report.to_dict() == memory.end_day(2).to_dict()  # type: ignore[union-attr]
