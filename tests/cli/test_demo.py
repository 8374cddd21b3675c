from __future__ import annotations

import pytest

from ctxmem.cli import main


def test_demo_prints_the_three_tables_and_the_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--seeds", "2", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    for exp in (1, 2, 3):
        assert f"paper-exp{exp} · seed 0" in out
        assert f"Exp. {exp} " in out
    assert "ctxmem: probabilistic, active, mean of 2 seeds" in out


def test_demo_rejects_negative_seeds_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--seeds", "-1"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == (
        "ctxmem demo: error: The '--seeds' option must be an integer in [0, 10000]. "
        "Got '-1' instead.\n"
    )
