"""Every notebook: its .py/.ipynb pair agrees, the .ipynb is output-free, and it runs at smoke scale."""

from __future__ import annotations

import json

import jupytext
import pytest

from pglab import report
from pglab.claims import CLAIM_KEYS
from pglab.experiment import figure_dir

NOTEBOOKS = report.discover()


def test_there_are_notebooks():
    assert {p.parent.name for p in NOTEBOOKS} == {"labs", "replications"}


@pytest.mark.parametrize("source", NOTEBOOKS, ids=lambda p: p.stem)
def test_pair_is_in_sync_and_output_free(source):
    """`jupytext --to py:percent` of the committed .ipynb must equal the .py (run `make sync` to fix)."""
    notebook = source.with_suffix(".ipynb")
    assert notebook.is_file(), f"{notebook.name} is missing: run `make sync`"
    as_text = jupytext.writes(jupytext.read(notebook), fmt="py:percent")
    assert as_text == source.read_text(), f"{notebook.name} differs from {source.name}: run `make sync`"
    cells = json.loads(notebook.read_text())["cells"]
    assert all(not c.get("outputs") for c in cells if c["cell_type"] == "code"), (
        f"{notebook.name} has outputs"
    )
    parameters = [c for c in cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(parameters) == 1, f"{source.name} needs exactly one cell tagged 'parameters'"


MAX_CELL_LINES = 40  # DESIGN.md: cells are short; logic lives in the library


@pytest.mark.parametrize("source", NOTEBOOKS, ids=lambda p: p.stem)
def test_code_cells_are_short(source):
    """No code cell over 40 lines (long logic belongs in the notebook's pglab.analysis module)."""
    cells = jupytext.read(source).cells
    long = [
        (i, len(c.source.splitlines()))
        for i, c in enumerate(cells)
        if c.cell_type == "code" and len(c.source.splitlines()) > MAX_CELL_LINES
    ]
    assert not long, f"{source.name}: code cells (index, lines) over {MAX_CELL_LINES} lines: {long}"


@pytest.mark.notebook
@pytest.mark.parametrize("source", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_at_smoke_scale(source):
    failed = report.build("smoke", only=[source.stem], force=True, notebook_timeout=600, quiet=True)
    readme = (report.report_dir("smoke") / "README.md").read_text()
    assert failed == 0, next((line for line in readme.splitlines() if "**Failed:**" in line), readme[-2000:])
    claims = json.loads((figure_dir(source.stem, "smoke") / "claims.json").read_text())
    assert claims and all(set(c) == set(CLAIM_KEYS) for c in claims)
    failing = [c["id"] for c in claims if c["kind"] == "check" and c["verdict"] == "fails"]
    assert not failing, f"{source.stem}: these checks fail at smoke scale: {failing}"
    assert list(figure_dir(source.stem, "smoke").glob("*.png")), f"{source.stem} drew no figure"
