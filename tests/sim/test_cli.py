"""``ctxmem simulate`` and ``ctxmem sweep``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from tests.fresh_python import imported

from ctxmem.cli import main


def _names(x: Any) -> bool:
    return isinstance(x, list) and all(isinstance(i, str) for i in x)


def check_report(r: dict[str, Any]) -> None:
    for k in ("week", "day"):
        assert isinstance(r[k], int) and r[k] >= 1
    for k in ("missing", "in_storage", "truth_missing", "truth_in_storage", "tp", "fp", "fn"):
        assert _names(r[k]), k
    assert set(r["tp"]) | set(r["fp"]) == set(r["missing"])
    assert set(r["tp"]) | set(r["fn"]) == set(r["truth_missing"])


def check_totals(t: dict[str, Any]) -> None:
    for k in ("tp", "fp", "fn"):
        assert isinstance(t[k], int) and t[k] >= 0
    for k in ("precision", "recall", "f1"):
        assert isinstance(t[k], float) and 0.0 <= t[k] <= 1.0


def check_run(doc: dict[str, Any]) -> None:
    assert isinstance(doc["seed"], int) and isinstance(doc["scenario"], str)
    assert isinstance(doc["reports"], list) and doc["reports"]
    for r in doc["reports"]:
        check_report(r)
    check_totals(doc["totals"])
    assert doc["totals"]["tp"] == sum(len(w["tp"]) for w in doc["weeks"])
    assert set(doc["noise"]) == {"teaching", "patrol", "storage"}


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_one_seed_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "simulate", "--experiment", "1", "--seed", "2", "--json")
    assert code == 0
    doc = json.loads(out)
    check_run(doc)
    assert doc["seed"] == 2 and doc["scenario"] == "paper-exp1"
    assert [(r["week"], r["day"]) for r in doc["reports"]][:3] == [(1, 2), (1, 4), (1, 6)]


def test_simulate_many_seeds_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys, "simulate", "-e", "3", "--seeds", "0:3", "--json", "--workers", "1"
    )
    assert code == 0 and err == ""  # no progress bar when not on a terminal
    doc = json.loads(out)
    assert [r["seed"] for r in doc["runs"]] == [0, 1, 2]
    for r in doc["runs"]:
        check_run(r)
    assert doc["summary"]["total"]["f1"]["n"] == 3


def test_simulate_tables_piped_use_markers(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "simulate", "-e", "1", "--seed", "0")
    assert code == 0
    assert "\x1b[" not in out
    assert "Week 1" in out and "Week 3" in out and "Total over 3 weeks" in out
    assert "!" in out and "Markers:" in out
    assert "user's list: banana, mouse" in out
    code, out, _ = run(capsys, "simulate", "-e", "1", "--seed", "0", "--color", "always")
    assert "\x1b[31m" in out


def test_simulate_summary_table(capsys: pytest.CaptureFixture[str]) -> None:
    line = "simulate -e 2 --seeds 0:4 --workers 1 --stcm-days 3 --visits-per-day 4 --noise counted"
    code, out, _ = run(capsys, *line.split())
    assert code == 0
    assert "4 seeds" in out and "STCM 3 days" in out and "4 visits/day" in out
    assert "miss 0.25" in out and "± " in out and "\nall " in out


def test_simulate_user_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "flat.json"
    p.write_text(
        json.dumps(
            {
                "name": "flat",
                "contexts": {"kitchen": ["milk", "tea"], "desk": ["pen"]},
                "weeks": 1,
                "days_per_week": 4,
                "events": [{"week": 1, "day": 1, "remove": "tea"}],
            }
        )
    )
    code, out, _ = run(capsys, "simulate", str(p), "--seed", "1", "--json")
    assert code == 0
    doc = json.loads(out)
    check_run(doc)
    assert doc["weeks"][0]["truth_missing"] == ["tea"]


def test_malformed_scenario_is_an_error_naming_key_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bad.json"
    p.write_text(
        json.dumps(
            {
                "name": "bad",
                "contexts": {"kitchen": ["milk"]},
                "events": [{"week": 1, "day": 2, "move": "milk", "to": "garage"}],
            }
        )
    )
    code, out, err = run(capsys, "simulate", str(p))
    assert code == 2 and out == ""
    assert "'events[0].to'" in err and "'garage'" in err


def test_scenario_and_experiment_are_exclusive(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "simulate")
    assert code == 2 and "exactly one" in err
    code, _, err = run(capsys, "simulate", "-e", "1", "--seeds", "5:2")
    assert code == 2 and "'--seeds'" in err and "'5:2'" in err
    code, _, err = run(capsys, "simulate", "-e", "1", "--seed", "1", "--seeds", "0:2")
    assert code == 2 and "not allowed with" in err and err.startswith("usage: ctxmem simulate")


def test_sweep_writes_csv_png_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s"
    code, text, _ = run(
        capsys,
        "sweep",
        "-e",
        "3",
        "--seeds",
        "0:3",
        "--stcm-days",
        "1-2",
        "--visits-per-day",
        "2,4",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert code == 0 and "best mean F1" in text
    rows = (out / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("stcm_days,visits_per_day,seeds,recall_mean")
    assert len(rows) == 1 + 4
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["stcm_days"] == [1, 2] and doc["visits_per_day"] == [2, 4]
    assert len(doc["cells"]) == 4 and doc["n_seeds"] == 3


class FakeTTY:
    def __init__(self, tty: bool) -> None:
        self.tty = tty
        self.text = ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass


def test_progress_bar_only_on_a_terminal() -> None:
    from ctxmem.sim.report import ProgressBar

    tty = FakeTTY(True)
    bar = ProgressBar("runs", stream=tty)  # type: ignore[arg-type]
    for k in range(1, 6):
        bar(k, 5)
    assert "runs [" in tty.text and "5/5" in tty.text and tty.text.endswith("\n")
    pipe = FakeTTY(False)
    bar = ProgressBar("runs", stream=pipe)  # type: ignore[arg-type]
    bar(5, 5)
    assert pipe.text == ""


def test_sweep_on_a_dask_cluster_by_address(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    distributed = pytest.importorskip("distributed")
    args = [
        "sweep",
        "-e",
        "3",
        "--seeds",
        "0:2",
        "--stcm-days",
        "2",
        "--visits-per-day",
        "3",
        "--no-plot",
        "--json",
    ]
    code, local, _ = run(capsys, *args, "--workers", "1", "--out", str(tmp_path / "a"))
    assert code == 0
    with distributed.LocalCluster(
        processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None
    ) as cluster:
        code, remote, _ = run(
            capsys, *args, "--dask", cluster.scheduler_address, "--out", str(tmp_path / "b")
        )
    assert code == 0 and json.loads(remote) == json.loads(local)
    assert not (tmp_path / "b" / "sweep.png").exists()


def test_importing_the_simulator_stays_light() -> None:
    code = "import ctxmem.sim, ctxmem.cli.sim, ctxmem.reasoning.patrol"
    assert imported(code, ("matplotlib", "dask", "distributed", "torch", "cv2")) == []
