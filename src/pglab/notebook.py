"""One set-up helper for every notebook: threads, its figure folder, its claims, the runs behind its figures.

A notebook's first code cell after the parameters reads::

    nb = start_notebook("robot_learning_002")   # one torch thread, figures/<name>/, Claims
    ...
    nb.record_runs("REINFORCE 002", sweep)      # which configs, run keys and trainers are behind the figures
    ...
    nb.finish()                                 # writes claims.json and runs.json, shows the claims table

and renders its discussion from measured values with :func:`markdown` (no number typed from a previous run).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pglab.claims import Claims
from pglab.experiment import current_scale, figure_dir


@dataclass
class NotebookContext:
    """What a notebook writes to: its name, scale, figure folder, claims and the sweeps behind its figures."""

    name: str
    scale: str
    out: Path
    claims: Claims
    runs: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def record_runs(self, label: str, sweep: Any) -> None:
        """Remember the runs of one sweep (config class, non-default fields, seed, run key, trainer)."""
        if label in self.runs:
            raise ValueError(f"sweep label {label!r} is recorded twice in {self.name}")
        self.runs[label] = sweep.records()

    def finish(self) -> Claims:
        """Write ``claims.json`` and ``runs.json`` (the runs behind the figures) and return the claims."""
        self.claims.write(self.out)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=self.out)
        with os.fdopen(fd, "w") as handle:
            json.dump({"notebook": self.name, "scale": self.scale, "sweeps": self.runs}, handle, indent=1)
            handle.write("\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, self.out / "runs.json")
        return self.claims


def start_notebook(name: str) -> NotebookContext:
    """Set up a notebook: one torch thread (small nets run fastest so), its figure folder, its Claims."""
    import torch

    torch.set_num_threads(1)
    scale = current_scale()
    return NotebookContext(name=name, scale=scale, out=figure_dir(name, scale), claims=Claims(name, scale))


def markdown(text: str):
    """Display ``text`` as Markdown (for discussion cells whose numbers are f-string-rendered measurements)."""
    from IPython.display import Markdown

    return Markdown(text)
