"""Every sub-command, every flag, bad values: each is one clear error line, never a traceback.

Two shapes of error, both exit status 2 on stderr with nothing on stdout:

* ``line``: a known flag got a bad value, or the input is bad: exactly one line,
  ``ctxmem CMD: error: …``, naming the flag (or file) and the value;
* ``usage``: the command line has the wrong shape (an unknown flag, a missing
  value, flags that exclude each other): the usage of the sub-command at fault,
  then one error line.

``{file}`` in an argument is replaced by an existing plain file, ``{dir}`` by an
existing folder, ``{missing}`` by a path that does not exist.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ctxmem.cli import main

HUGE = "1" + "0" * 12
FAKE = "tests.robot.fake_robot:perceive"  # a perceiver that imports
# fmt: off
LINE_ERRORS: list[tuple[str, str]] = [
    # simulate: every flag
    ("simulate -e 1 --seed -1", "'--seed'"),
    ("simulate -e 1 --seed nan", "'nan'"),
    ("simulate -e 1 --seed inf", "'inf'"),
    ("simulate -e 1 --seed 1.5", "'1.5'"),
    ("simulate -e 1 --seed x", "'x'"),
    ("simulate -e 1 --seed=", "''"),
    ("simulate -e 1 --seed " + "9" * 40, "'--seed'"),
    ("simulate -e 1 --seeds -3:2", "never negative"),
    ("simulate -e 1 --seeds 0:" + HUGE, "at most 10,000"),
    ("simulate -e 1 --seeds 5:2", "'5:2'"),
    ("simulate -e 1 --seeds 3:3", "'3:3'"),
    ("simulate -e 1 --seeds 0", "A:B"),
    ("simulate -e 1 --seeds a:b", "'a:b'"),
    ("simulate -e 1 --seeds 0:nan", "'0:nan'"),
    ("simulate -e 1 --seeds 0:inf", "'0:inf'"),
    ("simulate -e 1 --seeds 1:2:3", "'1:2:3'"),
    ("simulate -e 1 --seeds=", "''"),
    ("simulate -e 1 --stcm-days 0", "'--stcm-days'"),
    ("simulate -e 1 --stcm-days -1", "'-1'"),
    ("simulate -e 1 --stcm-days " + HUGE, "[1, 31]"),
    ("simulate -e 1 --stcm-days nan", "'nan'"),
    ("simulate -e 1 --stcm-days 7", "'--stcm-days' option"),  # longer than the 6-day week
    ("simulate -e 1 --visits-per-day 0", "'--visits-per-day'"),
    ("simulate -e 1 --visits-per-day 201", "[1, 200]"),
    ("simulate -e 1 --visits-per-day " + HUGE, "[1, 200]"),
    ("simulate -e 1 --visits-per-day inf", "'inf'"),
    ("simulate -e 1 --workers 0", "'--workers'"),
    ("simulate -e 1 --workers -2", "'-2'"),
    ("simulate -e 1 --workers 257", "[1, 256]"),
    ("simulate -e 1 --workers many", "'many'"),
    ("simulate -e 1 --max-work 0", "'--max-work'"),
    ("simulate -e 1 --max-work " + HUGE + "0", "'--max-work'"),
    ("simulate -e 1 --max-work 1", "ceiling of 1"),
    ("simulate -e 1 --noise loud", "'default', 'counted'"),
    ("simulate -e 1 --noise=", "'--noise'"),
    ("simulate -e 1 --color sometimes", "'auto', 'always', 'never'"),
    ("simulate -e 0", "'--experiment'"),
    ("simulate -e 4", "one of 1, 2, 3"),
    ("simulate -e one", "'one'"),
    ("simulate -e=", "'--experiment'"),
    ("simulate -e 1 --reasoner=", "'--reasoner'"),
    ("simulate -e 1 --reasoner psychic", "'--reasoner' option"),
    ("simulate -e 1 --patrol=", "'--patrol'"),
    ("simulate -e 1 --patrol teleport", "'teleport'"),
    ("simulate", "Got neither instead"),
    ("simulate {file} -e 1", "Got both '--experiment 1' and"),
    ("simulate {missing}", "an existing file"),
    ("simulate {dir}", "scenario file"),
    ("simulate {file}", "scenario file"),
    ("simulate ''", "'SCENARIO.json'"),
    # sweep: every flag
    ("sweep -e 1 --seeds 0:" + HUGE, "at most 10,000"),
    ("sweep -e 1 --seeds -3:2", "never negative"),
    ("sweep -e 1 --stcm-days 0", "'--stcm-days'"),
    ("sweep -e 1 --stcm-days 1-1000000000", "[1, 31]"),
    ("sweep -e 1 --stcm-days 3-1", "'3-1'"),
    ("sweep -e 1 --stcm-days 1-", "'1-'"),
    ("sweep -e 1 --stcm-days -3", "'-3'"),
    ("sweep -e 1 --stcm-days 1,,2", "'1,,2'"),
    ("sweep -e 1 --stcm-days nan", "'nan'"),
    ("sweep -e 1 --stcm-days 1-7", "'--stcm-days' option"),  # 7 days in a 6-day week
    ("sweep -e 1 --visits-per-day 1-1000000000", "[1, 200]"),
    ("sweep -e 1 --visits-per-day 0", "'--visits-per-day'"),
    ("sweep -e 1 --visits-per-day 201", "[1, 200]"),
    ("sweep -e 1 --visits-per-day 1-60", "at most 50 values"),
    ("sweep -e 1 --visits-per-day=", "''"),
    ("sweep -e 1 --workers 0", "'--workers'"),
    ("sweep -e 1 --max-work 1", "ceiling of 1"),
    ("sweep -e 1 --noise loud", "'--noise'"),
    ("sweep -e 1 --reasoner psychic", "'psychic'"),
    ("sweep -e 1 --dask=", "'--dask'"),
    ("sweep -e 1 --out=", "'--out'"),
    ("sweep -e 1 --out {file}", "an existing file"),
    ("sweep -e 1 --out {missing}/deeper", "does not exist"),
    ("sweep {missing}", "an existing file"),
    ("sweep {dir}", "scenario file"),
    ("sweep -e 9", "'--experiment'"),
    # compare: every flag
    ("compare -e 1 --reasoners=", "'--reasoners'"),
    ("compare -e 1 --reasoners ,", "','"),
    ("compare -e 1 --reasoners psychic", "'--reasoners' option"),
    ("compare -e 1 --patrols teleport", "'--patrols' option"),
    ("compare -e 1 --seeds -1:3", "never negative"),
    ("compare -e 1 --seeds 0:" + HUGE, "at most 10,000"),
    ("compare -e 1 --stcm-days 0", "'--stcm-days'"),
    ("compare -e 1 --visits-per-day 0", "'--visits-per-day'"),
    ("compare -e 1 --visits-per-day nan", "'nan'"),
    ("compare -e 1 --workers 0", "'--workers'"),
    ("compare -e 1 --max-work 1", "ceiling of 1"),
    ("compare -e 1 --noise loud", "'--noise'"),
    ("compare -e 5", "'--experiment'"),
    ("compare", "exactly one"),
    ("compare {missing}", "an existing file"),
    ("compare {dir}", "scenario file"),
    # calibration: every flag
    ("calibration -e 1 --seeds -1:3", "never negative"),
    ("calibration -e 1 --seeds 0:" + HUGE, "at most 10,000"),
    ("calibration -e 1 --bins 0", "'--bins'"),
    ("calibration -e 1 --bins 1001", "[1, 1000]"),
    ("calibration -e 1 --bins nan", "'nan'"),
    ("calibration -e 1 --which daily", "'weekly', 'reports'"),
    ("calibration -e 1 --reasoner product", "keeps P(gone)"),
    ("calibration -e 1 --reasoner psychic", "'psychic'"),
    ("calibration -e 1 --patrol teleport", "'teleport'"),
    ("calibration -e 1 --noise loud", "'--noise'"),
    ("calibration -e 1 --workers 0", "'--workers'"),
    ("calibration -e 1 --max-work 1", "ceiling of 1"),
    ("calibration -e 1 --plot=", "'--plot'"),
    ("calibration -e 1 --plot {dir}", "an existing folder"),
    ("calibration -e 1 --plot {missing}/deeper/rel.png", "does not exist"),
    ("calibration -e 9", "'--experiment'"),
    ("calibration", "exactly one"),
    ("calibration {missing}", "an existing file"),
    ("calibration {dir}", "scenario file"),
    # demo
    ("demo --seed -1", "'--seed'"),
    ("demo --seed nan", "'nan'"),
    ("demo --seeds -1", "'--seeds'"),
    ("demo --seeds 10001", "[0, 10000]"),
    ("demo --seeds inf", "'inf'"),
    ("demo --workers 0", "'--workers'"),
    # bench shj
    ("bench shj --subjects 0", "'--subjects'"),
    ("bench shj --subjects -5", "'-5'"),
    ("bench shj --subjects " + HUGE, "[1, 100000]"),
    ("bench shj --subjects nan", "'nan'"),
    ("bench shj --seed -1", "'--seed'"),
    ("bench shj --engine fast", "'batch', 'loop'"),
    ("simulate -e 1 --check-within -1", "'--check-within'"),
    ("compare -e 1 --check-within soon", "'--check-within'"),
    # fit shj
    ("fit shj --subjects 0", "'--subjects'"),
    ("fit shj --maxiter 0", "'--maxiter'"),
    ("fit shj --bounds r=5:1", "'--bounds'"),
    ("fit shj --start 1,2,3", "'--start'"),
    # check
    ("check --db {missing}", "does not exist"),
    ("check --db {dir}", "is a folder"),
    ("check --db {file}", "not a ctxmem database"),
    # teach-objects
    ("teach-objects {missing}", "The 'DIR' argument must be an existing folder"),
    # status, history, learn
    ("status --db {missing}", "does not exist"),
    ("status --db {dir}", "is a folder"),
    ("status --db {file}", "not a ctxmem database"),
    ("history --db {missing}", "does not exist"),
    ("history --db {file}", "not a ctxmem database"),
    ("history --db {missing} --kind patrol", "'--kind'"),
    ("history --db {missing} --day -1", "'--day'"),
    ("learn --db {missing}", "does not exist"),
    ("learn --db {dir}", "is a folder"),
    ("learn --db {file}", "not a ctxmem database"),
    # context
    ("context views --db {missing} kitchen", "does not exist"),
    ("context forget --db {file} kitchen", "not a ctxmem database"),
    ("context rename --db {missing} kitchen pantry", "does not exist"),
    ("context drop-view --db {missing} kitchen -1", "'INDEX'"),
    ("context drop-view --db {missing} kitchen one", "'INDEX'"),
    # backup
    ("backup --db {missing} {missing}", "does not exist"),
    ("backup --db {dir} {missing}", "is a folder"),
    ("backup --db {file} {missing}", "not a ctxmem database"),
    ("backup --db {file} {file}", "another file than '--db'"),
    ("backup --db {file} {dir}", "'COPY'"),
    # replay
    ("replay {missing} --db {missing} --context-topic /c --perceiver m:f", "taught reminder"),
    ("replay {missing} --db {file} --context-topic /c --perceiver nocolon", "not a ctxmem"),
    ("replay {missing} --db {file} --context-topic /c --perceiver m:f --frames 0", "'--frames'"),
    ("replay {missing} --db {missing} --context-topic /c --settle nan", "'--settle'"),
    ("replay {missing} --db {missing} --context-topic /c --detector yolo", "'--detector'"),
    # teach
    ("teach --db {dir} --context kitchen", "'--db'"),
    ("teach --db {missing}/x.db --context kitchen", "existing folder"),
    ("teach --db {file} --context kitchen", "not a ctxmem database"),
    ("teach --db {missing} --context ''", "'--context'"),
    ("teach --db {missing} --context kitchen --views 0", "'--views'"),
    ("teach --db {missing} --context kitchen --views 201", "'--views'"),
    ("teach --db {missing} --context kitchen --reasoner guess", "'--reasoner'"),
    ("serve --db {missing} --reasoner guess", "'--reasoner'"),
    ("serve --demo --storage pantry", "'--storage'"),
    ("teach --db {missing} --context k --perceiver m:f --objects o.npz", "'--objects'"),
    ("teach --db {missing} --context k --objects {missing}", "'--objects'"),
    ("teach --db {missing} --context k --frame-timeout 0", "'--frame-timeout'"),
    ("teach --db {missing} --context k --storage ''", "'--storage' option"),
    ("teach --db {missing} --context k --perceiver " + FAKE + " --master ftp://x", "'--master'"),
    ("teach --db {missing} --context k --perceiver " + FAKE + " --node-name a/b", "'--node-name'"),
    ("teach --db {missing} --context k --robot ros3", "'--robot' option must be one of 'ros1'"),
    ("patrol --db {missing} --poses p --robot ros3", "'--robot' option must be one of 'ros1'"),
    # patrol
    ("patrol --db {missing} --poses {missing}", "taught reminder"),
    ("patrol --db {file} --poses {missing}", "not a ctxmem database"),
    ("patrol --db {missing} --poses p --visits 0", "'--visits'"),
    ("patrol --db {missing} --poses p --nav-timeout inf", "'--nav-timeout'"),
    ("patrol --db {missing} --poses p --patrol smart", "'--patrol'"),
    ("patrol --db {missing} --poses p --now yesterday", "'--now'"),
    ("patrol --db {missing} --poses p --now 2026-03-01T09:00", "with its offset"),
    # run
    ("run --db {missing} --poses {missing}", "taught reminder"),
    ("run --db {missing} --poses p --times 25:00", "'--times'"),
    ("run --db {missing} --poses p --times 09:00,", "'--times'"),
    ("run --db {missing} --poses p --times 09:00,09:00", "'--times' option must be times each"),
    ("run --db {missing} --poses p --visits 300", "'--visits'"),
    ("run --db {missing} --poses p --log-level loud", "'--log-level'"),
    # serve
    ("serve --demo --host 0.0.0.0", "needs an access code"),
    ("serve --demo --host ''", "'--host'"),
    ("serve --demo --port -1", "'--port'"),
    ("serve --demo --port 65536", "'--port'"),
    ("serve --demo --token short", "'--token'"),
    ("serve --demo --seed -1", "'--seed'"),
    ("serve --demo --robot ros1", "'--robot'"),
    ("serve --demo --poses p", "'--poses'"),
    ("serve --demo --objects {missing}", "'--objects'"),
    ("serve --db {dir}", "'--db'"),
    ("serve --db {file}", "not a ctxmem database"),
    ("serve --db {missing}/x.db", "existing folder"),
    ("serve --db {missing} --poses p", "needs '--robot'"),
    ("serve --db {missing} --robot ros3", "'--robot' option must be one of 'ros1'"),
    ("serve --db {missing} --robot ros1 --poses {missing}", "'--poses'"),
]

USAGE_ERRORS: list[tuple[str, str]] = [
    ("", "ctxmem"),
    ("bogus", "ctxmem"),
    ("simulate --bogus", "ctxmem simulate"),
    ("simulate -e 1 --seeds", "ctxmem simulate"),
    ("simulate -e 1 --seed 1 --seeds 0:2", "ctxmem simulate"),
    ("simulate -e 1 a.json b.json", "ctxmem simulate"),
    ("sweep --bogus", "ctxmem sweep"),
    ("sweep -e 1 --out", "ctxmem sweep"),
    ("compare --bogus", "ctxmem compare"),
    ("calibration --bogus", "ctxmem calibration"),
    ("calibration -e 1 --bins", "ctxmem calibration"),
    ("demo --bogus", "ctxmem demo"),
    ("demo --json", "ctxmem demo"),
    ("bench", "ctxmem bench"),
    ("bench --bogus", "ctxmem bench"),
    ("bench shj --bogus", "ctxmem bench shj"),
    ("bench shj -x", "ctxmem bench shj"),
    ("fit", "ctxmem fit"),
    ("fit shj --bogus", "ctxmem fit shj"),
    ("teach-objects --bogus", "ctxmem teach-objects"),
    ("check", "ctxmem check"),
    ("check --db", "ctxmem check"),
    ("status", "ctxmem status"),
    ("history --db x --bogus", "ctxmem history"),
    ("learn", "ctxmem learn"),
    ("backup", "ctxmem backup"),
    ("backup --db x", "ctxmem backup"),
    ("replay", "ctxmem replay"),
    ("replay a.bag --db x --perceiver m:f", "ctxmem replay"),
    ("replay a.bag --db x --perceiver m:f --contexts c --context-topic t", "ctxmem replay"),
    ("teach", "ctxmem teach"),
    ("teach --db x", "ctxmem teach"),
    ("patrol --db x", "ctxmem patrol"),
    ("patrol --db x --poses p --bogus", "ctxmem patrol"),
    ("run --db x", "ctxmem run"),
    ("run --poses p", "ctxmem run"),
    ("serve", "ctxmem serve"),
    ("serve --demo --db x", "ctxmem serve"),
    ("serve --demo --bogus", "ctxmem serve"),
    ("serve --demo --port", "ctxmem serve"),
]
# fmt: on


def _argv(line: str, tmp_path: Path) -> list[str]:
    f = tmp_path / "plain.txt"
    f.write_text("not a scenario", encoding="utf-8")
    (tmp_path / "folder").mkdir(exist_ok=True)
    subs = {"{file}": str(f), "{dir}": str(tmp_path / "folder"), "{missing}": str(tmp_path / "no")}
    out = []
    for word in line.split():
        word = "" if word == "''" else word
        for k, v in subs.items():
            word = word.replace(k, v)
        out.append(word)
    return out


def _command(argv: list[str]) -> str:
    words = ["ctxmem"]
    for w in argv:
        if w.startswith("-") or w in ("", "a.json") or "/" in w:
            break
        words.append(w)
        if w not in ("bench", "fit", "context"):  # commands with subcommands
            break
    return " ".join(words)


@pytest.mark.parametrize(("line", "says"), LINE_ERRORS, ids=[x for x, _ in LINE_ERRORS])
def test_a_bad_value_is_one_error_line(
    line: str, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = _argv(line, tmp_path)
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{_command(argv)}: error: "), err
    assert says in lines[0], err
    assert "Traceback" not in err
    # in the command line's terms: no parameter of one of ctxmem's functions
    assert not re.search(r"parameter of (?!the )", lines[0]), err


@pytest.mark.parametrize(("line", "prog"), USAGE_ERRORS, ids=[x or "-" for x, _ in USAGE_ERRORS])
def test_a_malformed_command_line_shows_its_subcommands_usage(
    line: str, prog: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(_argv(line, tmp_path))
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith(f"usage: {prog} "), err
    errors = [x for x in err.splitlines() if ": error: " in x]
    assert errors == [err.splitlines()[-1]] and errors[0].startswith(f"{prog}: error: "), err


def test_every_subcommand_is_in_the_table() -> None:
    from ctxmem.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert sub.choices is not None
    listed = {line.split()[0] for line, _ in LINE_ERRORS + USAGE_ERRORS if line}
    assert set(sub.choices) <= listed
