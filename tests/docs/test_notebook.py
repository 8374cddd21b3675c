"""docs/examples/quickstart.ipynb is committed clean and runs, top to bottom, on this interpreter.

The notebook runs on ipykernel's ``python3`` kernel, whose spec ipykernel installs into the
environment's ``share/jupyter`` (nothing is registered for the user or the system): the tests
point Jupyter's paths at this environment first and keep its runtime and IPython files in a
temporary folder, so they behave the same on a fresh clone as here.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "examples" / "quickstart.ipynb"

nbformat = pytest.importorskip("nbformat", reason="the test extra installs nbformat")


def _code_cells(nb: Any) -> list[Any]:
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_committed_notebook_is_valid_and_has_no_outputs() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    cells = _code_cells(nb)
    assert cells
    for cell in cells:
        assert cell.outputs == [], cell.source[:60]
        assert cell.execution_count is None, cell.source[:60]
    assert nb.metadata["kernelspec"]["name"] == "python3"


def test_the_notebook_uses_the_public_api_only() -> None:
    sources = "\n".join(c.source for c in _code_cells(nbformat.read(NOTEBOOK, as_version=4)))
    imports = [line for line in sources.splitlines() if line.startswith(("from ", "import "))]
    assert imports
    for line in imports:
        module = line.split()[1]
        assert not any(part.startswith("_") for part in module.split(".")), line


@pytest.fixture
def jupyter_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """This environment's kernels first; runtime and IPython files in a temporary folder."""
    monkeypatch.setenv("JUPYTER_PATH", str(Path(sys.prefix) / "share" / "jupyter"))
    monkeypatch.setenv("JUPYTER_PREFER_ENV_PATH", "1")
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("JUPYTER_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend draws PNGs
    work = tmp_path / "work"
    work.mkdir()
    return work


def test_the_kernel_is_this_interpreter(jupyter_env: Path) -> None:
    pytest.importorskip("ipykernel", reason="the test extra installs ipykernel")
    from jupyter_client.manager import KernelManager

    km = KernelManager(kernel_name="python3")
    assert Path(km.kernel_spec.resource_dir).is_relative_to(sys.prefix)
    assert km.format_kernel_cmd()[0] == sys.executable


def _outputs(cell: Any) -> tuple[str, dict[str, Any]]:
    """The stream text of a cell, and the data of its results and displays merged."""
    stream = "".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream")
    data: dict[str, Any] = {}
    for o in cell.outputs:
        if o.output_type in ("execute_result", "display_data"):
            data.update(o.data)
    return stream, data


def _cell(nb: Any, fragment: str) -> Any:
    (cell,) = [c for c in _code_cells(nb) if fragment in c.source]
    return cell


def test_the_notebook_runs_and_shows_what_it_says(jupyter_env: Path) -> None:
    pytest.importorskip("ipykernel", reason="the test extra installs ipykernel")
    pytest.importorskip("matplotlib", reason="the sim extra installs matplotlib")
    nbclient = pytest.importorskip("nbclient", reason="the test extra installs nbclient")

    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name="python3",
        timeout=300,
        resources={"metadata": {"path": str(jupyter_env)}},
    )
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as e:
        pytest.fail(f"a notebook cell raised:\n{e}", pytrace=False)

    for cell in _code_cells(nb):
        assert not [o for o in cell.outputs if o.output_type == "error"], cell.source[:60]
        stderr = [o for o in cell.outputs if o.get("name") == "stderr"]
        assert not [o for o in stderr if "Traceback" in o.text], cell.source[:60]

    # the taught household's report: a table, milk to buy, cereal in storage
    _, data = _outputs(_cell(nb, "report = robot.end_day(2, look=look)"))
    assert "<table" in data["text/html"] and "milk" in data["text/html"]
    assert data["text/plain"].startswith("MissingReport · day 2 · probabilistic reasoner")
    stream, _ = _outputs(_cell(nb, "robot.compare("))
    assert "to buy: ('milk',)" in stream and "fetch from storage: ('cereal',)" in stream
    # the simulated run and the comparison of both reasoners
    _, data = _outputs(_cell(nb, "run = run_experiment("))
    assert "RunResult · paper-exp1 · seed 0 · probabilistic reasoner" in data["text/html"]
    _, data = _outputs(_cell(nb, "comparison = compare("))
    assert "product + random" in data["text/html"]
    assert "probabilistic + random" in data["text/html"]
    assert "20 seeds" in data["text/plain"]
    # the plot
    _, data = _outputs(_cell(nb, "plt.show()"))
    assert "image/png" in data
    # the explanations, item by item, beside the truth
    stream, _ = _outputs(_cell(nb, "week.items"))
    lines = stream.splitlines()
    assert lines[0].startswith("week 1, day 6: truly missing")
    assert len(lines) > 1
    assert all("P(gone)" in line and "expected in" in line for line in lines[1:])


def test_the_notebook_is_linked_from_the_readme() -> None:
    readme = (NOTEBOOK.parents[2] / "README.md").read_text(encoding="utf-8")
    assert "docs/examples/quickstart.ipynb" in readme
    assert json.loads(NOTEBOOK.read_text(encoding="utf-8"))["nbformat"] == 4
