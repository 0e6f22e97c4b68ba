"""Scales, the experiment protocol and where a notebook's outputs go.

An *experiment config* is a frozen dataclass with JSON-serialisable fields and a method
``run(seed) -> RunResult``; a config that trains many runs at once also has ``run_many(seeds)``.
Scale presets (``smoke``, ``default``, ``paper``) change only budgets, never the algorithm:
a notebook writes ``N_RUNS = scaled(smoke=2, default=10, paper=30)`` in its parameters cell.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any, TypeVar

from pglab.paths import build_root, project_root

SCALES = ("smoke", "default", "paper")
"""``smoke``: CI, seconds to a minute per notebook; ``default``: every claim checkable within minutes;
``paper``: the source document's own protocol."""

T = TypeVar("T")


def validate_scale(scale: str) -> str:
    """Return ``scale`` if it is one of :data:`SCALES`, else raise a ValueError naming it."""
    if scale not in SCALES:
        raise ValueError(f"unknown scale {scale!r}: PGLAB_SCALE must be one of {', '.join(SCALES)}")
    return scale


def current_scale() -> str:
    """The scale of this process: ``PGLAB_SCALE`` (default ``default``), validated."""
    return validate_scale(os.environ.get("PGLAB_SCALE", "default"))


def scaled(*, smoke: T, default: T, paper: T) -> T:
    """The value for the current scale, e.g. ``episodes = scaled(smoke=50, default=5_000, paper=50_000)``."""
    return {"smoke": smoke, "default": default, "paper": paper}[current_scale()]


def figure_dir(notebook: str, scale: str | None = None) -> Path:
    """Folder for a notebook's figures, CSVs and claims.json (created).

    ``default`` writes the committed ``figures/<notebook>/``, ``paper`` writes ``figures/paper/<notebook>/`` (so a
    paper-scale run sits beside the default figures instead of over them); ``smoke`` writes only under
    ``build/smoke/figures/<notebook>/`` so CI never touches committed figures.
    """
    scale = validate_scale(scale or current_scale())
    if not notebook or "/" in notebook or notebook.startswith(".") or notebook == "paper":
        raise ValueError(f"notebook name must be a plain file stem other than 'paper', got {notebook!r}")
    base = {
        "smoke": build_root() / "smoke" / "figures",
        "default": project_root() / "figures",
        "paper": project_root() / "figures" / "paper",
    }[scale]
    path = base / notebook
    path.mkdir(parents=True, exist_ok=True)
    return path


def config_dict(config: Any) -> dict[str, Any]:
    """The identity of a config: its class and fields, as plain JSON-able data (tuples become lists)."""
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise TypeError(f"an experiment config must be a dataclass instance, got {type(config).__name__}")
    if not hasattr(config, "run"):
        raise TypeError(f"{type(config).__name__} has no run(seed) method, so it is not an experiment config")
    fields = dataclasses.asdict(config)
    try:
        json.dumps(fields)
    except TypeError as err:
        raise TypeError(f"{type(config).__name__} has a field that is not JSON-serialisable: {err}") from None
    return {"class": f"{type(config).__module__}.{type(config).__qualname__}", "fields": fields}
