"""Where pglab reads and writes: the project root, the results store, figure folders."""

from __future__ import annotations

import os
from pathlib import Path


def project_root() -> Path:
    """The pglab checkout (the folder holding pyproject.toml), or the working directory if not installed editable.

    ``PGLAB_ROOT`` overrides it (the report sets it for the notebooks it executes).
    """
    if "PGLAB_ROOT" in os.environ:
        return Path(os.environ["PGLAB_ROOT"]).resolve()
    candidate = Path(__file__).resolve().parents[2]
    if (candidate / "pyproject.toml").is_file() and (candidate / "src" / "pglab").is_dir():
        return candidate
    return Path.cwd().resolve()


def results_root() -> Path:
    """The results store's folder: ``PGLAB_RESULTS`` or ``<root>/results``.

    An empty ``PGLAB_RESULTS`` is refused rather than read as the working directory.
    """
    value = os.environ.get("PGLAB_RESULTS")
    if value is None:
        return (project_root() / "results").resolve()
    if not value.strip():
        raise ValueError(
            f"PGLAB_RESULTS must be a folder path, got {value!r}; unset it to use {project_root() / 'results'}"
        )
    return Path(value).resolve()


def archive_root() -> Path:
    """The committed run archive: ``PGLAB_ARCHIVE`` or ``<root>/archive``.

    It holds stored runs in the results store's layout, committed to git, so that runs too long for one
    session (paper scale) survive a fresh clone; :class:`pglab.store.ResultStore` reads it after its own folder.
    """
    value = os.environ.get("PGLAB_ARCHIVE")
    if value is None:
        return (project_root() / "archive").resolve()
    if not value.strip():
        raise ValueError(
            f"PGLAB_ARCHIVE must be a folder path, got {value!r}; unset it to use {project_root() / 'archive'}"
        )
    return Path(value).resolve()


def build_root() -> Path:
    """Scratch output (smoke-scale figures, executed notebooks): ``<root>/build``."""
    return project_root() / "build"
