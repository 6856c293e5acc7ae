"""The notebooks: stored with their outputs, and executed top to bottom in a fresh kernel.

Each notebook asserts its own guarantees (the verdict of the independent check) in a
cell, so executing it is the test: any error fails. The stored notebooks carry the
outputs of one such execution, so that a reader sees the figures, reports and replays
without running anything; ``make notebooks`` (``python -m tests.test_notebooks``)
writes them, and a notebook committed without its outputs fails here.

The kernel is this interpreter (``sys.executable``): a kernelspec named ``python3``
whose argv starts with it is written to a temporary folder put first on
``JUPYTER_PATH``, so neither a user-level ``python3`` kernelspec nor a ``python`` on
``PATH`` outside the venv can substitute another interpreter. The notebooks run in a
temporary working folder, so nothing is written into the repository.

What varies between two executions: planning times, and the object ids meshcat draws
at random in the replay pages. Cell timings are not recorded (``record_timing``), so
nothing else does.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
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
    "06_model_errors",
]
#: Per-cell budget [s]: a cell plans or retimes once (seconds); generous for a loaded CI machine.
CELL_TIMEOUT = 300


def read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)


@contextmanager
def this_interpreter(folder: Path) -> Iterator[str]:
    """Kernel name ``python3``: a kernelspec in ``folder`` that runs ``sys.executable``."""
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


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    with this_interpreter(tmp_path_factory.mktemp("jupyter")) as name:
        yield name


def execute(nb: nbformat.NotebookNode, kernel: str, cwd: Path) -> nbformat.NotebookNode:
    """Run every cell; raises ``CellExecutionError`` on the first error."""
    client = NotebookClient(
        nb,
        kernel_name=kernel,
        timeout=CELL_TIMEOUT,
        allow_errors=False,
        record_timing=False,  # no wall-clock stamps in the stored cells' metadata
        resources={"metadata": {"path": str(cwd)}},
    )
    return client.execute()


def store(name: str, kernel: str) -> nbformat.NotebookNode:
    """Execute a notebook in a temporary working folder and write it back with its outputs.

    The file is replaced only once the whole notebook ran (a failing cell leaves it as it
    was), through a temporary file beside it.

    Raises:
        CellExecutionError: A cell failed.
        RuntimeError: The notebook left files in its working folder.
    """
    with tempfile.TemporaryDirectory(prefix=f"{name}-") as cwd:
        done = execute(read(name), kernel, Path(cwd))
        left = sorted(os.listdir(cwd))
    if left:
        raise RuntimeError(f"{name} left files in its working folder: {left}")
    nbformat.validate(done)
    path = NOTEBOOKS / f"{name}.ipynb"
    tmp = path.with_name(f".{path.name}.tmp")
    nbformat.write(done, tmp)
    os.replace(tmp, path)
    return done


def outputs(nb: nbformat.NotebookNode) -> list:
    return [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]


def test_the_six_notebooks_are_there():
    assert sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb")) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_stored_with_the_outputs_of_one_execution(name):
    """Every code cell ran, once, in order, in one kernel, without an error; the figures
    and the replay are there; no wall-clock stamps (what ``make notebooks`` writes)."""
    nb = read(name)
    nbformat.validate(nb)
    assert nb.metadata.kernelspec.name == "python3"
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    assert code, f"{name} has no code"
    counts = [cell.execution_count for cell in code]
    assert counts == list(range(1, len(code) + 1)), (
        f"{name}: execution counts {counts}; store it executed top to bottom: make notebooks"
    )
    stored = outputs(nb)
    assert not [o for o in stored if o.output_type == "error"], f"{name} stored an error"
    data = [o.data for o in stored if o.output_type in ("display_data", "execute_result")]
    assert any("image/png" in d for d in data), f"{name} stores no figure; make notebooks"
    assert any("<iframe srcdoc=" in d.get("text/html", "") for d in data), name
    stamped = [i for i, cell in enumerate(code) if "execution" in cell.metadata]
    assert not stamped, f"{name}: code cells {stamped} carry timings; store it with make notebooks"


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


def main() -> None:
    """``make notebooks``: execute every notebook in place, in this interpreter's kernel."""
    with (
        tempfile.TemporaryDirectory(prefix="jupyter-") as folder,
        this_interpreter(Path(folder)) as kernel,
    ):
        for name in NAMES:
            done = store(name, kernel)
            print(f"{name}: {len(done.cells)} cells executed and stored", flush=True)


if __name__ == "__main__":
    main()
