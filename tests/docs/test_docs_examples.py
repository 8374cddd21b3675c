"""Every ```python and ```sh block of README.md and docs/**/*.md runs as written.

How a page's blocks are run:

* ``python`` blocks of one page run in order, in one shared namespace, as a reader pastes
  them into one interpreter session. A block's traceback names the page and its own line.
* ``sh`` blocks run with ``bash -euo pipefail``, the virtual environment's ``bin`` first on
  ``PATH`` (so ``ctxmem`` is the installed command, and ``. .venv/bin/activate`` works).
* Both run in a sandbox: a temporary copy of the repository's README, ``docs/``,
  ``benchmarks/``, ``src/`` and ``tests/data/`` (with ``.venv`` linked), so a block may name
  ``docs/examples/my-house.json`` as a reader at the repository root would, and whatever it
  writes lands in the copy, never in the repository.
* The line just before a block (blank lines aside) may hold a marker:
  ``<!-- docs-test: skip (why) -->`` skips it, reported as a pytest skip with that reason
  (the reason is required), and ``<!-- docs-test: slow -->`` marks it ``slow`` (still run).
* Other blocks (``text``, ``console``, ``json``, untagged output) are not run.

Each test is named after the page and the line of the block's opening fence, e.g.
``README.md:57``.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent

RUN_LANGUAGES = {"python": "python", "py": "python", "sh": "sh", "bash": "sh", "shell": "sh"}
TIMEOUT_S = 300
SLOW_TIMEOUT_S = 900

_FENCE = re.compile(r"^(?P<indent> *)(?P<fence>`{3,}|~{3,})(?P<info>[^`]*)$")
_MARKER = re.compile(r"^\s*<!--\s*docs-test:(?P<body>.*?)-->\s*$")
_SKIP = re.compile(r"^skip\s*\((?P<reason>.*)\)$")


class MarkerError(ValueError):
    """A ``docs-test`` marker that is malformed or marks no block."""


@dataclass(frozen=True)
class Block:
    """One fenced code block of a page."""

    page: str
    line: int  # 1-based line of the opening fence
    language: str  # "python", "sh", or the info string's first word for blocks not run
    code: str
    skip: str | None = None  # the reason, when marked skip
    slow: bool = False

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"

    @property
    def runs(self) -> bool:
        return self.language in ("python", "sh")


def _parse_marker(body: str, where: str) -> tuple[str | None, bool]:
    """``(skip reason or None, slow)`` of a marker's body, or raise :class:`MarkerError`."""
    body = body.strip()
    if body == "slow":
        return None, True
    m = _SKIP.match(body)
    if m:
        reason = m["reason"].strip()
        if not reason:
            raise MarkerError(f"{where}: a skip marker needs a reason: skip (why). Got {body!r}.")
        return reason, False
    if body.startswith("skip"):
        raise MarkerError(f"{where}: a skip marker needs a reason: skip (why). Got {body!r}.")
    raise MarkerError(f"{where}: unknown docs-test marker {body!r}; use skip (why) or slow.")


def parse_blocks(text: str, page: str) -> list[Block]:
    """The fenced code blocks of a Markdown page, with their markers.

    Raises
    ------
    MarkerError
        A marker is malformed, or is not followed by a code block, or a fence is not closed.
    """
    lines = text.splitlines()
    blocks: list[Block] = []
    pending: tuple[int, str | None, bool] | None = None  # (line, skip, slow) of a marker
    i = 0
    while i < len(lines):
        line = lines[i]
        marker = _MARKER.match(line)
        fence = _FENCE.match(line)
        if marker:
            if pending is not None:
                raise MarkerError(f"{page}:{pending[0]}: a docs-test marker marks no code block.")
            skip, slow = _parse_marker(marker["body"], f"{page}:{i + 1}")
            pending = (i + 1, skip, slow)
        elif fence:
            opening, indent = fence["fence"], len(fence["indent"])
            info = fence["info"].strip()
            language = info.split()[0].lower() if info else ""
            body: list[str] = []
            j = i + 1
            while j < len(lines):
                close = _FENCE.match(lines[j])
                if (
                    close
                    and close["fence"][0] == opening[0]
                    and len(close["fence"]) >= len(opening)
                    and not close["info"].strip()
                ):
                    break
                # A block inside a list item is indented with its fence: remove that indent.
                text_line = lines[j]
                strip = min(indent, len(text_line) - len(text_line.lstrip(" ")))
                body.append(text_line[strip:])
                j += 1
            else:
                raise MarkerError(f"{page}:{i + 1}: the code block is never closed.")
            skip, slow = (pending[1], pending[2]) if pending else (None, False)
            code = "\n".join(body) + "\n"
            blocks.append(
                Block(page, i + 1, RUN_LANGUAGES.get(language, language), code, skip, slow)
            )
            pending = None
            i = j
        elif line.strip() and pending is not None:
            raise MarkerError(f"{page}:{pending[0]}: a docs-test marker marks no code block.")
        i += 1
    if pending is not None:
        raise MarkerError(f"{page}:{pending[0]}: a docs-test marker marks no code block.")
    return blocks


