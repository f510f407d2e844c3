"""The notebooks run, from a working directory of their own, and show their figures."""

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
# a cell draws when it calls a plot_* function of parashock or matplotlib itself
_DRAWS = re.compile(r"\bplot_\w+\(|\bplt\.subplots\(|\.plot\(|\.semilogx\(|\.contourf\(")


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 3


@pytest.mark.slow  # end to end: CI runs it once, in its slow pass
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs_elsewhere_and_shows_every_figure(path, tmp_path, monkeypatch):
    # the kernel gets the environment a user's has: no backend forced (the test
    # session's own MPLBACKEND=Agg would hide every figure)
    monkeypatch.delenv("MPLBACKEND", raising=False)
    notebook = nbformat.read(path, as_version=4)
    # the kernel starts in an empty folder: data come from the package, the
    # notebook finds the datasets itself
    client = NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()
    drawing = [
        c for c in notebook.cells if c.cell_type == "code" and _DRAWS.search(c.source)
    ]
    assert drawing, "expected cells that draw figures"
    for cell in drawing:
        images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        assert images, f"a cell that draws shows no figure: {cell.source[:80]!r}"
