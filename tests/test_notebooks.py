"""The notebooks: stored without outputs, and executed top to bottom in a fresh kernel.

Each notebook asserts its own guarantees (base rate, start error, limits) in a
cell, so executing it is the test: any error fails. The kernel is this
interpreter (``sys.executable``): a kernelspec named ``python3`` whose argv
starts with it is written to a temporary folder put first on ``JUPYTER_PATH``,
so neither a user-level ``python3`` kernelspec nor a ``python`` on ``PATH``
outside the venv can substitute another interpreter. The notebooks run in a
temporary working folder, so nothing is written into the repository.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
NAMES = [
    "01_planar_capture",
    "02_obstacle",
    "03_spatial_capture",
    "04_time_scaling",
    "05_robot_families",
]
#: Per-cell budget [s]: a cell plans or retimes once (seconds); generous for a loaded CI machine.
CELL_TIMEOUT = 300


def read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """Kernel name ``python3``, resolved to a kernelspec that runs ``sys.executable``."""
    folder = tmp_path_factory.mktemp("jupyter")
    spec = folder / "kernels" / "python3"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    (spec / "kernel.json").write_text(
        json.dumps({"argv": argv, "display_name": "Python 3 (test)", "language": "python"})
    )
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JUPYTER_PATH", str(folder))
        mp.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # debugpy's frozen-modules note
        assert KernelSpecManager().get_kernel_spec("python3").argv[0] == sys.executable
        yield "python3"


def execute(nb: nbformat.NotebookNode, kernel: str, cwd: Path) -> nbformat.NotebookNode:
    """Run every cell; raises ``CellExecutionError`` on the first error."""
    client = NotebookClient(
        nb,
        kernel_name=kernel,
        timeout=CELL_TIMEOUT,
        allow_errors=False,
        resources={"metadata": {"path": str(cwd)}},
    )
    return client.execute()


def outputs(nb: nbformat.NotebookNode) -> list:
    return [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]


def test_the_five_notebooks_are_there():
    assert sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb")) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_stored_without_outputs(name):
    nb = read(name)
    nbformat.validate(nb)
    assert nb.metadata.kernelspec.name == "python3"
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    assert code, f"{name} has no code"
    dirty = [i for i, cell in enumerate(code) if cell.outputs or cell.execution_count is not None]
    assert not dirty, f"{name}: code cells {dirty} carry outputs; clear them before committing"


def test_kernel_is_this_interpreter(kernel, tmp_path):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import sys; sys.executable")])
    done = execute(nb, kernel, tmp_path)
    result = outputs(done)[0]
    assert result.output_type == "execute_result"
    assert result.data["text/plain"] == repr(sys.executable)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_executes(name, kernel, tmp_path):
    done = execute(read(name), kernel, tmp_path)
    produced = outputs(done)
    assert not [o for o in produced if o.output_type == "error"]
    data = [o.data for o in produced if o.output_type in ("display_data", "execute_result")]
    assert any("image/png" in d for d in data), f"{name} drew no figure"
    pages = [d["text/html"] for d in data if "text/html" in d]
    assert any("<iframe srcdoc=" in page for page in pages), f"{name} showed no replay"
    assert os.listdir(tmp_path) == [], f"{name} left files in its working folder"
