"""pglab.analysis.ppo_vs_sac_002: per-run figure data, checked against values computed by hand on small tables."""

from __future__ import annotations

import pandas as pd
import pytest

from pglab.analysis.ppo_vs_sac_002 import best_average, first_episodes, projected_env_steps, run_summary
from pglab.results import RunResult, episodes_frame
from pglab.sweep import SweepResult


def tidy(runs: dict[tuple[str, int], list[int]]) -> pd.DataFrame:
    """A tidy episodes table whose returns equal the lengths given per run (cart-pole: +1 per step)."""
    frames = [
        episodes_frame(lengths, lengths, [0.5 * (i + 1) for i in range(len(lengths))]).assign(
            variant=v, seed=s
        )
        for (v, s), lengths in runs.items()
    ]
    return pd.concat(frames, ignore_index=True)


def test_best_average_uses_full_windows_and_counts_episodes_from_one():
    episodes = tidy({("a", 0): [100, 5, 30, 90, 10], ("b", 3): [4, 8]})
    out = best_average(episodes, window=2).set_index(["variant", "seed"])
    # run a: window means 52.5, 17.5, 60, 50 -> best 60, window ending at the 4th episode (100+5+30+90 steps)
    assert out.loc[("a", 0), "best_average_return"] == 60.0
    assert out.loc[("a", 0), "episodes_to_best"] == 4
    assert out.loc[("a", 0), "env_steps_to_best"] == 225
    assert out.loc[("a", 0), "wall_s_to_best"] == 2.0
    # the lucky first episode (100) alone is not a best average; a run shorter than the window uses all of it
    assert best_average(episodes, window=3).set_index(["variant", "seed"]).loc[("b", 3)].to_dict() == {
        "window": 2,
        "best_average_return": 6.0,
        "episodes_to_best": 2,
        "env_steps_to_best": 12,
        "wall_s_to_best": 1.0,
    }


def test_first_episodes_and_its_bad_input():
    episodes = tidy({("a", 0): [10, 20, 30, 40], ("b", 1): [7, 7, 7]})
    out = first_episodes(episodes, 3).set_index("variant")
    assert out.loc["a", "mean_return"] == 20.0 and out.loc["a", "env_steps"] == 60
    assert out.loc["b", "wall_s"] == 1.5
    with pytest.raises(ValueError, match=r"\('b', seed 1\) has 3 episodes < k = 4"):
        first_episodes(episodes, 4)
    with pytest.raises(ValueError, match="k must be an int >= 1, got 0"):
        first_episodes(episodes, 0)
    with pytest.raises(ValueError, match="lacks columns"):
        first_episodes(episodes.drop(columns="wall_s"), 1)


def test_projected_env_steps_extends_with_the_tail_mean_length():
    episodes = tidy({("a", 0): [10, 20, 30, 40]})
    row = projected_env_steps(episodes, target_episodes=10, tail=2).iloc[0]
    assert row["env_steps"] == 100
    assert row["projected_env_steps"] == 100 + 6 * 35  # 6 more episodes of (30 + 40) / 2 steps
    assert projected_env_steps(episodes, target_episodes=3).iloc[0]["projected_env_steps"] == 100
    with pytest.raises(ValueError, match="target_episodes must be an int >= 1"):
        projected_env_steps(episodes, target_episodes=1.5)


def test_run_summary_charges_batched_runs_by_env_steps():
    def result(lengths, **scalars):
        base = {"test_mean_return": 100.0, "test_std_return": 3.0}
        return RunResult(episodes_frame(lengths, lengths, [1.0] * len(lengths)), scalars={**base, **scalars})

    sweep = SweepResult(
        runs={
            # a batch of two REINFORCE runs (6 s of batch time): each run's own clock counts the batch
            ("B=20", 0): result([10, 30], train_wall_s=6.0, amortized_train_wall_s=3.0),
            ("B=80", 0): result([100, 100], train_wall_s=6.0, amortized_train_wall_s=3.0),
            # SB3: env_steps includes the unfinished last episode
            ("SAC", 0): result([50, 50], train_wall_s=30.0, env_steps=120.0),
        }
    )
    out = run_summary(sweep, "mixed").set_index("variant")
    # 6 s over 40 + 200 env steps, shared by steps: 1 s and 5 s
    assert out.loc["B=20", "train_s"] == pytest.approx(1.0) and out.loc["B=80", "train_s"] == pytest.approx(
        5.0
    )
    assert out.loc["B=20", "env_steps"] == 40 and out.loc["B=20", "s_per_env_step"] == pytest.approx(
        6.0 / 240
    )
    assert out.loc["SAC", "train_s"] == 30.0 and out.loc["SAC", "s_per_env_step"] == 30.0 / 120
    assert (out["episodes"] == 2).all() and (out["family"] == "mixed").all()
    with pytest.raises(ValueError, match="no runs"):
        run_summary(SweepResult(), "x")


def test_mean_return_within_steps_keeps_the_episodes_that_end_in_the_budget():
    from pglab.analysis.ppo_vs_sac_002 import mean_return_within_steps

    episodes = tidy({("a", 0): [100, 5, 30, 90], ("b", 1): [40, 70]})
    out = mean_return_within_steps(episodes, 135)
    # run a: episodes end at 100, 105, 135, 225 steps -> first three, mean (100 + 5 + 30) / 3 = 45
    # run b: episodes end at 40, 110 -> both, mean 55
    assert out.loc[("a", 0)] == 45.0 and out.loc[("b", 1)] == 55.0
    with pytest.raises(ValueError, match=r"run \('a', seed 0\) ends no episode within 50 steps"):
        mean_return_within_steps(episodes, 50)


def test_by_family_pools_the_runs_of_each_family():
    from pglab.analysis.ppo_vs_sac_002 import by_family

    values = pd.Series(
        [1.0, 2.0, 3.0, 4.0, 9.0],
        index=pd.MultiIndex.from_tuples([("ppo", 0), ("ppo", 1), ("sac", 0), ("rf", 0), ("other", 0)]),
    )
    out = by_family(values, {"ppo": "ac", "sac": "ac", "rf": "reinforce"})
    assert out.to_dict() == {
        ("ac", "ppo/0"): 1.0,
        ("ac", "ppo/1"): 2.0,
        ("ac", "sac/0"): 3.0,
        ("reinforce", "rf/0"): 4.0,
    }
    with pytest.raises(ValueError, match=r"no runs of \['td3'\]"):
        by_family(values, {"td3": "ac"})
