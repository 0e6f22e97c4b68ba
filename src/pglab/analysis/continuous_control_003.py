"""Per-run summaries of the seed 003 continuous-control notebook (``continuous_control_003``).

Each claim of the notebook is decided over runs (one number per run, :mod:`pglab.stats`); these turn the
sweep's ``eval`` and ``updates`` tables into those numbers. Nothing here trains.
"""

from __future__ import annotations

import pandas as pd


def censored_steps(reach: pd.DataFrame, budget: float) -> pd.Series:
    """Per (variant, seed): env steps to the threshold, a run that never reached it counted as ``budget``.

    ``reach`` is the table of ``steps_to_threshold`` (columns variant, seed, steps, reached). Counting every
    failure at one common budget (the largest of all arms) gives no arm credit for a short budget.
    """
    if (reach.loc[reach["reached"], "steps"] > budget).any():
        raise ValueError(
            f"budget {budget} is below a reached run's steps; pass the largest budget of all arms"
        )
    steps = reach["steps"].where(reach["reached"], budget)
    return pd.Series(steps.to_numpy(dtype=float), index=pd.MultiIndex.from_frame(reach[["variant", "seed"]]))


def per_run_mean(table: pd.DataFrame, column: str) -> pd.Series:
    """Per (variant, seed): the mean of ``column`` over a run's rows (e.g. the area under its eval curve)."""
    return table.groupby(["variant", "seed"])[column].mean()


def full_step_share(updates: pd.DataFrame) -> pd.Series:
    """Per variant: the share of TRPO updates whose first trial, the full natural-gradient step scaled to the
    KL boundary by the quadratic model, was accepted (``step_fraction`` 1 and ``accepted``)."""
    first = (updates["step_fraction"] == 1.0) & (updates["accepted"] == 1.0)
    return first.groupby(updates["variant"]).mean()
