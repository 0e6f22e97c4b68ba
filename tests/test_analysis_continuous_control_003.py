"""Per-run summaries of notebook continuous_control_003 against hand-made tables."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from pglab.analysis.continuous_control_003 import (
    censored_steps,
    full_step_share,
    per_run_mean,
    wall_clock_to_threshold,
)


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


def _episodes(variant: str, seed: int, returns: list[float], wall_s: list[float]) -> pd.DataFrame:
    lengths = [int(r) for r in returns]
    return pd.DataFrame(
        {
            "variant": variant,
            "seed": seed,
            "episode": range(len(returns)),
            "return": returns,
            "wall_s": wall_s,
            "env_steps": pd.Series(lengths).cumsum(),
        }
    )


def test_wall_clock_to_threshold_by_hand():
    """Window 2, threshold 40: run A's moving means are (-, 20, 40, 35), so it reaches 40 at episode 2 (3.0 s,
    10 + 30 + 50 = 90 env steps); run B's are (-, 25): its single 50 is no full window, so it is censored at its
    training time, 9.5 s."""
    episodes = pd.concat(
        [
            _episodes("A", 0, [10, 30, 50, 20], [1.0, 2.0, 3.0, 4.0]),
            _episodes("B", 0, [50, 0], [0.5, 0.6]),
        ]
    )
    train_wall = pd.Series({("A", 0): 4.5, ("B", 0): 9.5})
    table = wall_clock_to_threshold(episodes, train_wall, threshold=40.0, window=2).set_index("variant")
    assert table.loc["A", ["wall_s", "env_steps", "censored_wall_s"]].tolist() == [3.0, 90.0, 3.0]
    assert bool(table.loc["A", "reached"]) and not bool(table.loc["B", "reached"])
    assert math.isnan(table.loc["B", "wall_s"]) and math.isnan(table.loc["B", "env_steps"])
    assert table.loc["B", "censored_wall_s"] == 9.5


def test_wall_clock_to_threshold_window_one_is_the_first_good_episode():
    episodes = _episodes("A", 3, [10, 45, 60], [1.0, 2.5, 4.0])
    table = wall_clock_to_threshold(episodes, pd.Series({("A", 3): 5.0}), threshold=40.0, window=1)
    assert table["wall_s"].tolist() == [2.5] and table["seed"].tolist() == [3]


def test_wall_clock_to_threshold_rejects_an_empty_window():
    with pytest.raises(ValueError, match="window must be an int >= 1, got 0"):
        wall_clock_to_threshold(_episodes("A", 0, [1.0], [1.0]), pd.Series({("A", 0): 1.0}), 1.0, 0)
