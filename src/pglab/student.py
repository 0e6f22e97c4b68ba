"""Student editions of the labs: one notebook source, the solutions stripped the way nbgrader strips them.

A lab marks each answer with nbgrader's delimiters, and names the exercise on the opening line::

    def returns_to_go(rewards, gamma):
        ### BEGIN SOLUTION Exercise 2: a backward loop v_t = r_t + gamma v_{t+1}, one entry per reward
        ...
        ### END SOLUTION

The student edition replaces each region by ``raise NotImplementedError("Exercise 2: ...")`` at the marker's
indentation and deletes ``### BEGIN HIDDEN TESTS`` / ``### END HIDDEN TESTS`` regions with their delimiters;
outputs are emptied. nbgrader matches the same delimiters as substrings of a line, so an instructor can also
run ``nbgrader generate_assignment --ClearSolutions.enforce_metadata=False`` on the solution edition.

``python -m pglab.student labs/*.py`` (``make student``) writes ``build/student/labs/<lab>.ipynb``.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

BEGIN_SOLUTION = "BEGIN SOLUTION"
END_SOLUTION = "END SOLUTION"
BEGIN_HIDDEN_TESTS = "BEGIN HIDDEN TESTS"
END_HIDDEN_TESTS = "END HIDDEN TESTS"
_EXERCISE = re.compile(r"BEGIN SOLUTION\s+(Exercise (\d+): \S.*?)\s*$")


@dataclass(frozen=True)
class Exercise:
    """One solution region: its number, the instruction its stub raises, and the solution lines it hides."""

    number: int
    instruction: str
    solution: tuple[str, ...]


def _marker(line: str, delimiter: str) -> bool:
    """Whether ``line`` is a comment line carrying ``delimiter`` (nbgrader: a substring of the line)."""
    return line.lstrip().startswith("#") and delimiter in line


def _regions(source: str, where: str) -> tuple[list[str], list[Exercise]]:
    """The stripped lines of ``source`` and the exercises found in it; malformed regions raise ValueError."""
    kept: list[str] = []
    exercises: list[Exercise] = []
    open_exercise: tuple[int, str] | None = None
    solution: list[str] = []
    hidden = False
    for number, line in enumerate(source.splitlines(), start=1):
        if _marker(line, BEGIN_SOLUTION):
            if open_exercise or hidden:
                raise ValueError(f"{where}, line {number}: a solution region opens inside another region")
            found = _EXERCISE.search(line)
            if found is None:
                raise ValueError(
                    f"{where}, line {number}: {line.strip()!r} must name its exercise, e.g. "
                    f"'### BEGIN SOLUTION Exercise 2: <what to write>'"
                )
            open_exercise, solution = (int(found.group(2)), found.group(1)), []
            indent = line[: len(line) - len(line.lstrip())]
            kept.append(f"{indent}raise NotImplementedError({found.group(1)!r})")
        elif _marker(line, END_SOLUTION):
            if open_exercise is None:
                raise ValueError(f"{where}, line {number}: END SOLUTION without a BEGIN SOLUTION")
            exercises.append(Exercise(open_exercise[0], open_exercise[1], tuple(solution)))
            open_exercise = None
        elif _marker(line, BEGIN_HIDDEN_TESTS):
            if open_exercise or hidden:
                raise ValueError(f"{where}, line {number}: a hidden-test region opens inside another region")
            hidden = True
        elif _marker(line, END_HIDDEN_TESTS):
            if not hidden:
                raise ValueError(f"{where}, line {number}: END HIDDEN TESTS without a BEGIN HIDDEN TESTS")
            hidden = False
        elif open_exercise:
            solution.append(line)
        elif not hidden:
            kept.append(line)
    if open_exercise or hidden:
        raise ValueError(
            f"{where}: a {'solution' if open_exercise else 'hidden-test'} region is never closed"
        )
    return kept, exercises


def strip_solutions(source: str, where: str = "cell") -> str:
    """``source`` with every solution region replaced by its stub and every hidden-test region removed."""
    kept, _ = _regions(source, where)
    return "\n".join(kept)


def exercises(source: str, where: str = "cell") -> list[Exercise]:
    """The solution regions of ``source``, in order."""
    return _regions(source, where)[1]


def student_notebook(path: str | Path):
    """The student edition of the jupytext notebook ``path``: code solutions stubbed, no outputs."""
    import jupytext

    notebook = jupytext.read(path)
    for index, cell in enumerate(notebook.cells):
        if cell.cell_type == "code":
            cell.source = strip_solutions(cell.source, f"{Path(path).name} cell {index}")
            cell.outputs = []
            cell.execution_count = None
    return notebook


def lab_exercises(path: str | Path) -> list[Exercise]:
    """Every solution region of the notebook ``path``, in order."""
    import jupytext

    notebook = jupytext.read(path)
    return [
        exercise
        for index, cell in enumerate(notebook.cells)
        if cell.cell_type == "code"
        for exercise in exercises(cell.source, f"{Path(path).name} cell {index}")
    ]


def write_student_editions(sources: Iterable[str | Path], out: str | Path) -> list[Path]:
    """Write ``out/<folder>/<stem>.ipynb`` for each notebook source (e.g. ``build/student/labs/lab01_...``)."""
    import nbformat

    written = []
    for source in map(Path, sources):
        target = Path(out) / source.parent.name / f"{source.stem}.ipynb"
        target.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(student_notebook(source), target)
        written.append(target)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pglab.student [--out build/student] labs/*.py``."""
    parser = argparse.ArgumentParser(prog="python -m pglab.student", description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="+", type=Path, help="jupytext notebook sources, e.g. labs/*.py")
    parser.add_argument("--out", type=Path, default=Path("build/student"), help="output folder")
    args = parser.parse_args(argv)
    try:
        written = write_student_editions(args.sources, args.out)
    except ValueError as err:  # a malformed solution region: one line naming the notebook, cell and line
        print(f"error: {err}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