def doc_pages() -> list[Path]:
    """README.md and every Markdown page under docs/, in a stable order."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _collect() -> tuple[list[Block], list[str]]:
    blocks: list[Block] = []
    errors: list[str] = []
    for path in doc_pages():
        page = path.relative_to(ROOT).as_posix()
        try:
            blocks += parse_blocks(path.read_text(encoding="utf-8"), page)
        except MarkerError as e:
            errors.append(str(e))
    return blocks, errors


BLOCKS, MARKER_ERRORS = _collect()
RUNNABLE = [b for b in BLOCKS if b.runs]


# -- the sandbox and the per-page Python session --------------------------------------------


def _make_sandbox() -> Path:
    """A temporary copy of what the docs refer to, with the virtual environment linked."""
    box = Path(tempfile.mkdtemp(prefix="ctxmem-docs-"))
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    for name in ("docs", "benchmarks", "src", "tests/data"):  # tests/data: benchmark inputs
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, box / name, ignore=ignore)
    shutil.copy2(ROOT / "README.md", box / "README.md")
    venv = VENV_BIN.parent
    (box / ".venv").symlink_to(venv if (venv / "bin").is_dir() else ROOT / ".venv")
    return box


@contextmanager
def _time_limit(seconds: int, what: str) -> Iterator[None]:
    """Raise TimeoutError in the main thread after ``seconds`` (where signals allow it)."""
    if not hasattr(signal, "setitimer") or os.name != "posix":
        yield
        return

    def expire(_signum: int, _frame: FrameType | None) -> None:
        raise TimeoutError(f"{what} ran longer than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextmanager
def _inside(box: Path) -> Iterator[None]:
    """Run with ``box`` as the working directory and a headless matplotlib."""
    cwd = Path.cwd()
    backend = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "Agg"
    os.chdir(box)
    try:
        yield
    finally:
        os.chdir(cwd)
        if backend is None:
            os.environ.pop("MPLBACKEND", None)
        else:
            os.environ["MPLBACKEND"] = backend


@dataclass
class PageSession:
    """The blocks of one page: one sandbox, and one namespace for its Python blocks."""

    page: str
    sandbox: Path = field(default_factory=_make_sandbox)
    namespace: dict[str, Any] = field(default_factory=dict)
    outcomes: dict[int, BaseException | None] = field(default_factory=dict)
    registered: list[tuple[dict[str, Any], dict[str, Any]]] = field(default_factory=list)

    def run_python(self, block: Block) -> None:
        """Run ``block`` after every earlier Python block of the page (each once, in order)."""
        earlier = [
            b
            for b in RUNNABLE
            if b.page == self.page and b.language == "python" and b.line < block.line
        ]
        for b in earlier:
            if b.skip is None and b.line not in self.outcomes:
                self._exec(b)
        failed = [b for b in earlier if self.outcomes.get(b.line) is not None]
        if failed:
            pytest.fail(
                f"not run: the earlier block {failed[0].id} of this page failed "
                f"({self.outcomes[failed[0].line]!r})",
                pytrace=False,
            )
        if block.line not in self.outcomes:
            self._exec(block)
        error = self.outcomes[block.line]
        if error is not None:
            raise error

    def _exec(self, block: Block) -> None:
        # Blank lines in front make the traceback's line numbers those of the page itself.
        source = "\n" * block.line + block.code
        code = compile(source, str(ROOT / block.page), "exec")
        self.namespace.setdefault("__name__", "__main__")
        limit = SLOW_TIMEOUT_S if block.slow else TIMEOUT_S
        try:
            with _inside(self.sandbox), _time_limit(limit, block.id), self._own_registries():
                exec(code, self.namespace)
        except BaseException as e:  # recorded, re-raised by the block's own test
            if isinstance(e, KeyboardInterrupt):
                raise
            self.outcomes[block.line] = e
        else:
            self.outcomes[block.line] = None

    @contextmanager
    def _own_registries(self) -> Iterator[None]:
        """What a page registers (a patrol policy, a reasoner) stays on that page.

        The page's earlier registrations are in force while its blocks run; afterwards every
        registry is put back as it was, so no other test sees a policy a guide made up.
        """
        saved = [(registry, dict(registry)) for registry in _registries()]
        for registry, added in self.registered:
            registry.update(added)
        try:
            yield
        finally:
            self.registered = [
                (registry, {k: v for k, v in registry.items() if before.get(k) is not v})
                for registry, before in saved
            ]
            for registry, before in saved:
                registry.clear()
                registry.update(before)

    def run_sh(self, block: Block) -> subprocess.CompletedProcess[str]:
        env = {
            **os.environ,
            "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}",
            "VIRTUAL_ENV": str(VENV_BIN.parent),
            "MPLBACKEND": "Agg",
        }
        env.pop("PYTHONHOME", None)
        limit = SLOW_TIMEOUT_S if block.slow else TIMEOUT_S
        proc = subprocess.Popen(
            ["bash", "-euo", "pipefail", "-c", block.code],
            cwd=self.sandbox,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            out, err = proc.communicate(timeout=limit)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail(f"{block.id} ran longer than {limit} s", pytrace=False)
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _registries() -> list[dict[str, Any]]:
    """The registries a guide may add to by name (each a plain dict)."""
    from ctxmem.reasoning import REASONERS
    from ctxmem.reasoning.patrol import PATROL_POLICIES

    found: list[dict[str, Any]] = [PATROL_POLICIES, REASONERS]  # type: ignore[list-item]
    try:
        from ctxmem.perception import backbone
    except ImportError:  # a core-only install: no backbone can be registered anyway
        return found
    found.append(backbone._REGISTRY)  # type: ignore[arg-type]
    return found


_SESSIONS: dict[str, PageSession] = {}


@pytest.fixture(scope="session")
def sessions() -> Iterator[dict[str, PageSession]]:
    yield _SESSIONS
    for s in _SESSIONS.values():
        shutil.rmtree(s.sandbox, ignore_errors=True)
    _SESSIONS.clear()


def _param(block: Block) -> Any:
    marks = [pytest.mark.slow] if block.slow else []
    return pytest.param(block, id=block.id, marks=marks)


# -- the blocks -----------------------------------------------------------------------------


@pytest.mark.parametrize("block", [_param(b) for b in RUNNABLE])
def test_block_runs_as_written(block: Block, sessions: dict[str, PageSession]) -> None:
    if block.skip is not None:
        pytest.skip(f"{block.id}: {block.skip}")
    if block.page not in sessions:
        sessions[block.page] = PageSession(block.page)
    session = sessions[block.page]
    if block.language == "python":
        session.run_python(block)
        return
    done = session.run_sh(block)
    assert done.returncode == 0, (
        f"{block.id} exited with {done.returncode}\n--- stdout\n{done.stdout[-4000:]}"
        f"\n--- stderr\n{done.stderr[-4000:]}"
    )


def test_every_marker_is_well_formed_and_marks_a_block() -> None:
    assert MARKER_ERRORS == []


def test_the_readme_quick_start_is_skipped_with_its_reason() -> None:
    # CI runs the quick start itself (.ci/run); here it would build a second environment.
    readme = [b for b in RUNNABLE if b.page == "README.md"]
    assert readme, "README.md has no runnable block"
    first = readme[0]
    assert "python3.11 -m venv .venv" in first.code
    assert first.skip


def test_the_harness_sees_every_page_and_the_readme_examples() -> None:
    pages = {b.page for b in RUNNABLE}
    assert "README.md" in pages
    assert {"docs/core.md", "docs/sustain.md"} <= pages
    assert any(b.page == "README.md" and b.language == "python" for b in RUNNABLE)


# -- the parser itself ----------------------------------------------------------------------


PAGE = """\
# A page

