"""Strict, bounded JSON: read a file or decode bytes, then parse, refusing what is out of bounds.

This module owns reading untrusted JSON without surprises, and nothing of what the JSON
means: :func:`read_text` refuses a path that is missing, a folder, not a regular file or
larger than ``max_bytes`` before reading it, and :func:`decode_utf8` bytes that are not
UTF-8; :func:`parse_strict` refuses an empty text, nesting deeper than ``max_depth``
(checked before parsing, so a deep text cannot exhaust the stack), an integer of more
than ``max_digits`` digits, ``NaN`` and ``Infinity``, a float too large to be finite, and
a key given twice in one object (naming the object's path).

Every message names ``subject``, what is being read (``"scenario file 'x.json'"``), and
is raised as the caller's ``error`` class, so each layer keeps its own exception and
wording: "The <subject> must <constraint>. Got <what it got> instead."

Examples
--------
>>> parse_strict('{"a": [1, 2.5]}', "file 'a.json'", ValueError, max_depth=4, max_digits=5)
{'a': [1, 2.5]}
>>> parse_strict('{"a": 1, "a": 2}', "text", ValueError, max_depth=4, max_digits=5)
Traceback (most recent call last):
...
ValueError: The text must name each key once in the top-level object. Got 'a' twice instead.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from pathlib import Path
from typing import Any

__all__ = ["decode_utf8", "first_repeat", "nesting", "parse_strict", "read_text"]

# A JSON string literal (unrolled: no backtracking on long strings).
_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_BRACKET = re.compile(r"[\[\]{}]")


def _error(
    error: type[Exception], subject: str, constraint: str, got: str, hint: str = ""
) -> Exception:
    """ "The <subject> must <constraint>. Got <got> instead<hint>." as an ``error``."""
    return error(f"The {subject} must {constraint}. Got {got} instead{hint}.")


def _size(n_bytes: int) -> str:
    """``n_bytes`` in words: "1,048,576 bytes (1 MiB)" for a whole number of MiB or KiB."""
    for unit, size in (("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n_bytes >= size and n_bytes % size == 0:
            return f"{n_bytes:,} bytes ({n_bytes // size} {unit})"
    return f"{n_bytes:,} bytes"


def nesting(text: str, limit: int) -> int:
    """How deep ``text`` nests JSON arrays and objects (brackets in strings skipped).

    The count stops as soon as it passes ``limit``: any depth above ``limit`` is too deep.

    Parameters
    ----------
    text : str
    limit : int

    Returns
    -------
    int
        The deepest nesting, or the first depth above ``limit``.
    """
    depth = deepest = 0
    for m in _BRACKET.finditer(_JSON_STRING.sub("", text)):
        if m.group() in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    break
        else:
            depth -= 1
    return deepest


def parse_strict(
    text: str, subject: str, error: type[Exception], *, max_depth: int, max_digits: int
) -> Any:
    """Strict JSON: no NaN/Infinity, no overlong numbers, no key twice in one object.

    Parameters
    ----------
    text : str
        The JSON text.
    subject : str
        What is being read, as messages name it (``"scenario file 'x.json'"``).
    error : type of Exception
        The exception raised, with one message argument.
    max_depth : int
        Deepest nesting of arrays and objects accepted.
    max_digits : int
        Most digits of one integer.

    Returns
    -------
    Any
        The parsed value.

    Raises
    ------
    Exception
        An ``error`` naming ``subject``: the text is empty (blank), not valid JSON, nests
        deeper than ``max_depth``, holds a longer integer, a non-finite number, or a key
        twice in one object.
    """
    if not text.strip():
        raise _error(error, subject, "hold a JSON object", "an empty file")
    depth = nesting(text, max_depth)
    if depth > max_depth:
        raise _error(
            error,
            subject,
            f"nest JSON at most {max_depth} levels deep",
            f"more than {max_depth} levels",
        )

    def parse_int(s: str) -> int:
        digits = len(s.lstrip("-"))
        if digits > max_digits:
            raise _error(
                error,
                subject,
                f"hold only integers of at most {max_digits} digits",
                f"an integer of {digits:,} digits",
            )
        return int(s)

    def parse_float(s: str) -> float:
        f = float(s)
        if not math.isfinite(f):
            raise _error(error, subject, "hold only finite numbers", f"{s}, too large for a number")
        return f

    def parse_constant(s: str) -> Any:
        raise _error(error, subject, "be standard JSON, whose numbers are finite", s)

    repeated: dict[int, str] = {}

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in items:
            if k in out and id(out) not in repeated:
                repeated[id(out)] = k
            out[k] = v
        return out  # every object stays in the parsed tree, so its id stays unique

    try:
        data = json.loads(
            text,
            parse_int=parse_int,
            parse_float=parse_float,
            parse_constant=parse_constant,
            object_pairs_hook=pairs,
        )
    except json.JSONDecodeError as e:
        raise error(
            f"The {subject} is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})."
        ) from e
    except RecursionError as e:  # only if the interpreter's limit is below max_depth
        raise _error(
            error, subject, f"nest JSON at most {max_depth} levels deep", "deeper nesting"
        ) from e
    if repeated:
        where, key = first_repeat(data, "", repeated)
        at = f"the {where!r} object" if where else "the top-level object"
        raise _error(error, subject, f"name each key once in {at}", f"{key!r} twice")
    return data


def first_repeat(node: Any, path: str, repeated: dict[int, str]) -> tuple[str, str]:
    """The path and key of the first object of the tree that repeated a key.

    Parameters
    ----------
    node : Any
        A parsed JSON tree.
    path : str
        The key path of ``node`` (``""`` for the top level).
    repeated : dict
        ``id`` of each object that repeated a key -> the first key it repeated.

    Returns
    -------
    tuple of (str, str)
        The object's key path and the repeated key, or ``("", "")`` when none is found.
    """
    if isinstance(node, dict):
        if id(node) in repeated:
            return path, repeated[id(node)]
        children = [(f"{path}.{k}" if path else k, v) for k, v in node.items()]
    elif isinstance(node, list):
        children = [(f"{path}[{i}]", v) for i, v in enumerate(node)]
    else:
        return "", ""
    for child_path, child in children:
        found = first_repeat(child, child_path, repeated)
        if found[1]:
            return found
    return "", ""


def decode_utf8(raw: bytes, subject: str, error: type[Exception]) -> str:
    """``raw`` decoded as UTF-8 (a leading byte-order mark is dropped).

    Raises
    ------
    Exception
        An ``error`` naming ``subject`` and the first byte that is not UTF-8.
    """
    try:
        return raw.decode("utf-8-sig")  # a leading byte-order mark is fine
    except UnicodeDecodeError as e:
        raise _error(
            error,
            subject,
            "be UTF-8 text",
            f"byte 0x{raw[e.start]:02x} at offset {e.start}",
            " (is it a binary file, or text saved as Latin-1 or another encoding?)",
        ) from e


def read_text(path: Path, subject: str, error: type[Exception], *, max_bytes: int) -> str:
    """The UTF-8 text of the file at ``path``, of at most ``max_bytes`` bytes.

    The size is checked before the file is read, and again on what was read.

    Parameters
    ----------
    path : Path
    subject : str
        What is being read, as messages name it (``"scenario file 'x.json'"``).
    error : type of Exception
        The exception raised, with one message argument.
    max_bytes : int
        Largest file read.

    Returns
    -------
    str

    Raises
    ------
    Exception
        An ``error`` naming ``subject``: no file there, a folder, not a regular file, an
        unreadable or larger file, or one that is not UTF-8.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError as e:
        raise _error(error, subject, "be an existing file", "a path where there is no file") from e
    except (OSError, ValueError) as e:  # ValueError: a NUL byte in the path
        reason = getattr(e, "strerror", None) or str(e)
        raise _error(error, subject, "be a readable file", f"the error {reason!r}") from e
    if stat.S_ISDIR(st.st_mode):
        raise _error(error, subject, "be a file", "a directory")
    if not stat.S_ISREG(st.st_mode):
        raise _error(error, subject, "be a regular file", "a device, pipe or socket")
    if st.st_size > max_bytes:
        raise _error(error, subject, f"be at most {_size(max_bytes)}", f"{st.st_size:,} bytes")
    try:
        with open(path, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as e:
        reason = e.strerror or str(e)
        raise _error(error, subject, "be a readable file", f"the error {reason!r}") from e
    if len(raw) > max_bytes:
        raise _error(error, subject, f"be at most {_size(max_bytes)}", "a larger file")
    return decode_utf8(raw, subject, error)
