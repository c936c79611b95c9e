"""The notebooks run from top to bottom and are stored without outputs.

Each ``notebooks/*.ipynb`` is executed with nbclient on the ``python3`` kernel
that ipykernel provides in this environment (no ``ipykernel install`` step),
with the notebooks folder as working directory; any cell error fails the test.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
KERNEL = "python3"
TIMEOUT = 120  # [s] per cell; each notebook runs in well under 30 s


def test_there_are_notebooks():
    names = [p.name for p in PATHS]
    assert "01_flexible_arm.ipynb" in names
    assert "02_paper_experiment.ipynb" in names


def test_the_kernel_is_this_python():
    """``python3`` resolves to ipykernel in this interpreter (native or registered spec)."""
    try:
        spec = KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel:  # pragma: no cover - jupyter_client always knows the native kernel
        pytest.fail("no python3 kernel: is ipykernel installed in this environment?")
    argv0 = spec.argv[0]
    # jupyter_client replaces a bare "python" by sys.executable when it launches the kernel.
    assert (
        argv0 in {"python", "python3", sys.executable}
        or Path(argv0).resolve() == Path(sys.executable).resolve()
    )
    assert "ipykernel" in " ".join(spec.argv)


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_is_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.execution_count is None, f"{path.name}: stored execution count"
            assert cell.outputs == [], f"{path.name}: stored outputs"


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs_without_errors(path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        kernel_name=KERNEL,
        timeout=TIMEOUT,
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    try:
        client.execute()
    except CellExecutionError as exc:
        pytest.fail(f"{path.name} failed:\n{exc}")
    errors = [
        out
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.outputs
        if out.output_type == "error"
    ]
    assert not errors, f"{path.name}: {errors[0].ename}: {errors[0].evalue}"
    # Every code cell ran.
    assert all(c.execution_count is not None for c in nb.cells if c.cell_type == "code")


def test_every_notebook_is_in_the_development_table():
    """docs/development.md lists each notebook (issue 30: 10_your_own_law was missing)."""
    table = (NOTEBOOKS.parent / "docs" / "development.md").read_text()
    missing = [p.name for p in PATHS if f"`notebooks/{p.name}`" not in table]
    assert missing == []