<!-- docs-test: skip (needs a robot) -->
```python
robot.go()
```

text between

<!-- docs-test: slow -->

```sh
ctxmem sweep
```

```python
x = 1
```

```text
output, not run
```

````markdown
```python
inside a four-backtick block: part of it, not a block of its own
```
````
"""


def test_parser_reads_languages_lines_and_markers() -> None:
    blocks = parse_blocks(PAGE, "p.md")
    assert [(b.line, b.language, b.skip, b.slow) for b in blocks] == [
        (4, "python", "needs a robot", False),
        (12, "sh", None, True),
        (16, "python", None, False),
        (20, "text", None, False),
        (24, "markdown", None, False),
    ]
    assert blocks[0].code == "robot.go()\n"
    assert blocks[1].id == "p.md:12"
    assert [b.runs for b in blocks] == [True, True, True, False, False]


@pytest.mark.parametrize(
    "marker",
    [
        "<!-- docs-test: skip -->",
        "<!-- docs-test: skip () -->",
        "<!-- docs-test: skip (   ) -->",
        "<!-- docs-test: skipped (reason) -->",
        "<!-- docs-test: fast -->",
    ],
)
def test_parser_refuses_a_skip_without_reason_or_an_unknown_marker(marker: str) -> None:
    with pytest.raises(MarkerError, match=r"p\.md:1"):
        parse_blocks(f"{marker}\n```python\nx = 1\n```\n", "p.md")


@pytest.mark.parametrize(
    "text",
    [
        "<!-- docs-test: slow -->\nsome prose\n```python\nx = 1\n```\n",
        "<!-- docs-test: slow -->\n",
        "<!-- docs-test: slow -->\n<!-- docs-test: skip (why) -->\n```sh\ntrue\n```\n",
    ],
)
def test_parser_refuses_a_marker_that_marks_no_block(text: str) -> None:
    with pytest.raises(MarkerError, match="marks no code block"):
        parse_blocks(text, "p.md")


def test_a_block_inside_a_list_item_loses_its_indent() -> None:
    text = "1. Run:\n\n   ```python\n   if True:\n       x = 1\n   ```\n"
    (block,) = parse_blocks(text, "p.md")
    assert block.code == "if True:\n    x = 1\n"


def test_parser_refuses_an_unclosed_block() -> None:
    with pytest.raises(MarkerError, match="never closed"):
        parse_blocks("```python\nx = 1\n", "p.md")


def test_what_a_page_registers_stays_on_that_page(tmp_path: Path) -> None:
    from ctxmem.reasoning.patrol import PATROL_POLICIES

    before = dict(PATROL_POLICIES)
    register, use = (
        Block(
            "x.md",
            1,
            "python",
            "from ctxmem.reasoning.patrol import *\nregister_patrol('mine', object)",
        ),
        Block(
            "x.md",
            5,
            "python",
            "from ctxmem.reasoning.patrol import PATROL_POLICIES as P\nP['mine']",
        ),
    )
    session = PageSession("x.md", sandbox=tmp_path)
    session._exec(register)
    assert before == PATROL_POLICIES  # put back after the block
    session._exec(use)
    assert session.outcomes == {1: None, 5: None}  # yet the page's next block still sees it
    other = PageSession("y.md", sandbox=tmp_path)
    other._exec(
        Block(
            "y.md",
            1,
            "python",
            "from ctxmem.reasoning.patrol import PATROL_POLICIES as P\nP['mine']",
        )
    )
    assert isinstance(other.outcomes[1], KeyError) and before == PATROL_POLICIES


def test_python_blocks_share_one_namespace_and_report_their_page_line(tmp_path: Path) -> None:
    text = "```python\nx = 41\n```\n\n```python\ny = x + 1\nraise RuntimeError(y)\n```\n"
    first, second = parse_blocks(text, "README.md")
    session = PageSession("README.md", sandbox=tmp_path)
    session._exec(first)
    session._exec(second)
    assert session.namespace["y"] == 42
    error = session.outcomes[second.line]
    assert isinstance(error, RuntimeError)
    assert error.__traceback__ is not None
    tb = error.__traceback__
    while tb.tb_next is not None:
        tb = tb.tb_next
    assert (tb.tb_frame.f_code.co_filename, tb.tb_lineno) == (str(ROOT / "README.md"), 7)


def test_sh_blocks_run_in_the_sandbox_with_the_venv_first(tmp_path: Path) -> None:
    (block,) = parse_blocks("```sh\ncommand -v ctxmem\npwd\ntouch written\n```\n", "p.md")
    done = PageSession("p.md", sandbox=tmp_path).run_sh(block)
    assert done.returncode == 0, done.stderr
    where, cwd = done.stdout.split()
    assert Path(where).parent == VENV_BIN
    assert Path(cwd).resolve() == tmp_path.resolve()
    assert (tmp_path / "written").exists()


def test_a_failing_line_of_an_sh_block_fails_it(tmp_path: Path) -> None:
    (block,) = parse_blocks("```sh\nfalse\necho still here\n```\n", "p.md")
    done = PageSession("p.md", sandbox=tmp_path).run_sh(block)
    assert done.returncode != 0
    assert "still here" not in done.stdout


def test_the_sandbox_holds_the_examples_and_the_venv_and_keeps_writes_out_of_the_repo() -> None:
    box = _make_sandbox()
    name = f"written-by-a-block-{box.name}"
    try:
        assert (box / "docs" / "core.md").is_file()
        assert (box / ".venv" / "bin").is_dir()
        assert (box / "README.md").is_file()
        (block,) = parse_blocks(f"```sh\ntouch docs/{name} {name}\n```\n", "p.md")
        done = PageSession("p.md", sandbox=box).run_sh(block)
        assert done.returncode == 0, done.stderr
        assert (box / "docs" / name).exists() and (box / name).exists()
        assert not (ROOT / "docs" / name).exists() and not (ROOT / name).exists()
    finally:
        shutil.rmtree(box)
    assert VENV_BIN.is_dir()  # removing the sandbox leaves the linked environment
