"""Scenario files that are not valid JSON objects: each a ScenarioError naming the file."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxmem.exceptions import ScenarioError, ValidationError
from ctxmem.sim.scenario import (
    MAX_FILE_BYTES,
    MAX_JSON_DEPTH,
    MAX_NUMBER_DIGITS,
    builtin_scenario,
    load_scenario,
    resolve_scenario,
)

GOOD = {"name": "flat", "contexts": {"kitchen": ["milk", "tea"]}, "weeks": 1}


def write(tmp_path: Path, content: str | bytes, name: str = "house.json") -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, encoding="utf-8")
    return p


def refused(path: Path | str, *fragments: str) -> str:
    """Load ``path``, expect a ScenarioError naming the file and each fragment."""
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert isinstance(e.value, ValidationError)
    assert str(path) in msg, msg
    for f in fragments:
        assert f in msg, msg
    assert "Traceback" not in msg and "\n" not in msg
    return msg


def test_a_good_file_loads(tmp_path: Path) -> None:
    assert load_scenario(write(tmp_path, json.dumps(GOOD))).name == "flat"


def test_a_utf8_byte_order_mark_is_fine(tmp_path: Path) -> None:
    p = write(tmp_path, b"\xef\xbb\xbf" + json.dumps(GOOD).encode())
    assert load_scenario(p).name == "flat"


def test_missing_file_and_directory(tmp_path: Path) -> None:
    refused(tmp_path / "nope.json", "must be an existing file")
    refused(tmp_path, "must be a file", "a directory")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
def test_a_named_pipe_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    refused(fifo, "must be a regular file")


def test_a_nul_byte_in_the_path_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="must be a readable file"):
        load_scenario(str(tmp_path / "a\x00b.json"))


@pytest.mark.parametrize("path", [None, 3, b"house.json", ""])
def test_a_path_that_is_not_a_path(path: object) -> None:
    with pytest.raises(ScenarioError, match="The scenario file must be a path"):
        load_scenario(path)  # type: ignore[arg-type]


@pytest.mark.parametrize("content", ["", "   \n\t  "])
def test_empty_file(tmp_path: Path, content: str) -> None:
    refused(write(tmp_path, content), "must hold a JSON object", "an empty file")


def test_binary_file(tmp_path: Path) -> None:
    refused(write(tmp_path, bytes(range(256)) * 4), "must be UTF-8 text", "byte 0x80 at offset 128")


def test_latin1_file(tmp_path: Path) -> None:
    text = json.dumps({**GOOD, "name": "café"}, ensure_ascii=False)
    refused(write(tmp_path, text.encode("latin-1")), "must be UTF-8 text", "Latin-1", "0xe9")


def test_utf16_file(tmp_path: Path) -> None:
    refused(write(tmp_path, json.dumps(GOOD).encode("utf-16")), "must be UTF-8 text")


def test_file_larger_than_the_cap(tmp_path: Path) -> None:
    doc = json.dumps({**GOOD, "description": "x" * (MAX_FILE_BYTES + 10)})
    refused(write(tmp_path, doc), f"at most {MAX_FILE_BYTES:,} bytes", "1 MiB")


@pytest.mark.parametrize(
    "doc",
    ["[1, 2]", '"a house"', "3", "null", "true", '[{"name": "x"}]'],
    ids=["list", "string", "number", "null", "bool", "list of objects"],
)
def test_json_that_is_not_an_object(tmp_path: Path, doc: str) -> None:
    refused(write(tmp_path, doc), "A scenario must be a JSON object")


def test_a_5000_digit_integer(tmp_path: Path) -> None:
    p = write(tmp_path, '{"name": "x", "contexts": {"k": ["a"]}, "weeks": ' + "9" * 5000 + "}")
    refused(p, f"integers of at most {MAX_NUMBER_DIGITS} digits", "an integer of 5,000 digits")
    p = write(tmp_path, '{"weeks": -' + "1" * 5000 + "}")
    refused(p, f"integers of at most {MAX_NUMBER_DIGITS} digits")


def test_a_5000_digit_integer_inside_a_list(tmp_path: Path) -> None:
    doc = '{"name": "x", "contexts": {"k": ["a", ' + "7" * 5000 + "]}}"
    refused(write(tmp_path, doc), "digits")


def test_a_twelve_digit_integer_reaches_the_key_check(tmp_path: Path) -> None:
    p = write(tmp_path, json.dumps({**GOOD, "weeks": 10**12}))
    refused(p, "'weeks'", "1000000000000", "[1, 520]")


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_literals(tmp_path: Path, literal: str) -> None:
    doc = '{"name": "x", "contexts": {"k": ["a"]}, "perception": {"miss": ' + literal + "}}"
    refused(write(tmp_path, doc), "standard JSON", literal)


def test_a_float_too_large_to_be_finite(tmp_path: Path) -> None:
    doc = '{"name": "x", "contexts": {"k": ["a"]}, "perception": {"spurious_per_visit": 1e999}}'
    refused(write(tmp_path, doc), "finite numbers", "1e999")


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 5_000, 200_000])
def test_deep_nesting(tmp_path: Path, depth: int) -> None:
    doc = '{"name": "x", "contexts": {"k": ["a"]}, "events": ' + "[" * depth + "]" * depth + "}"
    refused(write(tmp_path, doc), f"must nest JSON at most {MAX_JSON_DEPTH} levels deep")


def test_deep_nesting_of_objects(tmp_path: Path) -> None:
    doc = '{"a": ' * 10_000 + "1" + "}" * 10_000
    refused(write(tmp_path, doc), "must nest JSON at most")


def test_brackets_inside_strings_do_not_count_as_nesting(tmp_path: Path) -> None:
    d = {**GOOD, "description": "[[[[{{{{" * 100 + ' \\" ]]]]'}
    assert load_scenario(write(tmp_path, json.dumps(d))).description.startswith("[[[[")


def test_nesting_just_within_the_limit_is_a_shape_error(tmp_path: Path) -> None:
    depth = MAX_JSON_DEPTH - 2
    doc = '{"name": "x", "contexts": {"k": ' + "[" * depth + "]" * depth + "}}"
    refused(write(tmp_path, doc), "'contexts.k[0]'", "an object name")


def test_a_deeply_nested_python_value_is_described_safely() -> None:
    deep: list[object] = []
    node = deep
    for _ in range(sys.getrecursionlimit() * 3):
        child: list[object] = []
        node.append(child)
        node = child
    with pytest.raises(ScenarioError, match=r"'weeks'.*Got \[\[\[\[\.\.\.\]\]\]\] instead"):
        resolve_scenario({**GOOD, "weeks": deep})
    with pytest.raises(ScenarioError, match="about 5001 digits"):
        resolve_scenario({**GOOD, "weeks": 10**5000})


def test_invalid_json_names_line_and_column(tmp_path: Path) -> None:
    refused(write(tmp_path, '{\n  "name": "x",\n  "weeks": 2,,\n}'), "not valid JSON", "line 3")
    refused(write(tmp_path, "{'name': 'x'}"), "not valid JSON")


def test_a_control_character_in_a_json_string(tmp_path: Path) -> None:
    refused(write(tmp_path, '{"name": "a\tb"}'), "not valid JSON", "Invalid control character")


@pytest.mark.parametrize(
    ("doc", "where", "key"),
    [
        ('{"name": "x", "weeks": 2, "weeks": 3, "contexts": {"k": ["a"]}}', "top-level", "weeks"),
        (
            '{"name": "x", "contexts": {"kitchen": ["milk"], "kitchen": ["tea"]}}',
            "'contexts' object",
            "kitchen",
        ),
        (
            '{"name": "x", "contexts": {"k": ["a"]}, "storage": {"s": ["a"], "s": []}}',
            "'storage' object",
            "s",
        ),
        (
            '{"name": "x", "contexts": {"k": ["a"]}, '
            '"events": [{"week": 1, "day": 1, "remove": "a", "remove": "a"}]}',
            "'events[0]' object",
            "remove",
        ),
        (
            '{"name": "x", "contexts": {"k": ["a"]}, "perception": {"miss": 0.1, "miss": 0.2}}',
            "'perception' object",
            "miss",
        ),
    ],
    ids=["top", "context", "storage", "event", "perception"],
)
def test_a_key_given_twice_is_refused_with_its_path(
    tmp_path: Path, doc: str, where: str, key: str
) -> None:
    refused(write(tmp_path, doc), "must name each key once in the", where, f"'{key}' twice")


def test_file_errors_of_scenario_checks_name_the_file(tmp_path: Path) -> None:
    d = {**GOOD, "events": [{"week": 1, "day": 1, "move": "milk", "to": "garage"}]}
    msg = refused(write(tmp_path, json.dumps(d)), "'events[0].to'", "'garage'", "scenario 'flat'")
    # the file is named only while it is loaded: the same mapping alone names none
    with pytest.raises(ScenarioError) as e:
        resolve_scenario(d)
    assert "file" not in str(e.value) and str(e.value) != msg


def test_builtin_scenarios_go_through_the_same_strict_reader() -> None:
    for n in (1, 2, 3):
        assert builtin_scenario(n).description  # the shipped files carry a description


@given(
    st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(lambda s: s.encode("utf-8", "surrogatepass")),
        st.text(alphabet='{}[]":,0123456789.eE-+ ntrufalsNI\\', max_size=120).map(str.encode),
    )
)
def test_any_bytes_load_or_are_a_scenario_error(content: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "fuzz.json"
        p.write_bytes(content)
        try:
            load_scenario(p)
        except ScenarioError as e:
            assert str(p) in str(e)
