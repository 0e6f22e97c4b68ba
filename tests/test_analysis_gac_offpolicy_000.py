"""The helpers of notebook gac_offpolicy_000 against hand computations on the corridor, θ→2θ and Imani."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pglab.algos.offpolicy.control import MountainCarOffPolicyConfig
from pglab.analysis.gac_offpolicy_000 import (
    LOG10_NONFINITE,
    best_cell,
    corridor_optimum,
    corridor_start_value,
    decreasing_crossing,
    grid_table,
    imani_start_values,
    loglog_slope,
    relative_loss,
    step_size_grid,
    tail_means,
    theta_run_values,
    variance_by_lambda,
    within_run_volatility,
)

V_STAR = -(6 + 4 * math.sqrt(2))  # Sutton & Barto Example 13.1


def test_corridor_start_value_is_the_closed_form():
    # v_p(S0) = (2p - 4) / (p (1 - p)): at p = 1/2, (1 - 4) / (1/4) = -12
    assert corridor_start_value(0.5) == pytest.approx(-12.0, abs=1e-12)
    assert corridor_start_value(0.25) == pytest.approx((0.5 - 4) / (0.25 * 0.75), abs=1e-12)
    assert corridor_start_value(1.0) == -math.inf


def test_corridor_optimum_is_two_minus_sqrt_two():
    p, v = corridor_optimum()
    assert p == pytest.approx(2 - math.sqrt(2), abs=1e-6)
    assert v == pytest.approx(V_STAR, abs=1e-9)


def test_relative_loss_is_the_positive_share_of_v_star_lost():
    # p = 1/2: (v* - (-12)) / |v*| = (12 - 11.6569) / 11.6569 = 0.02944 (a sign error would make it negative)
    assert relative_loss(0.5) == pytest.approx((V_STAR + 12) / -V_STAR, rel=1e-9)
    assert relative_loss(0.5) == pytest.approx(0.029437, abs=1e-6)
    assert relative_loss(2 - math.sqrt(2)) == pytest.approx(0.0, abs=1e-9)


def test_loglog_slope_of_a_power_law():
    frame = pd.DataFrame({"x": [0.1, 0.01, 0.001], "y": [3 * 0.1**2, 3 * 0.01**2, 3 * 0.001**2]})
    assert loglog_slope(frame, "x", "y") == pytest.approx(2.0, abs=1e-12)


def test_decreasing_crossing_finds_the_level_and_rejects_a_missing_one():
    assert decreasing_crossing(lambda x: 1 - x, 0.3, 0.0, 1.0) == pytest.approx(0.7, abs=1e-6)
    with pytest.raises(ValueError, match="not crossed"):
        decreasing_crossing(lambda x: 1 - x, 1.5, 0.0, 1.0)


def test_tail_means_average_the_last_tenth_per_run():
    frame = pd.DataFrame(
        {
            "variant": ["a"] * 20 + ["b"] * 10,
            "seed": [0] * 10 + [1] * 10 + [0] * 10,
            "env_steps": list(range(10)) * 3,
            "v": list(range(10)) + [5.0] * 9 + [7.0] + [1.0] * 10,
        }
    )
    got = tail_means(frame.sample(frac=1.0, random_state=0), "v", "env_steps")  # order must not matter
    assert got.to_dict() == {("a", 0): 9.0, ("a", 1): 7.0, ("b", 0): 1.0}
    assert tail_means(frame, "v", "env_steps", fraction=0.2).loc[("a", 0)] == pytest.approx(8.5)


def test_theta_run_values_min_over_states_and_log_critic():
    frame = pd.DataFrame(
        {
            "variant": ["x"] * 10,
            "seed": [3] * 10,
            "env_steps": range(10),
            "pi_a1_s1": [0.5] * 9 + [0.7],
            "pi_a1_s2": [0.9] * 9 + [0.6],
            "abs_w": [1.0] * 10,
        }
    )
    scalars = pd.DataFrame({"variant": ["x", "y"], "seed": [3, 3], "final_v_hat_s1": [-1000.0, np.inf]})
    got = theta_run_values(frame, scalars).loc[("x", 3)]
    assert got["min_pi_a1"] == pytest.approx(0.6)  # min(0.7, 0.6) at the last of 10 snapshots
    assert got["pi_a1_s1"] == pytest.approx(0.7)
    assert got["log10_abs_w"] == pytest.approx(3.0)
    inf_frame = frame.assign(variant="y")
    assert theta_run_values(inf_frame, scalars).loc[("y", 3), "log10_abs_w"] == LOG10_NONFINITE


def test_imani_start_values_of_the_two_deterministic_policies():
    # Imani et al. 2018: a0 everywhere is optimal, v(s0) = 2; a1 everywhere gives v(s0) = 1
    rows = [
        {"variant": name, "seed": 0, "env_steps": 10, "state": state, "pi_a0": p0, "pi_a1": 1 - p0}
        for name, p0 in (("all a0", 1.0), ("all a1", 0.0))
        for state in ("s2", "s0", "s1")  # any row order
    ]
    got = imani_start_values(pd.DataFrame(rows)).set_index("variant")
    assert got.loc["all a0", "v_s0"] == pytest.approx(2.0, abs=1e-12)
    assert got.loc["all a1", "v_s0"] == pytest.approx(1.0, abs=1e-12)
    assert got.loc["all a0", "behaviour_episodes"] == 5


def test_within_run_volatility_is_the_mean_absolute_step_over_the_second_half():
    # run (a, 0): values 0, 5, 1, 2, 4, 1 at x = 0..5; rows 3.. are 2, 4, 1: |4 - 2| = 2, |1 - 4| = 3 -> 2.5
    # run (a, 1): constant -> 0; run (b, 0): 0, 1, 0, 1: rows 2.. are 0, 1 -> 1
    frame = pd.DataFrame(
        {
            "variant": ["a"] * 12 + ["b"] * 4,
            "seed": [0] * 6 + [1] * 6 + [0] * 4,
            "x": list(range(6)) * 2 + list(range(4)),
            "v": [0, 5, 1, 2, 4, 1] + [3.0] * 6 + [0, 1, 0, 1],
        }
    )
    got = within_run_volatility(frame.sample(frac=1.0, random_state=1), "v", "x")  # order must not matter
    assert got.to_dict() == {("a", 0): 2.5, ("a", 1): 0.0, ("b", 0): 1.0}
    # the whole run (a, 0): |5| + |4| + |1| + |2| + |3| = 15 over 5 steps
    assert within_run_volatility(frame, "v", "x", start_fraction=0.0).loc[("a", 0)] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="start_fraction"):
        within_run_volatility(frame, "v", "x", start_fraction=1.0)


def test_variance_by_lambda_gives_mean_volatility_and_sample_std_of_finals():
    index = pd.MultiIndex.from_product([["lo", "hi"], [0, 1, 2, 3]], names=["variant", "seed"])
    volatility = pd.Series([1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 3.0, 6.0], index=index)
    final = pd.Series([0.6, 0.6, 0.6, 0.6, 0.5, 0.7, 0.5, 0.7], index=index)
    got = variance_by_lambda(volatility, final, {"lo": 0.8, "hi": 0.95}).set_index("variant")
    assert got.loc["hi", "volatility"] == pytest.approx(3.0)  # (1 + 2 + 3 + 6) / 4
    # sample std of 0.5, 0.7, 0.5, 0.7: deviations ±0.1, sum of squares 0.04 over n - 1 = 3
    assert got.loc["hi", "spread"] == pytest.approx(math.sqrt(0.04 / 3))
    assert got.loc["lo", "spread"] == 0.0
    assert got.loc["lo", ["volatility_low", "volatility_high"]].tolist() == [1.0, 1.0]  # degenerate sample
    assert got.loc["hi", "volatility_low"] <= 3.0 <= got.loc["hi", "volatility_high"]
    assert got.loc["hi", "lambda"] == 0.95 and got.loc["hi", "runs"] == 4


def test_step_size_grid_changes_only_the_step_sizes():
    base = MountainCarOffPolicyConfig(lam=0.9, alpha=0.01, beta=0.001, episodes=10, eval_every=5)
    grid = step_size_grid(base, (0.1, 0.01), (0.001,))
    assert list(grid) == ["α=0.1, β=0.001", "α=0.01, β=0.001"]
    assert grid["α=0.01, β=0.001"] == base
    assert grid["α=0.1, β=0.001"] == replace(base, alpha=0.1)


def test_grid_table_and_best_cell_follow_the_declared_rule():
    configs = {
        "α=1, β=1": SimpleNamespace(alpha=1.0, beta=1.0),
        "α=1, β=2": SimpleNamespace(alpha=1.0, beta=2.0),
        "α=2, β=1": SimpleNamespace(alpha=2.0, beta=1.0),
    }
    index = pd.MultiIndex.from_product([list(configs), [10_000, 10_001, 10_002]], names=["variant", "seed"])
    per_run = pd.Series([1000, 300, 1000, 1000, 1000, 1000, 300, 1000, 250], index=index, dtype=float)
    table = grid_table(per_run, configs).set_index("variant")
    assert table["median"].to_dict() == {"α=1, β=1": 1000.0, "α=1, β=2": 1000.0, "α=2, β=1": 300.0}
    assert table.loc["α=1, β=1", "run_values"] == "1000, 300, 1000"
    assert best_cell(table.reset_index()) == "α=2, β=1"  # the lowest median wins
    tied = table.reset_index().query("variant != 'α=2, β=1'").iloc[::-1]
    assert best_cell(tied) == "α=1, β=1"  # a tie without a tie-break: the smaller β (row order is ignored)
    assert best_cell(tied, pd.Series({"α=1, β=1": 800.0, "α=1, β=2": 700.0})) == "α=1, β=2"
