"""The ``ctxmem`` command as a user meets it: exit statuses, one-line errors, pipes, limits."""

from __future__ import annotations

import doctest
import importlib
import json
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

import ctxmem._parallel
from ctxmem.cli import (
    EXIT_BROKEN_PIPE,
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    BadValue,
    int_option,
    main,
)
from ctxmem.cli.command import _join_dashed_values
from ctxmem.cli.options import MAX_SEEDS, parse_seeds
from ctxmem.cli.sim import MAX_WORK, parse_int_list
from ctxmem.exceptions import ScenarioError
from ctxmem.sim.scenario import builtin_scenario

#: The module (``ctxmem.sim.sweep`` as an attribute is the function of that name).
SWEEP_MODULE = importlib.import_module("ctxmem.sim.sweep")
CTXMEM = Path(sys.executable).with_name("ctxmem")
installed = pytest.mark.skipif(not CTXMEM.exists(), reason="the ctxmem script is not installed")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, prog: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), err
    return lines[0]


# -- the shape of the command line ---------------------------------------------------------


def test_no_command_prints_usage_to_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys)
    assert code == 2 and out == ""
    assert err.startswith("usage: ctxmem ") and "ctxmem --help" in err


def test_help_and_version_exit_zero_on_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "--help")
    assert code == 0 and err == "" and "simulate" in out and "Exit status" in out
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("ctxmem ")
    code, out, _ = run(capsys, "sweep", "--help")
    assert code == 0 and "--max-work" in out and "at most 10,000" in out


def test_negative_seeds_parse_as_a_value_and_are_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    for argv in (["--seeds", "-3:2"], ["--seeds=-3:2"]):
        code, _, err = run(capsys, "simulate", "-e", "1", *argv)
        line = one_error_line(err, "ctxmem simulate")
        assert code == 2 and "'-3:2'" in line and "never negative" in line
        assert "expected one argument" not in err


def test_dashed_values_are_glued_only_to_flags_that_take_one() -> None:
    argv = ["sweep", "--seeds", "-3:2", "--json", "-1", "--stcm-days", "-1-6", "--", "-5"]
    assert _join_dashed_values(argv, {"--json"}) == [
        "sweep",
        "--seeds=-3:2",
        "--json",
        "-1",
        "--stcm-days=-1-6",
        "--",
        "-5",
    ]
    assert _join_dashed_values(["-e", "-1", "--seed", "x"], set()) == ["-e", "-1", "--seed", "x"]


# -- errors while running ------------------------------------------------------------------


