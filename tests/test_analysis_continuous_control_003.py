"""Per-run summaries of notebook continuous_control_003 against hand-made tables."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from pglab.analysis.continuous_control_003 import censored_steps, full_step_share, per_run_mean


def test_censored_steps_count_failures_at_the_common_budget():
    reach = pd.DataFrame(
        {
            "variant": ["DDPG", "DDPG", "TRPO"],
            "seed": [0, 1, 0],
            "steps": [6000.0, math.nan, math.nan],
            "reached": [True, False, False],
        }
    )
    got = censored_steps(reach, budget=100_000)
    assert got.to_dict() == {("DDPG", 0): 6000.0, ("DDPG", 1): 100_000.0, ("TRPO", 0): 100_000.0}
    with pytest.raises(ValueError, match="budget"):
        censored_steps(reach, budget=5000)


def test_per_run_mean_is_the_mean_over_each_runs_rows():
    table = pd.DataFrame(
        {"variant": ["a", "a", "a", "b"], "seed": [0, 0, 1, 0], "eval_return": [-100.0, -300.0, -50.0, 7.0]}
    )
    assert per_run_mean(table, "eval_return").to_dict() == {("a", 0): -200.0, ("a", 1): -50.0, ("b", 0): 7.0}


def test_full_step_share_counts_only_accepted_full_steps():
    updates = pd.DataFrame(
        {
            "variant": ["TRPO"] * 4 + ["Q-Prop"] * 2,
            "step_fraction": [1.0, 0.5, 1.0, 0.0, 1.0, 1.0],
            "accepted": [1.0, 1.0, 1.0, 0.0, 1.0, 0.0],
        }
    )
    assert full_step_share(updates).to_dict() == {"Q-Prop": 0.5, "TRPO": 0.5}
