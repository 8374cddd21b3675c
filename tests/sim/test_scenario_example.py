"""The example household shipped for users to copy: it loads, runs, and the docs show it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ctxmem.cli import main
from ctxmem.sim import run_experiment
from ctxmem.sim.scenario import EXAMPLE_SCENARIO, load_scenario, resolve_scenario

ROOT = Path(__file__).resolve().parents[2]
DOCS_COPY = ROOT / "docs" / "examples" / "my-house.json"


def test_the_example_ships_in_the_package_and_loads() -> None:
    s = load_scenario(EXAMPLE_SCENARIO)
    assert s.name == "example-house" and s.description
    assert s.patrolled == ("kitchen", "living_room", "bathroom")
    assert s.storage_contexts == ("pantry",)
    assert {e.kind for e in s.events} == {"remove", "move", "restock"}
    assert any(e.source == "pantry" for e in s.events)  # a spare used up
    assert s.user_list is not None and s.user_list.week == 2


def test_the_docs_copy_is_the_shipped_file() -> None:
    assert DOCS_COPY.read_bytes() == EXAMPLE_SCENARIO.read_bytes()
    assert resolve_scenario(DOCS_COPY) == load_scenario(EXAMPLE_SCENARIO)


def test_the_docs_show_the_example_as_it_is() -> None:
    text = (ROOT / "docs" / "simulator.md").read_text(encoding="utf-8")
    section = text[text.index("## Scenario files") : text.index("## Perception noise")]
    shown = json.loads(re.findall(r"```json\n(.*?)```", section, flags=re.DOTALL)[0])
    real = json.loads(EXAMPLE_SCENARIO.read_text(encoding="utf-8"))
    shown.pop("description")  # abridged on the page
    real.pop("description")
    assert shown == real
    assert "docs/examples/my-house.json" in section


def test_the_example_runs_with_the_truth_its_events_make() -> None:
    r = run_experiment(DOCS_COPY, seed=0)
    # week 1: milk removed then bought again; bread gone; the bathroom's toothpaste used,
    # with a spare in the pantry
    assert r.weeks[0].truth_missing == ("bread",)
    assert r.weeks[0].truth_in_storage == ("toothpaste",)
    # week 2: eggs gone, the last coffee used (the pantry's spare first), the apples eaten;
    # the toilet roll has spares
    assert r.weeks[1].truth_missing == ("apple", "coffee", "eggs")
    assert r.weeks[1].truth_in_storage == ("toilet_paper",)


def test_ctxmem_simulate_runs_the_docs_copy(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["simulate", str(DOCS_COPY), "--seed", "3", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)
    assert doc["scenario"] == "example-house" and doc["seed"] == 3
    assert len(doc["weeks"]) == 2
