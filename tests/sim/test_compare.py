from __future__ import annotations

import json

import pytest

from ctxmem.cli import main
from ctxmem.exceptions import ValidationError
from ctxmem.sim.compare import compare, format_comparison


def test_arms_share_seeds_noise_and_random_visits() -> None:
    c = compare(2, range(3), [("product", "random"), ("probabilistic", "random")])
    base, other = c.arms
    for a, b in zip(base.results, other.results, strict=True):
        assert a.seed == b.seed
        assert a.visits == b.visits  # same patrol stream: same visits
        assert a.noise == b.noise  # same perception noise
    d = c.difference(1, "f1")
    assert d.n == 3
    assert d.mean == pytest.approx(sum(other.per_seed("f1")) / 3 - sum(base.per_seed("f1")) / 3)
    w, t, lo = c.wins(1, "false_alarms_per_week")
    assert w + t + lo == 3
    text = format_comparison(c)
    assert "product + random" in text and "paired difference" in text


def test_bad_arms_fail_before_running() -> None:
    with pytest.raises(ValidationError, match="'arms' parameter of compare"):
        compare(1, range(2), [])
    with pytest.raises(ValidationError, match="'arms'"):
        compare(1, range(2), [("product",)])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match="'reasoner'"):
        compare(1, range(2), [("oracle", "random")])


def test_compare_command_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["compare", "-e", "3", "--seeds", "0:2", "--patrols", "random,active", "--json"]) == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["baseline"] == "product + random"
    assert [(a["reasoner"], a["patrol"]) for a in doc["arms"]] == [
        ("product", "random"),
        ("probabilistic", "random"),
        ("product", "active"),
        ("probabilistic", "active"),
    ]
    for arm in doc["arms"]:
        assert set(arm["per_seed"]) == {"recall", "precision", "f1", "false_alarms_per_week"}
        assert len(arm["per_seed"]["f1"]) == 2
        assert arm["difference"]["f1"]["n"] == 2
    assert doc["arms"][0]["difference"]["f1"]["mean"] == 0.0


def test_reports_carry_the_reasoners_records() -> None:
    from ctxmem.sim.runner import run_experiment

    r = run_experiment(1, seed=2, reasoner="probabilistic")
    last = r.reports[-1]
    assert {i["name"] for i in last.items if not i["in_storage"]} == set(last.missing)
    for item in last.items:
        assert 0.0 <= item["probability"] <= 1.0
        assert {"last_seen", "expected_in", "informative_visits_since"} <= set(item["explanation"])
    assert r.to_dict()["reports"][-1]["items"] == list(last.items)
