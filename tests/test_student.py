"""The student editions (pglab.student): nbgrader-style stripping against hand-written expectations, every lab's
edition free of solution lines, every exercise with a self-check, and the student edition stopping at its first
exercise when executed."""

from __future__ import annotations

import importlib
import re

import jupytext
import nbformat
import pytest

from pglab import report
from pglab.student import exercises, lab_exercises, strip_solutions, student_notebook, write_student_editions

LABS = [path for path in report.discover() if path.parent.name == "labs"]

SOURCE = """\
import numpy as np


def returns_to_go(rewards, gamma):
    \"\"\"Docstring stays.\"\"\"
    ### BEGIN SOLUTION Exercise 2: a backward loop
    out = np.zeros(len(rewards))
    return out
    ### END SOLUTION


### BEGIN SOLUTION Exercise 3: the answer, a number
answer = 42
### END SOLUTION
check.exercise_2(returns_to_go)
### BEGIN HIDDEN TESTS
assert answer == 42
### END HIDDEN TESTS
print("done")"""

STUDENT = """\
import numpy as np


def returns_to_go(rewards, gamma):
    \"\"\"Docstring stays.\"\"\"
    raise NotImplementedError('Exercise 2: a backward loop')


raise NotImplementedError('Exercise 3: the answer, a number')
check.exercise_2(returns_to_go)
print("done")"""


def test_strip_replaces_solutions_with_indented_stubs_and_drops_hidden_tests():
    assert strip_solutions(SOURCE) == STUDENT
    assert [(e.number, e.instruction, e.solution) for e in exercises(SOURCE)] == [
        (2, "Exercise 2: a backward loop", ("    out = np.zeros(len(rewards))", "    return out")),
        (3, "Exercise 3: the answer, a number", ("answer = 42",)),
    ]


def test_stripping_is_idempotent_and_a_source_without_regions_is_unchanged():
    assert strip_solutions(STUDENT) == STUDENT
    assert strip_solutions(strip_solutions(SOURCE)) == strip_solutions(SOURCE)
    assert exercises(STUDENT) == []


@pytest.mark.parametrize(
    ("source", "message"),
    [
        ("### BEGIN SOLUTION\nx = 1\n### END SOLUTION", r"line 1: .* must name its exercise"),
        ("### BEGIN SOLUTION Exercise 1: x\nx = 1", "solution region is never closed"),
        ("x = 1\n### END SOLUTION", "line 2: END SOLUTION without a BEGIN SOLUTION"),
        (
            "### BEGIN SOLUTION Exercise 1: x\n### BEGIN SOLUTION Exercise 2: y",
            "line 2: a solution region opens",
        ),
        ("### BEGIN HIDDEN TESTS\nassert True", "hidden-test region is never closed"),
    ],
)
def test_malformed_regions_are_errors_naming_the_line(source, message):
    with pytest.raises(ValueError, match=message):
        strip_solutions(source, "lab.py cell 3")


def test_there_are_labs():
    assert len(LABS) >= 1


@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_student_edition_has_no_solution_line_and_no_output(lab, tmp_path):
    (written,) = write_student_editions([lab], tmp_path)
    assert written == tmp_path / "labs" / f"{lab.stem}.ipynb"
    student = nbformat.read(written, as_version=4)
    code = "\n".join(c.source for c in student.cells if c.cell_type == "code")
    # the regions read straight from the .py text, independently of pglab.student
    text = lab.read_text()
    regions = re.findall(r"^[ \t]*### BEGIN SOLUTION.*\n((?:.*\n)*?)[ \t]*### END SOLUTION", text, re.M)
    outside = set(re.sub(r"### BEGIN SOLUTION.*?### END SOLUTION", "", text, flags=re.S).splitlines())
    hidden = {line for region in regions for line in region.splitlines() if line.strip()} - outside
    assert len(regions) >= 3 and hidden, f"{lab.name} has too few solution regions"
    leaked = sorted(hidden & set(code.splitlines()))
    assert not leaked, f"solution lines left in the student edition: {leaked}"
    assert not re.search(r"BEGIN SOLUTION|END SOLUTION|HIDDEN TESTS", code)
    assert all(
        not c.get("outputs") and c.get("execution_count") is None for c in student.cells if "outputs" in c
    )
    assert strip_solutions(code) == code  # idempotent on the whole edition


@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_every_exercise_has_a_self_check_after_it(lab):
    found = lab_exercises(lab)
    numbers = sorted({e.number for e in found})
    assert numbers == list(range(1, len(numbers) + 1)), f"{lab.name}: exercises are numbered {numbers}"
    check = importlib.import_module(f"pglab.checks.{lab.stem}")
    code_cells = [c.source for c in jupytext.read(lab).cells if c.cell_type == "code"]
    for number in numbers:
        assert callable(getattr(check, f"exercise_{number}", None)), f"no check.exercise_{number}"
        first = next(i for i, c in enumerate(code_cells) if f"Exercise {number}:" in c)
        assert any(f"check.exercise_{number}(" in c for c in code_cells[first:]), (
            f"{lab.name}: exercise {number} is never checked after its solution"
        )
    assert not hasattr(check, f"exercise_{len(numbers) + 1}"), "a check without an exercise"


@pytest.mark.notebook
@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_student_edition_runs_until_its_first_exercise_and_stops_with_its_message(lab, monkeypatch):
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    monkeypatch.setenv("PGLAB_SCALE", "smoke")
    notebook = student_notebook(lab)
    client = NotebookClient(
        notebook,
        kernel_name=report.KERNEL_NAME,
        timeout=300,
        resources={"metadata": {"path": str(lab.parent)}},
    )
    with pytest.raises(CellExecutionError):
        client.execute()
    failed = [
        (i, o)
        for i, c in enumerate(notebook.cells)
        if c.cell_type == "code"
        for o in c.outputs
        if o.output_type == "error"
    ]
    assert len(failed) == 1
    index, error = failed[0]
    first = lab_exercises(lab)[0]
    assert (error.ename, error.evalue) == ("NotImplementedError", first.instruction)
    assert f"check.exercise_{first.number}(" in notebook.cells[index].source
    assert all(c.execution_count is None for c in notebook.cells[index + 1 :] if c.cell_type == "code")
