"""Shared test set-up: headless matplotlib, one torch thread, a private results store per test."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_results(tmp_path_factory, monkeypatch):
    """Every test gets its own results store and archive, so nothing leaks between tests, into results/ or
    from the committed archive/."""
    monkeypatch.setenv("PGLAB_RESULTS", str(tmp_path_factory.mktemp("results")))
    monkeypatch.setenv("PGLAB_ARCHIVE", str(tmp_path_factory.mktemp("archive")))
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