def _patch_simulate(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    def boom(_args: Any) -> int:
        raise exc

    monkeypatch.setattr("ctxmem.cli.sim.simulate_command", boom)


@pytest.mark.parametrize(
    ("exc", "code"),
    [
        (ScenarioError("The 'x' key of scenario 'y' must be 1.\nGot 2 instead."), 2),
        (KeyboardInterrupt(), EXIT_INTERRUPTED),
        (BrokenPipeError(32, "Broken pipe"), EXIT_BROKEN_PIPE),
        (PermissionError(13, "Permission denied", "/root/x.csv"), EXIT_FAILURE),
        (RuntimeError("oops"), EXIT_FAILURE),
        (RecursionError("too deep"), EXIT_FAILURE),
    ],
)
def test_every_failure_is_an_exit_status_and_at_most_one_line(
    exc: BaseException,
    code: int,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.delenv("CTXMEM_DEBUG", raising=False)
    _patch_simulate(monkeypatch, exc)
    got, out, err = run(capsys, "simulate", "-e", "1")
    assert got == code and out == ""
    if isinstance(exc, KeyboardInterrupt | BrokenPipeError):
        assert err == ""  # quiet, as a shell pipeline expects
    else:
        line = one_error_line(err, "ctxmem simulate")
        assert "Traceback" not in err
        if isinstance(exc, ScenarioError):
            assert "must be 1. Got 2 instead." in line  # its newline folded into one line
        elif isinstance(exc, OSError):
            assert "Permission denied" in line and "/root/x.csv" in line
        else:
            assert type(exc).__name__ in line and "CTXMEM_DEBUG=1" in line


def test_debug_variable_shows_the_traceback_of_a_bug(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("CTXMEM_DEBUG", "1")
    _patch_simulate(monkeypatch, RuntimeError("oops"))
    with pytest.raises(RuntimeError, match="oops"):
        main(["simulate", "-e", "1"])


# -- limits and the work ceiling -----------------------------------------------------------


@given(st.integers(0, 2**63 - 1), st.integers(1, MAX_SEEDS))
def test_seed_ranges_within_the_limits_parse(lo: int, n: int) -> None:
    hi = min(lo + n, 2**63)
    assert parse_seeds(f"{lo}:{hi}") == range(lo, hi)


@given(st.text(max_size=40))
def test_any_seeds_text_is_a_range_or_a_bad_value(text: str) -> None:
    try:
        r = parse_seeds(text)
    except BadValue as e:
        assert e.value == text
    else:
        assert 0 < len(r) <= MAX_SEEDS and r.start >= 0


@given(st.text(alphabet="0123456789,-+ x", max_size=30))
def test_any_list_text_is_a_short_list_or_a_bad_value(text: str) -> None:
    try:
        values = parse_int_list(text, 200)
    except BadValue as e:
        assert e.value == text
    else:
        assert 0 < len(values) <= 50 and all(1 <= v <= 200 for v in values)


@given(st.text(max_size=40))
def test_any_integer_flag_text_is_in_range_or_a_bad_value(text: str) -> None:
    try:
        v = int_option(1, 256)(text)
    except BadValue as e:
        assert e.value == text and e.constraint == "an integer in [1, 256]"
    else:
        assert 1 <= v <= 256


def test_a_huge_range_is_refused_without_being_built() -> None:
    with pytest.raises(BadValue):
        parse_int_list("1-" + "9" * 30, 200)
    with pytest.raises(BadValue):
        parse_seeds("0:" + "9" * 31)


def test_the_sweep_function_refuses_a_huge_axis_without_building_it() -> None:
    from ctxmem.exceptions import ValidationError

    for axis in ({"visits_per_day": range(1, 10**12)}, {"stcm_days": iter(int, 1)}):
        with pytest.raises(ValidationError, match="1 to 50 integers"):
            SWEEP_MODULE.sweep(3, seeds=range(1), workers=1, **axis)


def _big_scenario(tmp_path: Path) -> Path:
    doc = builtin_scenario(1).to_dict() | {"name": "big", "weeks": 100, "visits_per_day": 50}
    doc["events"] = []
    doc.pop("user_list", None)
    p = tmp_path / "big.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def test_work_above_the_default_ceiling_is_refused_before_it_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    big = str(_big_scenario(tmp_path))
    for argv in (
        ["simulate", big, "--seeds", f"0:{MAX_SEEDS}"],
        ["compare", big, "--seeds", f"0:{MAX_SEEDS}"],
        ["sweep", big, "--seeds", f"0:{MAX_SEEDS}", "--out", str(tmp_path / "o")],
    ):
        code, out, err = run(capsys, *argv)
        line = one_error_line(err, f"ctxmem {argv[0]}")
        assert code == 2 and out == "" and f"ceiling of {MAX_WORK:,}" in line, line
        assert "--max-work" in line
    assert not (tmp_path / "o").exists()


def test_max_work_lowers_or_raises_the_ceiling(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "simulate", "-e", "3", "--seeds", "0:2", "--max-work", "100")
    assert code == 2 and "ceiling of 100." in err
    code, out, _ = run(
        capsys, "simulate", "-e", "3", "--seeds", "0:2", "--workers", "1", "--max-work", "10000"
    )
    assert code == 0 and "2 seeds" in out


# -- sweep: --out and --dask are checked before the sweep runs -----------------------------


@pytest.fixture
def no_sweep(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    calls: list[Any] = []

    def sweep(*args: Any, **kwargs: Any) -> None:
        calls.append(args)
        raise AssertionError("the sweep ran")

    monkeypatch.setattr(SWEEP_MODULE, "sweep", sweep)
    return calls


def test_out_onto_a_file_or_into_a_missing_folder_is_refused_first(
    tmp_path: Path, no_sweep: list[Any], capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "results.csv"
    f.write_text("keep me", encoding="utf-8")
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "sweep.csv").mkdir()  # a folder where a file goes
    for out, why in (
        (f, "an existing file"),
        (tmp_path / "a" / "b", "does not exist"),
        (tmp_path / "old", "sweep.csv in it is not a file"),
    ):
        code, _, err = run(capsys, "sweep", "-e", "3", "--seeds", "0:2", "--out", str(out))
        line = one_error_line(err, "ctxmem sweep")
        assert code == 2 and why in line and repr(str(out)) in line
    assert no_sweep == [] and f.read_text(encoding="utf-8") == "keep me"


def test_out_in_a_folder_that_cannot_be_written_is_refused_first(
    tmp_path: Path, no_sweep: list[Any], capsys: pytest.CaptureFixture[str]
) -> None:
    # Nobody, root included, can create files in /proc: the check tries, it does not guess.
    code, _, err = run(capsys, "sweep", "-e", "3", "--out", "/proc/ctxmem-sweep")
    assert code == 2 and "'/proc' cannot be written to" in one_error_line(err, "ctxmem sweep")
    code, _, err = run(capsys, "sweep", "-e", "3", "--out", "/proc")
    assert code == 2 and "cannot write to" in one_error_line(err, "ctxmem sweep")
    if os.geteuid() != 0:  # permission bits stop everyone but root
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            code, _, err = run(capsys, "sweep", "-e", "3", "--out", str(ro / "new"))
        finally:
            ro.chmod(0o700)
        assert code == 2 and "cannot be written to" in one_error_line(err, "ctxmem sweep")
    assert no_sweep == [] and list(tmp_path.iterdir()) in ([], [tmp_path / "ro"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_an_unreachable_dask_address_fails_fast_naming_it(
    tmp_path: Path,
    no_sweep: list[Any],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("distributed")
    monkeypatch.setattr(ctxmem._parallel, "DASK_CONNECT_TIMEOUT_S", 0.5)
    address = f"tcp://127.0.0.1:{_free_port()}"
    for addr, why in ((address, "nothing answered within 0.5 s"), ("nonsense", "port")):
        code, _, err = run(
            capsys, "sweep", "-e", "3", "--dask", addr, "--out", str(tmp_path / "o"), "--no-plot"
        )
        line = one_error_line(err, "ctxmem sweep")
        assert code == 2 and repr(addr) in line and why in line, line
    assert no_sweep == [] and not (tmp_path / "o").exists()


# -- paper figures only for the paper's household ------------------------------------------


def _write(tmp_path: Path, name: str, doc: dict[str, Any]) -> str:
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return str(p)


def test_paper_figures_follow_the_content_not_the_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paper = builtin_scenario(1).to_dict()
    edited = paper | {"views_per_context": 6}  # still named "paper-exp1"
    renamed = paper | {"name": "my-copy"}
    paper_list = ["--check-within", "0"]  # the paper's system: every reported item listed
    cases = [
        (_write(tmp_path, "edited", edited), paper_list, None),
        (_write(tmp_path, "renamed", renamed), paper_list, "Paper (one run):"),
        ("-e1", [*paper_list, "--reasoner", "probabilistic"], "Paper (one run, its own settings):"),
        ("-e1", [], "Paper (one run, its own settings):"),  # the runtime's unchecked list
    ]
    for source, extra, expect in cases:
        args = ["-e", "1"] if source == "-e1" else [source]
        for seeds in (["--seed", "0"], ["--seeds", "0:2", "--workers", "1"]):
            code, out, _ = run(capsys, "simulate", *args, *seeds, *extra)
            assert code == 0
            if expect is None:
                assert "Paper (one run" not in out and "paper, Exp. 1" not in out
            else:
                assert expect in out


# -- the installed script, as a shell runs it ----------------------------------------------


def _script(*argv: str, **kw: Any) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "CTXMEM_DEBUG"}
    return subprocess.run(
        [str(CTXMEM), *argv], capture_output=True, text=True, timeout=120, env=env, **kw
    )


@installed
def test_installed_script_errors(tmp_path: Path) -> None:
    r = _script()
    assert r.returncode == 2 and r.stdout == "" and r.stderr.startswith("usage: ctxmem")
    r = _script("simulate", "-e", "1", "--seeds", "-3:2")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "never negative" in r.stderr
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000, encoding="utf-8")
    binary = tmp_path / "binary.json"
    binary.write_bytes(bytes(range(256)))
    for cmd in ("simulate", "compare", "sweep"):
        for f in (deep, binary):
            r = _script(cmd, str(f), cwd=tmp_path)
            assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
            assert r.stderr.startswith(f"ctxmem {cmd}: error: The scenario file")
            assert "Traceback" not in r.stderr


@installed
def test_installed_script_into_a_pipe_closed_early_exits_quietly() -> None:
    with subprocess.Popen(
        [str(CTXMEM), "simulate", "-e", "3", "--seeds", "0:40", "--workers", "1", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    ) as p:
        assert p.stdout is not None and p.stderr is not None
        assert p.stdout.read(10)  # what `| head -c 10` reads, then it goes away
        p.stdout.close()
        err = p.stderr.read()
        code = p.wait(timeout=120)
    assert code == EXIT_BROKEN_PIPE and err == b""


@installed
def test_ctrl_c_during_a_pool_run_exits_130_quietly_and_ends_the_workers() -> None:
    import signal
    import time

    argv = [str(CTXMEM), "simulate", "-e", "1", "--seeds", "0:5000", "--workers", "2"]
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    ) as p:
        time.sleep(3)  # let the pool start: the run takes far longer than this
        os.killpg(p.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        out, err = p.communicate(timeout=60)  # EOF only once every worker is gone too
    assert p.returncode == EXIT_INTERRUPTED and err == b"" and out == b""


def test_the_guide_states_the_limits_the_code_applies() -> None:
    from ctxmem.bench import MAX_SUBJECTS
    from ctxmem.cli.sim import MAX_GRID_VALUES, MAX_WORK_CEILING, MAX_WORKERS
    from ctxmem.sim.scenario import MAX_DAYS_PER_WEEK, MAX_VISITS_PER_DAY

    text = (Path(__file__).parents[2] / "docs" / "simulator.md").read_text(encoding="utf-8")
    guide = " ".join(text.split())
    assert MAX_WORK_CEILING == 10**12 and "1 to 10¹²" in guide
    for text in (
        f"at most {MAX_SEEDS:,} seeds (`ctxmem.cli.options.MAX_SEEDS`)",
        f"1 to {MAX_DAYS_PER_WEEK} (`MAX_DAYS_PER_WEEK`)",
        f"1 to {MAX_VISITS_PER_DAY} (`MAX_VISITS_PER_DAY`)",
        f"at most {MAX_GRID_VALUES} values (`MAX_GRID_VALUES`)",
        f"1 to {MAX_WORKERS} (`MAX_WORKERS`)",
        f"(default {MAX_WORK:,}, `MAX_WORK`)",
        f"Above {MAX_WORK:,} units",
        f"`bench shj --subjects N` | 1 to {MAX_SUBJECTS:,}",
        f"`demo --seeds N` | 0 to {MAX_SEEDS:,}",
    ):
        assert text in guide, text


# -- the modules' own examples -------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["ctxmem.cli.options", "ctxmem.cli.sim", "ctxmem.sim.report", "ctxmem.sim.sweep"]
)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
